// Downloads from the browser: a plot's data as CSV, its canvas as PNG, any JSON document.

/** A file name from a title: lower case, words joined by "-", nothing a file system minds. */
export function fileName(title: string, ext: string): string {
  const base = title
    .normalize("NFKD")
    .replace(/[^\w.+-]+/g, "-")
    .replace(/-+/g, "-")
    .replace(/^-|-$/g, "")
    .toLowerCase()
    .slice(0, 80);
  return `${base || "plot"}.${ext}`;
}

function csvCell(v: string | number | null | undefined): string {
  if (v === null || v === undefined) return "";
  if (typeof v === "number") return Number.isFinite(v) ? String(v) : "";
  return /[",\n]/.test(v) ? `"${v.replace(/"/g, '""')}"` : v;
}

/** CSV of aligned series: a header of the x label and the series labels, one row per x. */
export function plotCsv(xLabel: string, labels: string[], data: ArrayLike<number | null | undefined>[]): string {
  const lines = [[xLabel, ...labels].map(csvCell).join(",")];
  const x = data[0] ?? [];
  for (let i = 0; i < x.length; i++) {
    const row: (number | null | undefined)[] = [];
    for (let j = 0; j < data.length; j++) row.push(data[j]?.[i]);
    lines.push(row.map(csvCell).join(","));
  }
  return lines.join("\n") + "\n";
}

/** Hand a blob to the browser as a download named `name`. */
export function downloadBlob(name: string, blob: Blob): void {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

export function downloadText(name: string, text: string, type: string): void {
  downloadBlob(name, new Blob([text], { type }));
}
