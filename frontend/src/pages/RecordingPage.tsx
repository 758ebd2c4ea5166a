// Recording view: the Rerun web viewer (pinned to the SDK's version, 0.33.0) opening a run's or
// a job's .rrd served by the API, with a download link for sharing the file. The page names the
// run and its job, and a picker switches between the job's runs (or recent runs) and the job's
// comparison recording. The recordings' plots open fitted to the whole run (viz/rerun.py).
import { useState } from "react";
import { api } from "../api/client";
import type { JobRow, StoredRun } from "../api/views";
import { RerunViewer } from "../components/RerunViewer";
import { Empty, Loading } from "../components/status";
import { fmt } from "../forms/logscale";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

/** The API path of the recording for a run or a job id. */
export function recordingPath(kind: "run" | "job", id: string): string {
  return `/api/${kind === "run" ? "runs" : "jobs"}/${encodeURIComponent(id)}/recording.rrd`;
}

/** How a run reads in the picker and the title: "EKF · seed 3 · noise 0.01". */
export function runTitle(r: Pick<StoredRun, "label" | "estimator" | "seed" | "noise">): string {
  return [r.label || r.estimator, r.seed !== null && r.seed !== undefined ? `seed ${r.seed}` : null, r.noise ? `noise ${r.noise}` : null].filter(Boolean).join(" · ");
}

/** The job id of a REST run id (`<job id>:<run id>`), or null for a saved quick run. */
export function jobOfRun(runId: string): string | null {
  const m = /^([0-9a-f]{32}):/.exec(runId);
  return m ? m[1] : null;
}

interface Context {
  run: StoredRun | null;
  job: JobRow | null;
  runs: StoredRun[];
}

export default function RecordingPage() {
  const [q, setQ] = useQueryState("recording");
  const run = q.get("run");
  const job = q.get("job");
  const kind = run ? "run" : job ? "job" : null;
  const id = run ?? job ?? "";
  const [entered, setEntered] = useState("");
  const path = kind ? recordingPath(kind, id) : "";
  // check the file exists before starting the viewer, so a missing one is a clear message
  const head = useAsync(
    async (signal) => {
      if (!path) return null;
      // GET (the route has no HEAD); read the headers only, then drop the body
      const g = await fetch(path, { signal });
      if (g.ok) {
        void g.body?.cancel();
        return { size: Number(g.headers.get("content-length") ?? 0) };
      }
      let detail = `${g.status} ${g.statusText}`;
      try {
        detail = ((await g.json()) as { detail?: string }).detail ?? detail;
      } catch {
        /* keep the status line */
      }
      throw new Error(detail);
    },
    [path],
  );
  // what is open (run, its job) and what else can be opened (the job's runs, else recent runs)
  const jobId = job ?? (run ? jobOfRun(run) : null);
  const ctx = useAsync(
    async (signal): Promise<Context> => {
      const r = run ? ((await api.get("/api/runs/{run_id}", { path: { run_id: run }, signal }).catch(() => null)) as StoredRun | null) : null;
      const jid = jobId ?? r?.job_id ?? null;
      const j = jid ? ((await api.get("/api/jobs/{job_id}", { path: { job_id: jid }, signal }).catch(() => null)) as JobRow | null) : null;
      const runs = jid
        ? ((await api.get("/api/jobs/{job_id}/runs", { path: { job_id: jid }, signal })) as StoredRun[])
        : ((await api.get("/api/runs", { query: { limit: 100, status: "succeeded" }, signal })) as StoredRun[]);
      return { run: r, job: j, runs: runs.filter((x) => x.status === "succeeded" && x.has_trace) };
    },
    [run, jobId],
  );
  const c = ctx.data;
  const title = kind === "run" ? (c?.run ? runTitle(c.run) : run) : c?.job ? `all runs of ${c.job.name}` : job;
  const pickValue = run ? `run:${run}` : job ? `job:${job}` : "";

  return (
    <section className="panel recording" aria-label="Recording">
      <div className="toolbar">
        <h1>Recording</h1>
        {kind ? (
          <span data-testid="recording-title">
            <strong>{title}</strong>
            {c?.job ? (
              <span className="muted">
                {" "}
                · job <a href={`#/jobs?job=${c.job.id}`}>{c.job.name}</a>
              </span>
            ) : c?.run ? (
              <span className="muted"> · saved quick run</span>
            ) : null}
            {c?.run ? <span className="muted small"> · {c.run.estimator} on {c.run.dataset}</span> : null}
          </span>
        ) : null}
        {c && c.runs.length ? (
          <label>
            Open{" "}
            <select
              aria-label="Recording to open"
              data-testid="recording-picker"
              value={pickValue}
              onChange={(e) => {
                const [k, v] = [e.target.value.slice(0, e.target.value.indexOf(":")), e.target.value.slice(e.target.value.indexOf(":") + 1)];
                setQ(k === "run" ? { run: v, job: null } : { job: v, run: null });
              }}
            >
              {!pickValue ? <option value="">choose a run…</option> : null}
              {c.job ? <option value={`job:${c.job.id}`}>all runs of {c.job.name} (comparison)</option> : null}
              {c.runs.map((r) => (
                <option key={r.id} value={`run:${r.id}`}>
                  {runTitle(r)}
                  {!c.job ? ` · ${r.dataset}` : ""}
                </option>
              ))}
              {run && !c.runs.some((r) => r.id === run) ? <option value={`run:${run}`}>{title}</option> : null}
            </select>
          </label>
        ) : null}
        <form
          className="toolbar"
          onSubmit={(e) => {
            e.preventDefault();
            if (entered.trim()) setQ({ run: entered.trim(), job: null });
          }}
        >
          <label>
            run id{" "}
            <input type="text" value={entered} onChange={(e) => setEntered(e.target.value)} placeholder="from the Jobs page" />
          </label>
          <button type="submit" className="secondary">Open</button>
        </form>
        {path && head.data ? (
          <a href={path} download={`${kind}-${id}.rrd`} data-testid="rrd-download">
            Download .rrd ({(head.data.size / 1024).toFixed(0)} kB)
          </a>
        ) : null}
      </div>
      {c?.run?.metrics && typeof c.run.metrics.time_per_sample_s === "number" ? (
        <p className="muted small">time per sample {fmt(c.run.metrics.time_per_sample_s, 3)} s · every plot opens on the whole run; RMSE(t) has one panel per unit</p>
      ) : null}
      {!kind ? (
        ctx.loading ? null : (
          <Empty title="No recording open">
            Pick a run above, open one from the <a href="#/jobs">Jobs</a> page (the “open” link of a finished run), or enter a run id.
          </Empty>
        )
      ) : head.loading ? (
        <Loading what="the recording" />
      ) : head.error ? (
        <div className="state state-error" role="alert" data-testid="recording-error">
          Cannot open the recording of {kind} {id}: {String((head.error as Error).message ?? head.error)}
        </div>
      ) : (
        <RerunViewer key={path} path={path} height="75vh" testId="rerun-viewer" label={`Rerun viewer: ${title ?? id}`} />
      )}
    </section>
  );
}
