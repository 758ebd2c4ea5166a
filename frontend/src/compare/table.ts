// The Compare page's data: comparison rows (mean ± std of a metric per dataset, estimator,
// tuning, noise and variable) joined with the mean time per sample of the same runs, then
// filtered and sorted as the URL says. Pure functions.

export interface ComparisonRow {
  dataset: string;
  model: string;
  estimator: string;
  label: string;
  config: Record<string, unknown> | null;
  noise: string | number | null;
  variable: string;
  metric: string;
  mean: number | null;
  std: number | null;
  n: number;
  jobs: string[];
}

export interface StoredRunLite {
  id: string;
  status: string;
  dataset: string;
  estimator: string;
  label: string;
  noise: string | number | null;
  config: Record<string, unknown> | null;
  metrics: { time_per_sample_s?: number | null } | null;
}

export interface CompareRow extends ComparisonRow {
  key: string;
  /** short id of the key for the shareable URL (the key itself holds JSON) */
  id: string;
  time_per_sample_s: number | null;
  runIds: string[];
  best: boolean;
}

/** Stable JSON (sorted keys) so equal configs give equal keys. */
export function stableJson(v: unknown): string {
  if (Array.isArray(v)) return `[${v.map(stableJson).join(",")}]`;
  if (v && typeof v === "object") {
    return `{${Object.keys(v as object).sort().map((k) => `${JSON.stringify(k)}:${stableJson((v as Record<string, unknown>)[k])}`).join(",")}}`;
  }
  return JSON.stringify(v ?? null);
}

/** FNV-1a 32-bit hash in base 36: short, URL-safe ids of row keys. */
export function shortHash(s: string): string {
  let h = 0x811c9dc5;
  for (let i = 0; i < s.length; i++) {
    h ^= s.charCodeAt(i);
    h = Math.imul(h, 0x01000193) >>> 0;
  }
  return h.toString(36);
}

/** The tuning a run or a row belongs to. */
export function groupKey(r: { dataset: string; estimator: string; label: string; noise: unknown; config: unknown }): string {
  return [r.dataset, r.estimator, r.label, String(r.noise ?? ""), stableJson(r.config)].join("|");
}

/** Join comparison rows with the runs' mean time per sample; mark the best rows. */
export function joinRows(rows: ComparisonRow[], runs: StoredRunLite[], best: ComparisonRow[]): CompareRow[] {
  const byGroup = new Map<string, StoredRunLite[]>();
  for (const r of runs) {
    if (r.status !== "succeeded") continue;
    const k = groupKey(r);
    byGroup.set(k, [...(byGroup.get(k) ?? []), r]);
  }
  const bestKeys = new Set(best.map((b) => `${groupKey(b)}|${b.variable}|${b.metric}`));
  return rows.map((row) => {
    const g = groupKey(row);
    const members = byGroup.get(g) ?? [];
    const times = members.map((m) => m.metrics?.time_per_sample_s).filter((x): x is number => typeof x === "number" && Number.isFinite(x));
    return {
      ...row,
      key: `${g}|${row.variable}|${row.metric}`,
      id: shortHash(`${g}|${row.variable}|${row.metric}`),
      time_per_sample_s: times.length ? times.reduce((a, b) => a + b, 0) / times.length : null,
      runIds: members.map((m) => m.id),
      best: bestKeys.has(`${g}|${row.variable}|${row.metric}`),
    };
  });
}

export interface View {
  metric: string;
  variable: string;
  dataset: string;
  estimator: string;
  text: string;
  sort: string;
  desc: boolean;
}

export const SORTABLE = ["dataset", "estimator", "label", "noise", "variable", "mean", "std", "n", "time_per_sample_s"] as const;

export function applyView(rows: CompareRow[], v: View): CompareRow[] {
  const text = v.text.trim().toLowerCase();
  const out = rows.filter(
    (r) =>
      (!v.metric || r.metric === v.metric) &&
      (!v.variable || r.variable === v.variable) &&
      (!v.dataset || r.dataset === v.dataset) &&
      (!v.estimator || r.estimator === v.estimator) &&
      (!text || `${r.label} ${r.estimator} ${r.dataset}`.toLowerCase().includes(text)),
  );
  const key = (SORTABLE as readonly string[]).includes(v.sort) ? (v.sort as keyof CompareRow) : "mean";
  const num = (x: unknown) => (typeof x === "number" ? x : typeof x === "string" && x !== "" && Number.isFinite(Number(x)) ? Number(x) : null);
  out.sort((a, b) => {
    const x = a[key];
    const y = b[key];
    const nx = num(x);
    const ny = num(y);
    let c: number;
    if (nx !== null || ny !== null) {
      // missing numbers sort last in either direction
      if (nx === null) return 1;
      if (ny === null) return -1;
      c = nx - ny;
    } else c = String(x ?? "").localeCompare(String(y ?? ""));
    return v.desc ? -c : c;
  });
  return out;
}

function csvCell(v: unknown): string {
  const s = v === null || v === undefined ? "" : typeof v === "object" ? stableJson(v) : String(v);
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

/** The table as CSV (what the page shows, plus the config as JSON). */
export function toCsv(rows: CompareRow[]): string {
  const head = ["dataset", "model", "estimator", "label", "noise", "variable", "metric", "mean", "std", "n", "time_per_sample_s", "best", "config"];
  const lines = [head.join(",")];
  for (const r of rows) {
    lines.push([r.dataset, r.model, r.estimator, r.label, r.noise, r.variable, r.metric, r.mean, r.std, r.n, r.time_per_sample_s, r.best, r.config].map(csvCell).join(","));
  }
  return lines.join("\n") + "\n";
}
