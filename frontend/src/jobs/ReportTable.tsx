// A job's summary rows (results.json "summary") with the published value beside ours.
import { useState } from "react";
import type { SummaryRow } from "../api/views";
import { METRIC_DEFINITIONS, metricLabel } from "../compare/metricNames";
import { fmt } from "../forms/logscale";
import { defaultReportMetric } from "./jobStatus";

/** ours / published, when both are finite and the published value is not zero. */
export function ratio(ours: number | null, published: number | null): number | null {
  if (ours === null || published === null || !Number.isFinite(ours) || !Number.isFinite(published) || published === 0) return null;
  return ours / published;
}

export function ReportTable({ rows: all }: { rows: SummaryRow[] }) {
  const metrics = [...new Set(all.map((r) => r.metric).filter((m): m is string => Boolean(m)))];
  // open on the metric that has published values (the thesis's definitions), else ARMSE
  const [metric, setMetric] = useState(() => defaultReportMetric(all));
  const [onlyPublished, setOnlyPublished] = useState(false);
  if (!all.length) return <p className="muted">This job has no summary rows.</p>;
  const rows = all.filter((r) => (!metric || r.metric === metric) && (!onlyPublished || typeof r.published === "number"));
  return (
    <div className="table-scroll">
      <div className="toolbar">
        <label>
          metric{" "}
          <select aria-label="Metric of the report" value={metric} onChange={(e) => setMetric(e.target.value)}>
            <option value="">all</option>
            {metrics.map((m) => <option key={m} value={m}>{metricLabel(m)}</option>)}
          </select>
        </label>
        <label className="check">
          <input type="checkbox" checked={onlyPublished} onChange={(e) => setOnlyPublished(e.target.checked)} /> only rows with a published value
        </label>
        <span className="muted small">{rows.length} of {all.length} rows</span>
      </div>
      <p className="muted small">{METRIC_DEFINITIONS} Published values are the thesis's definitions.</p>
      <table className="data" data-testid="job-report">
        <thead>
          <tr>
            <th scope="col">estimator (tuning)</th>
            <th scope="col">variable</th>
            <th scope="col">metric</th>
            <th scope="col">noise</th>
            <th scope="col">ours: mean ± std (n)</th>
            <th scope="col">published</th>
            <th scope="col">ours / published</th>
          </tr>
        </thead>
        <tbody>
          {rows.map((r, i) => {
            const pub = r.published ?? null;
            const q = r.ratio ?? ratio(r.mean ?? null, pub);
            const source = r.source || undefined;
            return (
              <tr key={i}>
                <td>{r.label || r.estimator}</td>
                <td>{r.variable}</td>
                <td title={r.metric ?? undefined}>{metricLabel(r.metric ?? "")}</td>
                <td>{fmt(r.noise)}</td>
                <td>
                  {fmt(r.mean, 4)}
                  {r.std != null && (r.n ?? 0) > 1 ? ` ± ${fmt(r.std, 2)}` : ""} <span className="muted">({r.n})</span>
                </td>
                <td title={source}>
                  {fmt(pub, 4)}
                  {r.published_std ? ` ± ${fmt(r.published_std, 2)}` : ""}
                  {source ? <span className="muted small"> ({source})</span> : null}
                </td>
                <td>{q === null ? "—" : fmt(q, 3)}</td>
              </tr>
            );
          })}
        </tbody>
      </table>
    </div>
  );
}
