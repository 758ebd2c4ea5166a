// Jobs: submit a job file (one of the repository's jobs/ or an uploaded/edited YAML), follow it
// live (progress, log, finished runs with their traces), cancel it, and read its report with the
// published values beside ours.
import { useEffect, useMemo, useState } from "react";
import { api } from "../api/client";
import type { ExampleJob, Traces } from "../api/views";
import { DataTable } from "../components/DataTable";
import { Empty, ErrorBox, Loading, errorText } from "../components/status";
import { fmt } from "../forms/logscale";
import { FINAL, useJobEvents, type JobRow, type RunEvent } from "../jobs/useJobEvents";
import { ReportTable, type SummaryRow } from "../jobs/ReportTable";
import { JobOutputs } from "../jobs/JobOutputs";
import { LiveRecordingLinks, LiveRecordingViewer } from "../jobs/LiveRecording";
import { LiveTracePlot } from "../jobs/LiveTracePlot";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];

interface StoredRun {
  id: string;
  run_id: string;
  status: string;
  estimator: string;
  label: string;
  seed: number | null;
  noise: number | null;
  metrics: Record<string, unknown> | null;
  error: string | null;
  model?: string;
  has_trace?: boolean;
  /** a control run's record names its closed-loop trajectory file */
  record?: { trajectory?: string } | null;
}

// models the 3-D view can replay (backend viz/scene.py SCENE_MODELS)
const SCENE_MODELS = ["ev_longitudinal", "single_track"];
// live plots of running runs shown at once (the others still count in the progress)
const MAX_LIVE = 4;

function total(progress: Record<string, number> | undefined): { done: number; all: number } {
  const p = progress ?? {};
  const done = (p.succeeded ?? 0) + (p.failed ?? 0) + (p.cancelled ?? 0);
  const all = p.total ?? done + (p.pending ?? 0) + (p.running ?? 0);
  return { done, all };
}

function SubmitPanel({ onSubmitted }: { onSubmitted: (id: string) => void }) {
  const examples = useAsync((signal) => api.get("/api/examples/jobs", { signal }) as unknown as Promise<ExampleJob[]>, []);
  const [pick, setPick] = useState("");
  const [text, setText] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const submit = async () => {
    setBusy(true);
    setError(null);
    try {
      const job = (await api.post("/api/jobs", { body: { yaml: text } })) as unknown as JobRow;
      onSubmitted(job.id);
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <section className="panel" aria-label="Submit a job">
      <h2>Submit a job</h2>
      <div className="numfield">
        <label htmlFor="job-example">From jobs/</label>
        <select
          id="job-example"
          value={pick}
          onChange={(e) => {
            setPick(e.target.value);
            const j = examples.data?.find((x) => x.name === e.target.value);
            if (j?.text) setText(j.text);
          }}
        >
          <option value="">{examples.loading ? "loading…" : "choose a job file…"}</option>
          {(examples.data ?? []).map((j) => (
            <option key={j.name} value={j.name} disabled={Boolean(j.error)}>
              {j.name}
              {j.reproduces?.length ? ` (${j.reproduces.join(", ")})` : ""}
            </option>
          ))}
        </select>
      </div>
      <div className="numfield">
        <label htmlFor="job-upload">or upload</label>
        <input
          id="job-upload"
          type="file"
          accept=".yaml,.yml,.json,text/yaml,application/json"
          onChange={async (e) => {
            const f = e.target.files?.[0];
            if (f) {
              setText(await f.text());
              setPick("");
            }
          }}
        />
      </div>
      <label className="stack">
        Job file (YAML; edit freely — the server validates it)
        <textarea rows={12} spellCheck={false} value={text} onChange={(e) => setText(e.target.value)} className="code" placeholder="job: my-job&#10;model: {name: battery}&#10;…" />
      </label>
      <div className="toolbar">
        <button type="button" disabled={busy || !text.trim()} onClick={() => void submit()}>
          {busy ? "Submitting…" : "Submit job"}
        </button>
        {examples.error ? <span className="field-error">{errorText(examples.error)}</span> : null}
      </div>
      {error ? <div className="field-error" role="alert" data-testid="job-submit-error">{errorText(error)}</div> : null}
    </section>
  );
}

function JobList({ selected, onSelect, refresh }: { selected: string | null; onSelect: (id: string) => void; refresh: number }) {
  const jobs = useAsync((signal) => api.get("/api/jobs", { query: { limit: 50 }, signal }) as unknown as Promise<JobRow[]>, [refresh]);
  if (jobs.loading && !jobs.data) return <Loading what="jobs" />;
  if (jobs.error) return <ErrorBox error={jobs.error} retry={jobs.reload} />;
  if (!jobs.data?.length) return <Empty title="No jobs yet">Pick a job file above and submit it.</Empty>;
  return (
    <section className="panel" aria-label="Jobs">
      <div className="toolbar">
        <h2>Jobs</h2>
        <button type="button" className="link small" onClick={jobs.reload}>refresh</button>
      </div>
      <table className="data">
        <thead>
          <tr>
            <th scope="col">job</th>
            <th scope="col">status</th>
            <th scope="col">runs</th>
            <th scope="col">created</th>
          </tr>
        </thead>
        <tbody>
          {jobs.data.map((j) => {
            const { done, all } = total(j.progress);
            return (
              <tr key={j.id} aria-selected={j.id === selected}>
                <td>
                  <a href={`#/jobs?job=${j.id}`} onClick={(e) => { e.preventDefault(); onSelect(j.id); }}>
                    {j.name}
                  </a>
                </td>
                <td><span className={`badge ${j.status}`}>{j.status}</span></td>
                <td>{done}/{all}</td>
                <td className="muted small">{(j.created_at ?? "").replace("T", " ").slice(0, 19)}</td>
              </tr>
            );
          })}
        </tbody>
      </table>
    </section>
  );
}

function JobDetail({ jobId, onStatus }: { jobId: string; onStatus: (status: string) => void }) {
  const live = useJobEvents(jobId);
  const job = live.job;
  const final = job ? FINAL.includes(job.status) : false;
  // keep the job list in step with the live status
  useEffect(() => {
    if (job?.status) onStatus(job.status);
  }, [job?.status]); // eslint-disable-line react-hooks/exhaustive-deps
  const [runsTick, setRunsTick] = useState(0);
  const [cancelError, setCancelError] = useState<unknown>(null);
  useEffect(() => {
    const t = setTimeout(() => setRunsTick((x) => x + 1), 800);
    return () => clearTimeout(t);
  }, [live.runs.length, final]);
  const runs = useAsync((signal) => api.get("/api/jobs/{job_id}/runs", { path: { job_id: jobId }, signal }) as unknown as Promise<StoredRun[]>, [jobId, runsTick]);
  const results = useAsync(
    (signal) => (final ? (api.get("/api/jobs/{job_id}/results", { path: { job_id: jobId }, signal }) as unknown as Promise<{ summary: SummaryRow[]; spec?: Record<string, unknown> }>) : Promise.resolve(null)),
    [jobId, final],
  );

  // a job that finished before the page opened has no live events: read its stored traces
  const hasLive = live.runs.some((r) => r.partial);
  const stored = useAsync(async (signal): Promise<RunEvent[]> => {
    if (hasLive || !final || !runs.data) return [];
    const ok = runs.data.filter((r) => r.status === "succeeded").slice(0, 8);
    return Promise.all(
      ok.map(async (r) => {
        const tr = (await api.get("/api/runs/{run_id}/trace", { path: { run_id: r.id }, query: { width: 300 }, signal })) as unknown as Traces;
        const pick = (role: string) =>
          Object.fromEntries(tr.channels.filter((c) => c.role === role).map((c) => [c.variable, c.y]));
        return { run_id: r.run_id, status: r.status, label: r.label, seed: r.seed, noise: r.noise, partial: { t: tr.t ?? [], estimate: pick("estimate"), truth: pick("truth") } };
      }),
    );
  }, [hasLive, final, runs.data]);
  const plotRuns = hasLive ? live.runs : (stored.data ?? []);

  // live plot: the first variable of the finished runs' partial traces
  const variables = useMemo(() => {
    const first = plotRuns.find((r) => r.partial);
    return first?.partial ? Object.keys(first.partial.estimate) : [];
  }, [plotRuns]);
  const [variable, setVariable] = useState("");
  const v = variable || variables[0] || "";
  const plot = useMemo(() => {
    const withTrace = plotRuns.filter((r) => r.partial && r.partial.estimate[v]).slice(-8);
    if (!withTrace.length) return null;
    const t = withTrace[0].partial!.t;
    const same = withTrace.filter((r) => r.partial!.t.length === t.length);
    const truth = same.find((r) => r.partial!.truth[v])?.partial!.truth[v];
    const series = [
      ...(truth ? [{ label: "truth", color: "#111111", dash: [6, 3] }] : []),
      ...same.map((r, i) => ({ label: `${r.label} seed ${r.seed ?? "–"}`, color: PALETTE[i % PALETTE.length], width: 1.3 })),
    ];
    const data = [t, ...(truth ? [truth] : []), ...same.map((r) => r.partial!.estimate[v])];
    return { series, data };
  }, [plotRuns, v]);

  const running = Object.values(live.traces).filter((t) => !t.finished);
  // the run whose live recording is open (full width, below the live plots)
  const [recording, setRecording] = useState<string | null>(null);
  const recordingRun = running.find((t) => t.run_id === recording);

  if (live.error && !job) return <ErrorBox error={new Error(live.error)} />;
  if (!job) return <Loading what="the job" />;
  const { done, all } = total(job.progress);
  return (
    <section className="panel job-detail" aria-label={`Job ${job.name}`} data-testid="job-detail" data-status={job.status}>
      <div className="toolbar">
        <h2>{job.name}</h2>
        <span className={`badge ${job.status}`} data-testid="job-status">{job.status}</span>
        <span className="muted small">{live.connected ? "live" : final ? "" : "reconnecting / polling"}</span>
        {!final ? (
          <button
            type="button"
            className="danger"
            disabled={job.cancel_requested}
            onClick={async () => {
              setCancelError(null);
              try {
                await api.post("/api/jobs/{job_id}/cancel", { path: { job_id: jobId } });
              } catch (e) {
                setCancelError(e);
              }
            }}
          >
            {job.cancel_requested ? "Cancelling…" : "Cancel job"}
          </button>
        ) : null}
        <a href={`#/recording?job=${jobId}`}>comparison recording</a>
      </div>
      {cancelError ? <div className="field-error" role="alert">{errorText(cancelError)}</div> : null}
      {job.error ? <div className="state state-error">{job.error}</div> : null}
      <label className="stack small">
        Progress: {done} of {all} runs finished
        {job.progress?.failed ? `, ${job.progress.failed} failed` : ""}
        <progress max={Math.max(1, all)} value={done} />
      </label>
      {running.length && !final ? (
        <section aria-label="Running runs" data-testid="job-live-runs">
          <h3>
            Running now <span className="muted small">(live trace{running.length > 1 ? "s" : ""}{running.length > MAX_LIVE ? `, first ${MAX_LIVE} of ${running.length}` : ""})</span>
          </h3>
          <div className="grid2">
            {running.slice(0, MAX_LIVE).map((tr, i) => (
              <div key={tr.run_id}>
                <LiveTracePlot trace={tr} color={PALETTE[i % PALETTE.length]} height={180} testId={`job-live-${i}`} />
                {tr.state_names.length ? (
                  <LiveRecordingLinks jobId={jobId} runId={tr.run_id} open={recording === tr.run_id} onToggle={() => setRecording((r) => (r === tr.run_id ? null : tr.run_id))} />
                ) : null}
              </div>
            ))}
          </div>
          {recordingRun ? <LiveRecordingViewer jobId={jobId} runId={recordingRun.run_id} label={recordingRun.label} /> : null}
        </section>
      ) : null}
      <div className="grid2">
        <div>
          <h3>Log</h3>
          <pre className="log" aria-live="polite" data-testid="job-log">
            {live.logs.length ? live.logs.map((l) => `${(l.ts ?? "").slice(11, 19)} ${l.level.padEnd(7)} ${l.message}`).join("\n") : "(no log lines yet)"}
          </pre>
        </div>
        <div>
          <h3>
            Finished runs{" "}
            {variables.length ? (
              <select aria-label="Variable of the live plot" value={v} onChange={(e) => setVariable(e.target.value)}>
                {variables.map((x) => <option key={x}>{x}</option>)}
              </select>
            ) : null}
          </h3>
          {plot ? (
            <TimeSeriesPlot title={`${v}: estimates of the finished runs (latest 8)`} xLabel="time [s]" yLabel={v} series={plot.series} data={plot.data} height={200} testId="job-live-plot" />
          ) : (
            <p className="muted">Traces of finished runs appear here as they complete.</p>
          )}
        </div>
      </div>
      <h3>Runs</h3>
      {runs.data?.length ? (
        <DataTable testId="job-runs" columns={["label", "seed", "noise", "status", "time per sample [s]", "recording"]}>
          {runs.data.map((r) => (
            <tr key={r.id}>
              <td>{r.label}</td>
              <td>{r.seed ?? "—"}</td>
              <td>{fmt(r.noise)}</td>
              <td><span className={`badge ${r.status}`}>{r.status}</span>{r.error ? <span className="field-error"> {r.error}</span> : null}</td>
              <td>{fmt(r.metrics?.time_per_sample_s as number | undefined)}</td>
              <td>
                {r.status === "succeeded" && !r.record?.trajectory ? <a href={`#/recording?run=${r.id}`}>open</a> : null}
                {r.has_trace && SCENE_MODELS.includes(r.model ?? "") ? <> <a href={`#/scene?run=${encodeURIComponent(r.id)}`}>3-D</a></> : null}
                {r.status !== "succeeded" ? "—" : null}
              </td>
            </tr>
          ))}
        </DataTable>
      ) : (
        <p className="muted">{runs.loading ? "loading runs…" : "No runs stored yet."}</p>
      )}
      <h3>Report</h3>
      {!final ? (
        <p className="muted">The summary with the published values appears when the job has finished.</p>
      ) : results.error ? (
        <ErrorBox error={results.error} retry={results.reload} />
      ) : results.data ? (
        <ReportTable rows={results.data.summary ?? []} />
      ) : (
        <Loading what="the report" />
      )}
      {final ? (
        <>
          <h3>Report file and figures</h3>
          <JobOutputs jobId={jobId} />
        </>
      ) : null}
    </section>
  );
}

export default function JobsPage() {
  const [q, setQ] = useQueryState("jobs");
  const jobId = q.get("job");
  const [refresh, setRefresh] = useState(0);
  return (
    <div className="jobs-page">
      <div className="jobs-side">
        <SubmitPanel
          onSubmitted={(id) => {
            setQ({ job: id });
            setRefresh((r) => r + 1);
          }}
        />
        <JobList selected={jobId} onSelect={(id) => setQ({ job: id })} refresh={refresh} />
      </div>
      <div className="jobs-main">
        {jobId ? <JobDetail key={jobId} jobId={jobId} onStatus={() => setRefresh((r) => r + 1)} /> : <Empty title="No job selected">Submit a job file or pick one from the list to follow it here.</Empty>}
      </div>
    </div>
  );
}
