// POST /api/exports answers a zip (or a JSON error): fetched here directly, because the typed
// client reads non-JSON answers as text, which would corrupt the archive.
import { ApiError, buildUrl, getToken, type FieldError } from "../api/client";
import type { components } from "../api/schema";

export type ExportBody = components["schemas"]["ExportIn"];

export interface ExportFile {
  blob: Blob;
  filename: string;
}

/** The file name of a Content-Disposition header (plain or RFC 5987 `filename*=`), made safe. */
export function filenameFrom(disposition: string | null, fallback = "estune-export.zip"): string {
  let name: string | null = null;
  if (disposition) {
    const star = /filename\*\s*=\s*(?:UTF-8'')?([^;]+)/i.exec(disposition);
    const plain = /filename\s*=\s*"([^"]*)"|filename\s*=\s*([^;]+)/i.exec(disposition);
    try {
      name = star ? decodeURIComponent(star[1].trim().replace(/^"|"$/g, "")) : plain ? (plain[1] ?? plain[2]).trim() : null;
    } catch {
      name = null;
    }
  }
  // no folders, no control characters: the browser saves it under this name
  const clean = (name ?? "").replace(/[/\\\u0000-\u001f]/g, "_").replace(/^\.+/, "");
  return clean || fallback;
}

async function apiError(res: Response): Promise<ApiError> {
  let detail = `${res.status} ${res.statusText}`.trim();
  let errors: FieldError[] = [];
  try {
    const body = (await res.json()) as { detail?: unknown; errors?: unknown };
    if (typeof body.detail === "string") detail = body.detail;
    if (Array.isArray(body.errors)) errors = body.errors as FieldError[];
  } catch {
    /* not JSON: keep the status line */
  }
  return new ApiError(res.status, detail, errors);
}

/** Ask the server for the export; resolves to the zip and its file name, or throws ApiError. */
export async function requestExport(body: ExportBody, signal?: AbortSignal): Promise<ExportFile> {
  const headers: Record<string, string> = { Accept: "application/zip, application/json", "Content-Type": "application/json" };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const res = await fetch(buildUrl("/api/exports"), { method: "POST", headers, body: JSON.stringify(body), signal });
  if (!res.ok) throw await apiError(res);
  return { blob: await res.blob(), filename: filenameFrom(res.headers.get("content-disposition")) };
}

/** Hand a blob to the browser as a download. */
export function saveBlob(file: ExportFile): void {
  const url = URL.createObjectURL(file.blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = file.filename;
  a.rel = "noopener";
  document.body.appendChild(a);
  a.click();
  a.remove();
  // the download has started from the click; free the blob a little later
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
