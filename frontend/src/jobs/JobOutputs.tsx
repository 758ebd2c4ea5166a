// A finished job's report.md (as `estune run` writes it, shown as preformatted text) and its
// PNG figures, both stored by the service as job artifacts.
import { ApiError, api } from "../api/client";
import { ErrorBox, Loading } from "../components/status";
import { useAsync } from "../useAsync";

interface Figure {
  name: string;
  url: string;
}

interface Outputs {
  report: string | null;
  figures: Figure[];
}

export async function loadOutputs(jobId: string, signal: AbortSignal): Promise<Outputs> {
  const figures = (await api.get("/api/jobs/{job_id}/figures", { path: { job_id: jobId }, signal })) as unknown as Figure[];
  let report: string | null = null;
  try {
    report = (await api.get("/api/jobs/{job_id}/report", { path: { job_id: jobId }, signal })) as unknown as string;
  } catch (e) {
    // 404: the job left no report (e.g. it failed before writing one)
    if (!(e instanceof ApiError) || e.status !== 404) throw e;
  }
  return { report, figures };
}

export function JobOutputs({ jobId }: { jobId: string }) {
  const out = useAsync((signal) => loadOutputs(jobId, signal), [jobId]);
  if (out.error) return <ErrorBox error={out.error} retry={out.reload} />;
  if (!out.data) return <Loading what="the report file and figures" />;
  const { report, figures } = out.data;
  return (
    <div className="job-outputs">
      {report ? (
        <details>
          <summary>report.md</summary>
          <pre className="report-md">{report}</pre>
        </details>
      ) : (
        <p className="muted">This job has no report.md.</p>
      )}
      {figures.length ? (
        <div className="figures">
          {figures.map((f) => (
            <figure key={f.name}>
              <img src={f.url} alt={f.name} loading="lazy" style={{ maxWidth: "100%" }} />
              <figcaption>{f.name}</figcaption>
            </figure>
          ))}
        </div>
      ) : (
        <p className="muted">No figures.</p>
      )}
    </div>
  );
}
