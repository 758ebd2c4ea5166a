// Data of the Jobs page's detail view: the stored runs (merged with the live run events and
// re-read as they finish), the results summary once final, the stored traces of a job that
// finished before the page opened, and the cancel request. useJobDetail reshapes them into
// what the presentational parts of JobDetail.tsx draw; those parts fetch nothing.
import { useCallback, useEffect, useState } from "react";
import { api } from "../api/client";
import type { JobResults } from "../api/views";
import { useSceneModels } from "../models/sceneModels";
import { useAsync, type AsyncState } from "../useAsync";
import { mergeRuns, type RunRow } from "./jobStatus";
import type { LiveTrace } from "./liveTrace";
import { FINAL, type JobLive, type JobRow, type RunEvent } from "./useJobEvents";

/** A row of the runs table as drawn: the links it offers are decided here. */
export interface RunsTableRow {
  id: string;
  label: string;
  seed: number | null;
  noise: string;
  status: string;
  error: string | null;
  timePerSample: number | null;
  /** link to the recording page (a succeeded run that is not a control trajectory) */
  recording: boolean;
  /** link to the 3-D view (a stored trace of a model with a declared scene) */
  scene: boolean;
}

export function runsTableRows(rows: RunRow[], sceneModels: Set<string>): RunsTableRow[] {
  return rows.map((r) => {
    const tps = r.metrics?.time_per_sample_s;
    return {
      id: r.id,
      label: r.label,
      seed: r.seed,
      noise: r.noise,
      status: r.status,
      error: r.error,
      timePerSample: typeof tps === "number" ? tps : null,
      recording: r.status === "succeeded" && !r.record?.trajectory,
      scene: r.has_trace && sceneModels.has(r.model),
    };
  });
}

/** The runs table's rows: re-read shortly after every run event and when the job ends. */
function useJobRuns(jobId: string, live: JobLive, final: boolean): { rows: RunRow[] | undefined; loading: boolean } {
  const [tick, setTick] = useState(0);
  useEffect(() => {
    const t = setTimeout(() => setTick((x) => x + 1), 800);
    return () => clearTimeout(t);
  }, [live.runs.length, final]);
  const runs = useAsync((signal) => api.get("/api/jobs/{job_id}/runs", { path: { job_id: jobId }, signal }), [jobId, tick]);
  const rows = runs.data ? mergeRuns(runs.data, live.runs, live.job?.status) : undefined;
  return { rows, loading: runs.loading };
}

/** The results document once the job is final (null before). */
function useJobResults(jobId: string, final: boolean): AsyncState<JobResults | null> {
  return useAsync((signal) => (final ? api.get("/api/jobs/{job_id}/results", { path: { job_id: jobId }, signal }) : Promise.resolve(null)), [jobId, final]);
}

/**
 * The finished runs to plot: the live run events (with their downsampled traces) or, for a job
 * that finished before the page opened, up to 8 stored traces.
 */
function usePlotRuns(live: JobLive, final: boolean, rows: RunRow[] | undefined): RunEvent[] {
  const hasLive = live.runs.some((r) => r.partial);
  const stored = useAsync(async (signal): Promise<RunEvent[]> => {
    if (hasLive || !final || !rows) return [];
    const ok = rows.filter((r) => r.status === "succeeded").slice(0, 8);
    return Promise.all(
      ok.map(async (r) => {
        const tr = await api.get("/api/runs/{run_id}/trace", { path: { run_id: r.id }, query: { width: 300 }, signal });
        const pick = (role: string) => Object.fromEntries(tr.channels.filter((c) => c.role === role).map((c) => [c.variable, c.y]));
        return { run_id: r.run_id, status: r.status, label: r.label, seed: r.seed, noise: Number(r.noise), partial: { t: tr.t ?? [], estimate: pick("estimate"), truth: pick("truth") } };
      }),
    );
  }, [hasLive, final, rows?.length]);
  return hasLive ? live.runs : (stored.data ?? []);
}

export interface JobDetailData {
  job: JobRow | undefined;
  final: boolean;
  /** the live traces of the runs still running */
  running: LiveTrace[];
  runs: RunsTableRow[] | undefined;
  runsLoading: boolean;
  results: AsyncState<JobResults | null>;
  plotRuns: RunEvent[];
  cancel: () => void;
  cancelError: unknown;
}

/** Everything the detail of one job shows; its live state comes from the page (`live`). */
export function useJobDetail(jobId: string, live: JobLive): JobDetailData {
  const job = live.job;
  const final = job ? FINAL.includes(job.status) : false;
  const runs = useJobRuns(jobId, live, final);
  const results = useJobResults(jobId, final);
  const plotRuns = usePlotRuns(live, final, runs.rows);
  const sceneModels = useSceneModels();
  const [cancelError, setCancelError] = useState<unknown>(null);
  const cancel = useCallback(() => {
    setCancelError(null);
    api.post("/api/jobs/{job_id}/cancel", { path: { job_id: jobId } }).catch((e: unknown) => setCancelError(e));
  }, [jobId]);
  return {
    job,
    final,
    running: Object.values(live.traces).filter((t) => !t.finished),
    runs: runs.rows && runsTableRows(runs.rows, sceneModels),
    runsLoading: runs.loading,
    results,
    plotRuns,
    cancel,
    cancelError,
  };
}
