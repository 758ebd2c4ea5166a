// A finished job's report.md (as `estune run` writes it, rendered as formatted Markdown with
// its figures loaded from the job's artifact URLs) and the PNG figures the report does not embed.
import { useMemo } from "react";
import { ApiError, api } from "../api/client";
import { ErrorBox, Loading } from "../components/status";
import { useAsync } from "../useAsync";
import { Markdown, type UrlResolver } from "./Markdown";
import { imageSources, parseMarkdown } from "./markdown";

interface Figure {
  name: string;
  url: string;
}

/**
 * URLs of a job's report: relative names of stored figures become their artifact URLs, http(s)
 * links stay, anything else relative (files the service does not serve) is dropped.
 */
export function figureResolver(figures: Figure[]): UrlResolver {
  const byName = new Map(figures.map((f) => [f.name, f.url]));
  return (url) => {
    if (/^https?:\/\//i.test(url)) return url;
    const name = url.replace(/^\.\//, "");
    return byName.get(name) ?? null;
  };
}

interface Outputs {
  report: string | null;
  figures: Figure[];
}

export async function loadOutputs(jobId: string, signal: AbortSignal): Promise<Outputs> {
  const figures = (await api.get("/api/jobs/{job_id}/figures", { path: { job_id: jobId }, signal }));
  let report: string | null = null;
  try {
    report = await api.get("/api/jobs/{job_id}/report", { path: { job_id: jobId }, signal });
  } catch (e) {
    // 404: the job left no report (e.g. it failed before writing one)
    if (!(e instanceof ApiError) || e.status !== 404) throw e;
  }
  return { report, figures };
}

export function JobOutputs({ jobId }: { jobId: string }) {
  const out = useAsync((signal) => loadOutputs(jobId, signal), [jobId]);
  const report = out.data?.report ?? null;
  const figures = useMemo(() => out.data?.figures ?? [], [out.data]);
  const resolve = useMemo(() => figureResolver(figures), [figures]);
  // figures the report embeds are shown in place; the others are listed after it
  const embedded = useMemo(() => new Set(report ? imageSources(parseMarkdown(report)).map((u) => u.replace(/^\.\//, "")) : []), [report]);
  if (out.error) return <ErrorBox error={out.error} retry={out.reload} />;
  if (!out.data) return <Loading what="the report file and figures" />;
  const others = figures.filter((f) => !embedded.has(f.name));
  return (
    <div className="job-outputs">
      {report ? (
        <article className="report" aria-label="report.md" data-testid="job-report-md">
          <Markdown source={report} resolveUrl={resolve} headingOffset={2} />
          <p className="small">
            <a href={`/api/jobs/${encodeURIComponent(jobId)}/report`} download="report.md">download report.md</a>
          </p>
        </article>
      ) : (
        <p className="muted">This job has no report.md.</p>
      )}
      {others.length ? (
        <div className="figures">
          {others.map((f) => (
            <figure key={f.name}>
              <img src={f.url} alt={f.name} loading="lazy" style={{ maxWidth: "100%" }} />
              <figcaption>{f.name}</figcaption>
            </figure>
          ))}
        </div>
      ) : !figures.length ? (
        <p className="muted">No figures.</p>
      ) : null}
    </div>
  );
}
