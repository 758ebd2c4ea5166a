// Recording view: the Rerun web viewer (pinned to the SDK's version, 0.33.0) opening a run's or
// a job's .rrd served by the API, with a download link for sharing the file.
import { useState } from "react";
import { RerunViewer } from "../components/RerunViewer";
import { Empty, Loading } from "../components/status";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

/** The API path of the recording for a run or a job id. */
export function recordingPath(kind: "run" | "job", id: string): string {
  return `/api/${kind === "run" ? "runs" : "jobs"}/${encodeURIComponent(id)}/recording.rrd`;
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

  return (
    <section className="panel recording" aria-label="Recording">
      <div className="toolbar">
        <h1>Recording</h1>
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
      {!kind ? (
        <Empty title="No recording open">
          Open a run's recording from the <a href="#/jobs">Jobs</a> page (the “open” link of a finished run), or enter a run id above.
        </Empty>
      ) : head.loading ? (
        <Loading what="the recording" />
      ) : head.error ? (
        <div className="state state-error" role="alert" data-testid="recording-error">
          Cannot open the recording of {kind} {id}: {String((head.error as Error).message ?? head.error)}
        </div>
      ) : (
        <RerunViewer path={path} height="75vh" testId="rerun-viewer" />
      )}
    </section>
  );
}
