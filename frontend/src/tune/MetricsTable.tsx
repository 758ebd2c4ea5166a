// Metrics of every estimator side by side, each with its change against the previous setting.
import { METRIC_DEFINITIONS } from "../compare/metricNames";
import { fmt } from "../forms/logscale";
import type { Column, RunState } from "./EstimatorCard";
import { change, fmtChange, metricRows } from "./metrics";
import type { RunView } from "./traceData";

export function MetricsTable({ columns, runs, views, units }: {
  columns: Column[];
  runs: Record<string, RunState>;
  views: RunView[];
  units: Record<string, string>;
}) {
  const rows = metricRows(views[0]?.result.metrics, units);
  const shown = columns.filter((c) => views.some((v) => v.id === c.id));
  return (
    <section className="panel" aria-label="Metrics">
      <table className="data metrics" data-testid="metrics-table">
        <caption className="visually-hidden">Metrics per estimator, with the change against the previous setting</caption>
        <thead>
          <tr>
            <th scope="col">metric</th>
            {shown.map((c) => {
              const v = views.find((x) => x.id === c.id)!;
              return (
                <th scope="col" key={c.id} colSpan={2} style={{ color: c.color }}>
                  {v.label}
                </th>
              );
            })}
          </tr>
        </thead>
        <tbody>
          {rows.map((row) => (
            <tr key={row.key}>
              <th scope="row">
                {row.label}
                {row.unit ? <span className="unit"> [{row.unit}]</span> : null}
              </th>
              {shown.map((c) => {
                const st = runs[c.id];
                const now = st?.result ? row.get(st.result.metrics) : undefined;
                const before = st?.previous ? row.get(st.previous.metrics) : undefined;
                const ch = change(now, before, row.lowerIsBetter);
                return [
                  <td key={`${c.id}-v`} data-metric={row.key}>{fmt(now ?? null, 4)}</td>,
                  <td key={`${c.id}-d`} className={ch.better === null ? "muted" : ch.better ? "better" : "worse"} title="change against the previous setting">
                    {fmtChange(ch)}
                  </td>,
                ];
              })}
            </tr>
          ))}
        </tbody>
      </table>
      <p className="muted small">{METRIC_DEFINITIONS}</p>
    </section>
  );
}
