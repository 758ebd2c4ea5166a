// Slow estimators (MHE, NNMHE) on the Tune page: "Run as a job" submits a one-run job on the
// same dataset and settings and follows it live: a determinate progress bar and the state
// estimate growing as the run's trace chunks arrive. The finished run's trace (downsampled to
// the plots' width) then goes to the page like a quick run's answer and replaces the live plot.
import { useEffect, useState } from "react";
import { api } from "../api/client";
import type { QuickRunResult } from "../api/views";
import { errorText } from "../components/status";
import { LiveTracePlot } from "../jobs/LiveTracePlot";
import { FINAL, useJobEvents } from "../jobs/useJobEvents";
import { storedRunMetrics } from "./storedMetrics";

export function singleRunJob(model: string, dataset: string, estimator: string, config: Record<string, unknown>, stamp: string, variables: string[]) {
  return {
    job: `tune-${estimator}-${stamp}`,
    title: `Tune page: ${estimator.toUpperCase()} on ${dataset}`,
    model: { name: model },
    dataset: { name: dataset },
    // x0 from the settings, else the dataset's truth at t0 (the estimator's own default)
    x0: { truth: true },
    estimators: [{ estimator, label: `${estimator.toUpperCase()} (Tune page)`, config }],
    // the stored trace keeps the scored variables: all states, so every plot can show them
    metrics: { variables },
  };
}

export function SlowRun({ model, dataset, estimator, config, width, variables, onResult, onProgress }: {
  model: string;
  variables: string[];
  dataset: string;
  estimator: string;
  config: Record<string, unknown>;
  width: number;
  onResult: (r: QuickRunResult) => void;
  /** a one-line progress text for the page's status bar, null when no job runs */
  onProgress?: (text: string | null) => void;
}) {
  const [jobId, setJobId] = useState<string | null>(null);
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  // the live plot stays until the final result has been handed to the page
  const [handedOver, setHandedOver] = useState(false);
  const live = useJobEvents(jobId);
  const status = live.job?.status;
  const trace = Object.values(live.traces)[0];

  useEffect(() => {
    if (!jobId || status !== "succeeded") return;
    const ctl = new AbortController();
    (async () => {
      const runs = await api.get("/api/jobs/{job_id}/runs", { path: { job_id: jobId }, signal: ctl.signal });
      const run = runs.find((r) => r.status === "succeeded");
      if (!run) throw new Error("job: the run did not succeed");
      const traces = await api.get("/api/runs/{run_id}/trace", { path: { run_id: run.id }, query: { width }, signal: ctl.signal });
      onResult({
        model, dataset, estimator, config: run.config ?? config, samples: traces.samples, dataset_checksum: "",
        metrics: storedRunMetrics(run.metrics),
        status_counts: {}, traces, elapsed_s: 0, id: run.id,
      });
      setHandedOver(true);
    })().catch((e: unknown) => {
      if (!ctl.signal.aborted) setError(e);
    });
    return () => ctl.abort();
  }, [jobId, status]); // eslint-disable-line react-hooks/exhaustive-deps

  const submit = async () => {
    setBusy(true);
    setError(null);
    setHandedOver(false);
    try {
      const stamp = new Date().toISOString().replace(/[-:.TZ]/g, "").slice(0, 17);
      const job = (await api.post("/api/jobs", { body: { spec: singleRunJob(model, dataset, estimator, config, stamp, variables) } }));
      setJobId(job.id);
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  const running = Boolean(jobId && status && !FINAL.includes(status));
  const last = live.logs[live.logs.length - 1]?.message;
  const pct = trace && trace.total ? Math.round((100 * trace.done) / trace.total) : null;
  const progressText = running ? `${estimator.toUpperCase()} job ${status}${pct !== null ? `: ${pct} %` : ""}` : null;
  useEffect(() => {
    onProgress?.(progressText);
  }, [progressText]); // eslint-disable-line react-hooks/exhaustive-deps
  useEffect(() => () => onProgress?.(null), []); // eslint-disable-line react-hooks/exhaustive-deps
  return (
    <div className="slow-run" data-testid={`slow-run-${estimator}`}>
      <p className="quick-note">{estimator.toUpperCase()} is not a quick estimator: it runs as a job on the server.</p>
      <div className="toolbar">
        <button type="button" disabled={busy || running} onClick={() => void submit()}>
          {running ? "Running…" : jobId ? "Run again as a job" : "Run as a job"}
        </button>
        {jobId ? <a href={`#/jobs?job=${jobId}`}>job {status ?? "…"}</a> : null}
      </div>
      {running && !trace ? (
        <div role="status" className="small">
          {/* no samples yet (queued, compiling, or a server without live traces) */}
          <progress aria-label="job progress" />
          {last ? <span className="muted"> {last}</span> : null}
        </div>
      ) : null}
      {trace && !handedOver && status !== "failed" && status !== "cancelled" ? (
        <div role="status" aria-live="off">
          <LiveTracePlot trace={trace} height={180} testId={`live-${estimator}`} unit={trace.state_names.length ? "samples" : "steps"} />
          {last && running ? <p className="muted small">{last}</p> : null}
        </div>
      ) : null}
      {status === "failed" || status === "cancelled" ? <div className="field-error" role="alert">job {status}: {live.job?.error ?? last ?? ""}</div> : null}
      {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
    </div>
  );
}
