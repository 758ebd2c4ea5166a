// The Jobs page's detail of one job: useJobDetail (useJobDetail.ts) fetches, re-reads and
// reshapes the job's data; the parts below (header, progress, live runs, log, finished-runs
// plot, runs table, report) only draw their props. The job's live events come from the page,
// which holds them (the job list reads the same events).
import { useMemo, useState } from "react";
import type { JobResults } from "../api/views";
import { ErrorBox, Loading, errorText } from "../components/status";
import { DataTable } from "../components/DataTable";
import { fmt } from "../forms/logscale";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import type { AsyncState } from "../useAsync";
import { JobOutputs } from "./JobOutputs";
import { LiveRecordingLinks, LiveRecordingViewer } from "./LiveRecording";
import { LiveTracePlot } from "./LiveTracePlot";
import type { LiveTrace } from "./liveTrace";
import { ReportTable } from "./ReportTable";
import { finishedRunsPlot, jobCounts, progressText } from "./jobStatus";
import { useJobDetail, type RunsTableRow } from "./useJobDetail";
import { FINAL, type JobLive, type JobRow, type LogLine, type RunEvent } from "./useJobEvents";

const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];
// live plots of running runs shown at once (the others still count in the progress)
const MAX_LIVE = 4;

function JobHeader({ job, jobId, connected, onCancel, cancelError }: { job: JobRow; jobId: string; connected: boolean; onCancel: () => void; cancelError: unknown }) {
  const final = FINAL.includes(job.status);
  return (
    <>
      <div className="toolbar">
        <h2>{job.name}</h2>
        <span className={`badge ${job.status}`} data-testid="job-status">{job.status}</span>
        <span className="muted small">{connected ? "live" : final ? "" : "reconnecting / polling"}</span>
        {!final ? (
          <button type="button" className="danger" disabled={job.cancel_requested} onClick={onCancel}>
            {job.cancel_requested ? "Cancelling…" : "Cancel job"}
          </button>
        ) : null}
        <a href={`#/recording?job=${jobId}`}>comparison recording</a>
      </div>
      {cancelError ? <div className="field-error" role="alert">{errorText(cancelError)}</div> : null}
      {job.error ? <div className="state state-error">{job.error}</div> : null}
    </>
  );
}

function JobProgressBar({ job }: { job: JobRow }) {
  const { done, all } = jobCounts(job.progress);
  return (
    <label className="stack small" data-testid="job-progress" data-done={done} data-total={all}>
      {progressText(job)}
      <progress max={Math.max(1, all)} value={done} />
    </label>
  );
}

function RunningRuns({ running, jobId }: { running: LiveTrace[]; jobId: string }) {
  const [recording, setRecording] = useState<string | null>(null);
  const recordingRun = running.find((t) => t.run_id === recording);
  if (!running.length) return null;
  return (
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
  );
}

function JobLog({ logs }: { logs: LogLine[] }) {
  return (
    <div>
      <h3>Log</h3>
      <pre className="log" aria-live="polite" aria-label="Job log" tabIndex={0} data-testid="job-log">
        {logs.length ? logs.map((l) => `${(l.ts ?? "").slice(11, 19)} ${l.level.padEnd(7)} ${l.message}`).join("\n") : "(no log lines yet)"}
      </pre>
    </div>
  );
}

function FinishedRuns({ runs }: { runs: RunEvent[] }) {
  const variables = useMemo(() => {
    const first = runs.find((r) => r.partial);
    return first?.partial ? Object.keys(first.partial.estimate) : [];
  }, [runs]);
  const [variable, setVariable] = useState("");
  const v = variable || variables[0] || "";
  const plot = useMemo(() => finishedRunsPlot(runs, v, PALETTE), [runs, v]);
  return (
    <div className="job-finished-plot">
      <h3>
        Finished runs{" "}
        {variables.length ? (
          <select aria-label="Variable of the finished-runs plot" value={v} onChange={(e) => setVariable(e.target.value)}>
            {variables.map((x) => <option key={x}>{x}</option>)}
          </select>
        ) : null}
      </h3>
      {plot ? (
        <TimeSeriesPlot title={`${v}: estimates of ${plot.runs} finished run${plot.runs === 1 ? "" : "s"}, one line per tuning`} xLabel="time [s]" yLabel={v} series={plot.series} data={plot.data} height={240} testId="job-live-plot" />
      ) : (
        <p className="muted">Traces of finished runs appear here as they complete.</p>
      )}
    </div>
  );
}

function RunsTable({ rows, loading }: { rows: RunsTableRow[] | undefined; loading: boolean }) {
  if (!rows?.length) return <p className="muted">{loading ? "loading runs…" : "No runs stored yet."}</p>;
  return (
    <DataTable testId="job-runs" columns={["label", "seed", "noise", "status", "time per sample [s]", "recording"]}>
      {rows.map((r) => (
        <tr key={r.id} data-status={r.status}>
          <td>{r.label}</td>
          <td>{r.seed ?? "—"}</td>
          <td>{fmt(r.noise)}</td>
          <td><span className={`badge ${r.status}`}>{r.status}</span>{r.error ? <span className="field-error"> {r.error}</span> : null}</td>
          <td>{fmt(r.timePerSample)}</td>
          <td>
            {r.recording ? <a href={`#/recording?run=${encodeURIComponent(r.id)}`} aria-label={`open the recording of ${r.label} seed ${r.seed ?? "–"}`}>open</a> : null}
            {r.scene ? <> <a href={`#/scene?run=${encodeURIComponent(r.id)}`} aria-label={`3-D view of ${r.label} seed ${r.seed ?? "–"}`}>3-D</a></> : null}
            {r.status !== "succeeded" ? "—" : null}
          </td>
        </tr>
      ))}
    </DataTable>
  );
}

function JobReport({ final, results }: { final: boolean; results: AsyncState<JobResults | null> }) {
  if (!final) return <p className="muted">The summary with the published values appears when the job has finished.</p>;
  if (results.error) return <ErrorBox error={results.error} retry={results.reload} />;
  if (!results.data) return <Loading what="the report" />;
  return <ReportTable rows={results.data.summary} />;
}

/** One job: its live state comes from the page (`live`), which also feeds the job list. */
export function JobDetail({ jobId, live }: { jobId: string; live: JobLive }) {
  const d = useJobDetail(jobId, live);
  const job = d.job;
  if (live.error && !job) return <ErrorBox error={new Error(live.error)} />;
  if (!job) return <Loading what="the job" />;
  return (
    <section className="panel job-detail" aria-label={`Job ${job.name}`} data-testid="job-detail" data-status={job.status}>
      <JobHeader job={job} jobId={jobId} connected={live.connected} onCancel={d.cancel} cancelError={d.cancelError} />
      <JobProgressBar job={job} />
      {!d.final ? <RunningRuns running={d.running} jobId={jobId} /> : null}
      <div className="grid2">
        <JobLog logs={live.logs} />
        <FinishedRuns runs={d.plotRuns} />
      </div>
      <h3>Runs</h3>
      <RunsTable rows={d.runs} loading={d.runsLoading} />
      <h3>Report</h3>
      <JobReport final={d.final} results={d.results} />
      {d.final ? (
        <>
          <h3>Report file and figures</h3>
          <JobOutputs jobId={jobId} />
        </>
      ) : null}
    </section>
  );
}
