// One source of truth for a job's status and counts on the Jobs page: the job's live events
// (useJobEvents). The job list, the progress bar and the runs table all read through these pure
// functions, so the list can never say 0/30 while the detail says 8/30, and a run whose "run"
// event has arrived never reads "running" because the store has not caught up yet.
import type { JobProgress, JobRow, StoredRun, SummaryRow } from "../api/views";
import type { PartialTrace, RunEvent } from "./useJobEvents";

export const FINAL_STATUSES = ["succeeded", "failed", "cancelled"];

/** Finished and total runs of a job's progress (missing counts are 0). */
export function jobCounts(progress: Partial<JobProgress> | undefined | null): { done: number; all: number } {
  const p = progress ?? {};
  const done = (p.succeeded ?? 0) + (p.failed ?? 0) + (p.cancelled ?? 0);
  const all = p.total ?? done + (p.pending ?? 0) + (p.running ?? 0);
  return { done, all };
}

/** The one sentence under the progress bar: "queued" while no run has started. */
export function progressText(job: Pick<JobRow, "status" | "progress">): string {
  const { done, all } = jobCounts(job.progress);
  const failed = job.progress?.failed ? `, ${job.progress.failed} failed` : "";
  if (job.status === "queued") return `Queued: waiting for a worker (${all} run${all === 1 ? "" : "s"})`;
  return `Progress: ${done} of ${all} runs finished${failed}`;
}

/**
 * The job list with the followed job's row taken from its live events (status, progress,
 * error): the list and the detail show the same numbers.
 */
export function withLiveRow<J extends Pick<JobRow, "id" | "status" | "progress" | "error">>(rows: J[], live: J | undefined | null): J[] {
  if (!live) return rows;
  return rows.map((r) => (r.id === live.id ? { ...r, status: live.status, progress: live.progress, error: live.error } : r));
}

/** Whether any listed job may still change (the list then refreshes itself). */
export function anyActive(rows: Pick<JobRow, "status">[]): boolean {
  return rows.some((r) => !FINAL_STATUSES.includes(r.status));
}

/** A row of the runs table: a stored run whose status may come from its live event. */
export type RunRow = Omit<StoredRun, "status"> & { status: string };

/**
 * The runs table: stored runs with the status of their live "run" event when the event is
 * newer (final) than the store's row, and pending runs of a queued job reading "queued".
 */
export function mergeRuns(stored: (StoredRun | RunRow)[], live: RunEvent[], jobStatus: string | undefined): RunRow[] {
  const byId = new Map(live.map((r) => [r.run_id, r]));
  return stored.map((r) => {
    const ev = byId.get(r.run_id);
    if (ev && FINAL_STATUSES.includes(ev.status) && !FINAL_STATUSES.includes(r.status)) {
      return { ...r, status: ev.status, error: ev.error ?? r.error, metrics: (ev.metrics as Record<string, unknown> | null | undefined) ?? r.metrics };
    }
    if (r.status === "pending" && jobStatus === "queued") return { ...r, status: "queued" };
    return r;
  });
}

/**
 * The metric the report opens on: the one with the most published values (the thesis's
 * definitions), else the conventional ARMSE, else the first.
 */
export function defaultReportMetric(rows: Pick<SummaryRow, "metric" | "published">[]): string {
  const published = new Map<string, number>();
  for (const r of rows) {
    if (r.metric && typeof r.published === "number") published.set(r.metric, (published.get(r.metric) ?? 0) + 1);
  }
  const best = [...published.entries()].sort((a, b) => b[1] - a[1])[0];
  if (best) return best[0];
  const metrics = rows.map((r) => r.metric).filter((m): m is string => Boolean(m));
  return metrics.includes("armse") ? "armse" : (metrics[0] ?? "");
}

export interface FinishedPlot {
  series: { label: string; color: string; width?: number; dash?: number[] }[];
  data: (number | null)[][];
  /** runs drawn (each tuning's line is the mean over its runs) */
  runs: number;
}

/**
 * The finished-runs plot: one line per tuning (the mean of its runs' estimates on the common
 * time grid) and the truth, so the legend has one entry per tuning instead of one per seed.
 */
export function finishedRunsPlot(runs: { label: string; partial?: PartialTrace | null }[], variable: string, palette: string[]): FinishedPlot | null {
  const withTrace = runs.filter((r) => r.partial && r.partial.estimate[variable]);
  if (!withTrace.length) return null;
  const t = withTrace[0].partial!.t;
  const same = withTrace.filter((r) => r.partial!.t.length === t.length);
  const truth = same.find((r) => r.partial!.truth[variable])?.partial!.truth[variable];
  const labels = [...new Set(same.map((r) => r.label))];
  const lines = labels.map((label) => {
    const members = same.filter((r) => r.label === label).map((r) => r.partial!.estimate[variable]);
    const y = t.map((_, k) => {
      const v = members.map((m) => m[k]).filter((x): x is number => typeof x === "number" && Number.isFinite(x));
      return v.length ? v.reduce((a, b) => a + b, 0) / v.length : null;
    });
    return { label: members.length > 1 ? `${label} (mean of ${members.length} runs)` : label, y };
  });
  return {
    series: [
      ...lines.map((l, i) => ({ label: l.label, color: palette[i % palette.length], width: 1.5 })),
      ...(truth ? [{ label: "truth", color: "#111111", dash: [6, 3], width: 1.5 }] : []),
    ],
    data: [t, ...lines.map((l) => l.y), ...(truth ? [truth] : [])],
    runs: same.length,
  };
}
