// A thin, typed fetch wrapper over the types GENERATED from the API's OpenAPI document
// (`schema.d.ts` from `openapi.json` by openapi-typescript; never edit those two by hand).
// Paths, path parameters, query parameters, JSON bodies and JSON answers are checked against
// the schema at compile time (every JSON route declares its response model, see
// backend/estune/api/schemas); errors come back as ApiError with the API's `{detail, errors}`
// body.
import type { components, paths } from "./schema";

/** A named model of the OpenAPI document, e.g. `Schema<"QuickRunResult">`. */
export type Schema<N extends keyof components["schemas"]> = components["schemas"][N];

export type Method = "get" | "post" | "put" | "delete";

type AnyOp = {
  parameters?: { path?: unknown; query?: unknown };
  requestBody?: unknown;
  responses?: unknown;
};
export type Op<P extends keyof paths, M extends Method> = paths[P] extends { [K in M]: infer O }
  ? O extends AnyOp
    ? O
    : never
  : never;

/** Paths that support the method. */
export type PathsWith<M extends Method> = {
  [P in keyof paths]: paths[P] extends { [K in M]: AnyOp } ? P : never;
}[keyof paths];

type PathParams<O> = O extends { parameters: { path: infer X } } ? (X extends undefined ? never : X) : never;
type QueryParams<O> = O extends { parameters: { query?: infer X } } ? X : never;
type JsonBody<O> = O extends { requestBody?: { content: { "application/json": infer B } } } ? B : never;
type Content<R> = R extends { content: { "application/json": infer C } }
  ? C
  : R extends { content: { [K in `text/${string}`]: unknown } }
    ? string // report.md and other text answers are read as text
    : unknown;
export type OkBody<O> = O extends { responses: infer R }
  ? R extends { 200: infer A }
    ? Content<A>
    : R extends { 201: infer B }
      ? Content<B>
      : R extends { 202: infer C }
        ? Content<C>
        : R extends { 204: unknown }
          ? undefined
          : unknown
  : unknown;

/** The parsed success answer of `method path`, e.g. `Resp<"/api/runs", "post">`. */
export type Resp<P extends PathsWith<M>, M extends Method = "get"> = OkBody<Op<P, M>>;

export interface RequestOptions<O> {
  path?: PathParams<O> extends never ? undefined : PathParams<O>;
  query?: QueryParams<O>;
  /** JSON body (typed by the schema) */
  body?: JsonBody<O>;
  /** multipart body (uploads) */
  form?: FormData;
  /** raw text body (e.g. a YAML job file) */
  text?: { content: string; type: string };
  signal?: AbortSignal;
}

export interface FieldError {
  field: string;
  message: string;
}

/** An HTTP error from the API with its message (which names the field) and per-field list. */
export class ApiError extends Error {
  constructor(
    readonly status: number,
    readonly detail: string,
    readonly errors: FieldError[] = [],
  ) {
    super(detail);
    this.name = "ApiError";
  }

  /** The message for one field (matching the last dotted component too), if any. */
  forField(field: string): string | undefined {
    const hit = this.errors.find(
      (e) => e.field === field || e.field.endsWith(`.${field}`) || e.message.startsWith(`${field}:`),
    );
    return hit?.message;
  }
}

const TOKEN_KEY = "estune.apiToken";

/** The bearer token for write endpoints, when the server requires one (kept in this browser). */
export function getToken(): string | null {
  try {
    return globalThis.localStorage?.getItem(TOKEN_KEY) ?? null;
  } catch {
    return null;
  }
}

export function setToken(token: string | null): void {
  if (token) globalThis.localStorage?.setItem(TOKEN_KEY, token);
  else globalThis.localStorage?.removeItem(TOKEN_KEY);
  tokenCookie(token);
}

/** With ESTUNE_AUTH=all reads need the token too; images, downloads and the job WebSocket
 * cannot send a header, so the token also travels as a same-site-only cookie (the server
 * accepts it for reads only; writes need the Authorization header). */
function tokenCookie(token: string | null): void {
  if (typeof document === "undefined") return;
  const secure = globalThis.location?.protocol === "https:" ? "; Secure" : "";
  document.cookie = token
    ? `estune_token=${encodeURIComponent(token)}; path=/; SameSite=Strict${secure}`
    : "estune_token=; path=/; max-age=0; SameSite=Strict";
}
tokenCookie(getToken());

/** Fill `{param}` placeholders (encoded) and append the query string. */
export function buildUrl(path: string, params?: Record<string, unknown>, query?: Record<string, unknown>): string {
  const filled = path.replace(/\{([^}]+)\}/g, (_m, key: string) => {
    const v = params?.[key];
    if (v === undefined || v === null) throw new Error(`${key}: path parameter missing for ${path}`);
    return encodeURIComponent(String(v));
  });
  const qs = new URLSearchParams();
  for (const [k, v] of Object.entries(query ?? {})) {
    if (v === undefined || v === null) continue;
    if (Array.isArray(v)) v.forEach((x) => qs.append(k, String(x)));
    else qs.append(k, String(v));
  }
  const q = qs.toString();
  return q ? `${filled}?${q}` : filled;
}

async function errorFrom(res: Response): Promise<ApiError> {
  let detail = `${res.status} ${res.statusText}`.trim();
  let errors: FieldError[] = [];
  try {
    const body = (await res.json()) as { detail?: unknown; errors?: unknown };
    if (typeof body.detail === "string") detail = body.detail;
    else if (Array.isArray(body.detail)) {
      // FastAPI's default validation shape, in case a route bypasses the app's handler
      errors = body.detail.map((d: { loc?: unknown[]; msg?: string }) => ({
        field: (d.loc ?? []).filter((p) => p !== "body" && p !== "query").join("."),
        message: d.msg ?? "invalid",
      }));
      detail = errors.map((e) => `${e.field}: ${e.message}`).join("; ");
    }
    if (Array.isArray(body.errors)) errors = body.errors as FieldError[];
  } catch {
    /* not JSON: keep the status line */
  }
  return new ApiError(res.status, detail, errors);
}

/** Perform one API call. Resolves to the parsed JSON (or text for non-JSON answers). */
export async function call<M extends Method, P extends PathsWith<M>>(
  method: M,
  path: P,
  opts: RequestOptions<Op<P, M>> = {},
): Promise<OkBody<Op<P, M>>> {
  const url = buildUrl(
    path as string,
    opts.path as Record<string, unknown> | undefined,
    opts.query as Record<string, unknown> | undefined,
  );
  const headers: Record<string, string> = { Accept: "application/json" };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`; // reads too (ESTUNE_AUTH=all)
  let body: BodyInit | undefined;
  if (opts.form) body = opts.form;
  else if (opts.text) {
    body = opts.text.content;
    headers["Content-Type"] = opts.text.type;
  } else if (opts.body !== undefined) {
    body = JSON.stringify(opts.body);
    headers["Content-Type"] = "application/json";
  }
  const res = await fetch(url, { method: method.toUpperCase(), headers, body, signal: opts.signal });
  if (!res.ok) throw await errorFrom(res);
  if (res.status === 204) return undefined as OkBody<Op<P, M>>;
  const type = res.headers.get("content-type") ?? "";
  return (type.includes("json") ? await res.json() : await res.text()) as OkBody<Op<P, M>>;
}

export const api = {
  get: <P extends PathsWith<"get">>(path: P, opts?: RequestOptions<Op<P, "get">>) => call("get", path, opts),
  post: <P extends PathsWith<"post">>(path: P, opts?: RequestOptions<Op<P, "post">>) => call("post", path, opts),
  put: <P extends PathsWith<"put">>(path: P, opts?: RequestOptions<Op<P, "put">>) => call("put", path, opts),
  del: <P extends PathsWith<"delete">>(path: P, opts?: RequestOptions<Op<P, "delete">>) => call("delete", path, opts),
};

/** Absolute ws:// or wss:// URL of an API WebSocket on the page's own origin. */
export function wsUrl(path: string, loc: { protocol: string; host: string } = window.location): string {
  const proto = loc.protocol === "https:" ? "wss:" : "ws:";
  return `${proto}//${loc.host}${path}`;
}
