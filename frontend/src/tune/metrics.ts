// The metrics table: one column per estimator, one row per metric and variable, each cell with
// its change against that estimator's previous setting.
import type { RunMetrics } from "../api/views";
import { metricLabel } from "../compare/metricNames";

/** Quick-run metrics with the thesis's definitions beside the conventional ones (schema 2). */
export type Metrics = RunMetrics & {
  rmse_thesis?: Record<string, number | null>;
  armse_thesis?: Record<string, number | null>;
};

/** Per-variable error metrics in table order: conventional first, then the thesis's. */
const ERROR_KEYS = ["rmse", "armse", "rmse_thesis", "armse_thesis"] as const;

export interface MetricRow {
  key: string;
  label: string;
  unit: string;
  /** true when a smaller value is better */
  lowerIsBetter: boolean;
  get: (m: Metrics) => number | null | undefined;
}

export function metricRows(m: Metrics | undefined, units: Record<string, string>): MetricRow[] {
  if (!m) return [];
  const rows: MetricRow[] = [];
  for (const k of ERROR_KEYS) {
    for (const v of Object.keys(m[k] ?? {})) {
      rows.push({ key: `${k}:${v}`, label: `${metricLabel(k)} ${v}`, unit: units[v] ?? "", lowerIsBetter: true, get: (x) => x[k]?.[v] });
    }
  }
  // one definition per name, in every row and card (quick runs and jobs alike): r2 is floored
  // at 0 as the thesis reports it, r2_raw is not (negative: worse than the truth's mean)
  for (const v of Object.keys(m.r2 ?? {})) {
    rows.push({ key: `r2:${v}`, label: `R² (floored at 0) ${v}`, unit: "", lowerIsBetter: false, get: (x) => x.r2?.[v] });
  }
  for (const v of Object.keys(m.r2_raw ?? {})) {
    rows.push({ key: `r2_raw:${v}`, label: `R² (raw) ${v}`, unit: "", lowerIsBetter: false, get: (x) => x.r2_raw?.[v] });
  }
  for (const v of Object.keys(m.residual_rmse ?? {})) {
    rows.push({
      key: `res:${v}`,
      label: `residual RMSE ${v}`,
      unit: units[v] ?? "",
      lowerIsBetter: true,
      get: (x) => x.residual_rmse?.[v],
    });
  }
  rows.push({ key: "tps", label: "time per sample", unit: "s", lowerIsBetter: true, get: (x) => x.time_per_sample_s });
  rows.push({ key: "failed", label: "flagged samples", unit: "", lowerIsBetter: true, get: (x) => x.failed_samples });
  return rows;
}

export interface Change {
  /** relative change (new − old)/|old|, or null when not comparable */
  relative: number | null;
  better: boolean | null;
}

/** Change of a metric against the previous setting; tiny changes count as no change. */
export function change(now: number | null | undefined, before: number | null | undefined, lowerIsBetter: boolean): Change {
  if (now === null || now === undefined || before === null || before === undefined) return { relative: null, better: null };
  if (!Number.isFinite(now) || !Number.isFinite(before)) return { relative: null, better: null };
  if (before === 0) return { relative: now === 0 ? 0 : null, better: now === 0 ? null : lowerIsBetter ? now < 0 : now > 0 };
  const relative = (now - before) / Math.abs(before);
  if (Math.abs(relative) < 1e-9) return { relative: 0, better: null };
  return { relative, better: lowerIsBetter ? relative < 0 : relative > 0 };
}

export function fmtChange(c: Change): string {
  if (c.relative === null) return "";
  if (c.relative === 0) return "±0 %";
  const pct = c.relative * 100;
  const s = Math.abs(pct) >= 100 ? pct.toFixed(0) : Math.abs(pct) >= 1 ? pct.toFixed(1) : pct.toPrecision(2);
  return `${pct > 0 ? "+" : ""}${s} %`;
}
