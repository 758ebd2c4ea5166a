// Data hooks of the Jobs page's detail view: the stored runs (merged with the live run events),
// the results summary once final, and the stored traces of a job that finished before the page
// opened. The presentational parts (JobDetail.tsx) only render what these return.
import { useEffect, useState } from "react";
import { api } from "../api/client";
import type { JobResults, StoredRun } from "../api/views";
import { useAsync, type AsyncState } from "../useAsync";
import { mergeRuns, type RunRow } from "./jobStatus";
import type { JobLive, RunEvent } from "./useJobEvents";
import { FINAL } from "./useJobEvents";

/** The runs table's rows: re-read shortly after every run event and when the job ends. */
export function useJobRuns(jobId: string, live: JobLive): { rows: RunRow[] | undefined; loading: boolean } {
  const final = live.job ? FINAL.includes(live.job.status) : false;
  const [tick, setTick] = useState(0);
  useEffect(() => {
    const t = setTimeout(() => setTick((x) => x + 1), 800);
    return () => clearTimeout(t);
  }, [live.runs.length, final]);
  const runs = useAsync((signal) => api.get("/api/jobs/{job_id}/runs", { path: { job_id: jobId }, signal }) as Promise<StoredRun[]>, [jobId, tick]);
  const rows = runs.data ? mergeRuns(runs.data, live.runs, live.job?.status) : undefined;
  return { rows, loading: runs.loading };
}

/** The results document once the job is final (null before). */
export function useJobResults(jobId: string, final: boolean): AsyncState<JobResults | null> {
  return useAsync((signal) => (final ? (api.get("/api/jobs/{job_id}/results", { path: { job_id: jobId }, signal }) as Promise<JobResults>) : Promise.resolve(null)), [jobId, final]);
}

/**
 * The finished runs to plot: the live run events (with their downsampled traces) or, for a job
 * that finished before the page opened, up to 8 stored traces.
 */
export function usePlotRuns(live: JobLive, rows: RunRow[] | undefined): RunEvent[] {
  const final = live.job ? FINAL.includes(live.job.status) : false;
  const hasLive = live.runs.some((r) => r.partial);
  const stored = useAsync(async (signal): Promise<RunEvent[]> => {
    if (hasLive || !final || !rows) return [];
    const ok = rows.filter((r) => r.status === "succeeded").slice(0, 8);
    return Promise.all(
      ok.map(async (r) => {
        const tr = (await api.get("/api/runs/{run_id}/trace", { path: { run_id: r.id }, query: { width: 300 }, signal }));
        const pick = (role: string) => Object.fromEntries(tr.channels.filter((c) => c.role === role).map((c) => [c.variable, c.y]));
        return { run_id: r.run_id, status: r.status, label: r.label, seed: r.seed, noise: Number(r.noise), partial: { t: tr.t ?? [], estimate: pick("estimate"), truth: pick("truth") } };
      }),
    );
  }, [hasLive, final, rows?.length]);
  return hasLive ? live.runs : (stored.data ?? []);
}
