// Jobs: submit a job file (one of the repository's jobs/ or an uploaded/edited YAML), follow it
// live (progress, log, finished runs with their traces), cancel it, and read its report with the
// published values beside ours. The followed job's live events are the one source of its status
// and counts: the list row and the detail both read them (jobs/jobStatus.ts).
import { useEffect, useState } from "react";
import { api } from "../api/client";
import type { JobRow } from "../api/views";
import { Empty, ErrorBox, Loading, errorText } from "../components/status";
import { JobDetail } from "../jobs/JobDetail";
import { anyActive, jobCounts, withLiveRow } from "../jobs/jobStatus";
import { useJobEvents } from "../jobs/useJobEvents";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

function SubmitPanel({ onSubmitted }: { onSubmitted: (id: string) => void }) {
  const examples = useAsync((signal) => api.get("/api/examples/jobs", { signal }), []);
  const [pick, setPick] = useState("");
  const [text, setText] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const submit = async () => {
    setBusy(true);
    setError(null);
    try {
      const job = (await api.post("/api/jobs", { body: { yaml: text } })) as JobRow;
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
            setError(null);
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
              setError(null);
              setText(await f.text());
              setPick("");
            }
          }}
        />
      </div>
      <label className="stack">
        Job file (YAML; edit freely — the server validates it)
        <textarea rows={12} spellCheck={false} value={text} onChange={(e) => { setError(null); setText(e.target.value); }} className="code" placeholder="job: my-job&#10;model: {name: battery}&#10;…" />
      </label>
      <div className="toolbar">
        <button type="button" disabled={busy || !text.trim()} onClick={() => void submit()}>
          {busy ? "Submitting…" : "Submit job"}
        </button>
        {examples.error ? <span className="field-error">the job files cannot be listed: {errorText(examples.error)}</span> : null}
      </div>
      {error ? <div className="field-error" role="alert" data-testid="job-submit-error">{errorText(error)}</div> : null}
    </section>
  );
}

function JobList({ selected, live, onSelect, refresh }: { selected: string | null; live: JobRow | undefined; onSelect: (id: string) => void; refresh: number }) {
  const jobs = useAsync((signal) => api.get("/api/jobs", { query: { limit: 50 }, signal }) as Promise<JobRow[]>, [refresh]);
  // jobs other than the followed one: re-read the list every 3 s while any may still change
  const active = anyActive(jobs.data ?? []);
  const { reload } = jobs;
  useEffect(() => {
    if (!active) return;
    const t = setInterval(reload, 3000);
    return () => clearInterval(t);
  }, [active, reload]);
  if (jobs.loading && !jobs.data) return <Loading what="jobs" />;
  if (jobs.error && !jobs.data) return <ErrorBox error={jobs.error} retry={jobs.reload} />;
  if (!jobs.data?.length) return <Empty title="No jobs yet">Pick a job file above and submit it.</Empty>;
  const rows = withLiveRow(jobs.data, live && live.id === selected ? live : undefined);
  return (
    <section className="panel" aria-label="Jobs">
      <div className="toolbar">
        <h2>Jobs</h2>
        <button type="button" className="link small" onClick={jobs.reload}>refresh</button>
      </div>
      <table className="data" data-testid="job-list">
        <thead>
          <tr>
            <th scope="col">job</th>
            <th scope="col">status</th>
            <th scope="col">runs</th>
            <th scope="col">created</th>
          </tr>
        </thead>
        <tbody>
          {rows.map((j) => {
            const { done, all } = jobCounts(j.progress);
            return (
              <tr key={j.id} aria-selected={j.id === selected} data-job={j.id} data-status={j.status}>
                <td>
                  <a href={`#/jobs?job=${j.id}`} onClick={(e) => { e.preventDefault(); onSelect(j.id); }}>
                    {j.name}
                  </a>
                </td>
                <td><span className={`badge ${j.status}`}>{j.status}</span></td>
                <td data-testid="job-list-count">{done}/{all}</td>
                <td className="muted small">{(j.created_at ?? "").replace("T", " ").slice(0, 19)}</td>
              </tr>
            );
          })}
        </tbody>
      </table>
    </section>
  );
}

export default function JobsPage() {
  const [q, setQ] = useQueryState("jobs");
  const jobId = q.get("job");
  const [refresh, setRefresh] = useState(0);
  const live = useJobEvents(jobId);
  // a status change of the followed job re-reads the list (its other rows too)
  const status = live.job?.status;
  useEffect(() => {
    if (status) setRefresh((r) => r + 1);
  }, [status]);
  return (
    <div className="jobs-page">
      <div className="jobs-side">
        <SubmitPanel
          onSubmitted={(id) => {
            setQ({ job: id });
            setRefresh((r) => r + 1);
          }}
        />
        <JobList selected={jobId} live={live.job} onSelect={(id) => setQ({ job: id })} refresh={refresh} />
      </div>
      <div className="jobs-main">
        {jobId ? <JobDetail key={jobId} jobId={jobId} live={live} /> : <Empty title="No job selected">Submit a job file or pick one from the list to follow it here.</Empty>}
      </div>
    </div>
  );
}
