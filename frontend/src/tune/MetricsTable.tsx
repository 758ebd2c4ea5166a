// Metrics of every estimator side by side, each with its change against the card's baseline
// (the pinned run, else the card's first run); timing changes are coloured only above the
// card's measured run-to-run jitter.
import { METRIC_DEFINITIONS } from "../compare/metricNames";
import { fmt } from "../forms/logscale";
import { baselineTitle, timingChange } from "./changes";
import type { Column, RunState } from "./EstimatorCard";
import { change, fmtChange, metricRows, type Metrics } from "./metrics";
import type { RunView } from "./traceData";

export function MetricsTable({ columns, runs, views, units }: {
  columns: Column[];
  runs: Record<string, RunState>;
  views: RunView[];
  units: Record<string, string>;
}) {
  const rows = metricRows(views[0]?.result.metrics, units);
  const shown = columns.filter((c) => views.some((v) => v.id === c.id));
  // once per card, not per cell (toLocaleTimeString is slow; the table renders on every step)
  const titles = new Map(shown.map((c) => [c.id, baselineTitle(c.baseline)]));
  return (
    <section className="panel" aria-label="Metrics">
      <table className="data metrics" data-testid="metrics-table">
        <caption className="visually-hidden">Metrics per estimator, with the change against each card's baseline run</caption>
        <thead>
          <tr>
            <th scope="col">metric</th>
            {shown.map((c) => {
              const v = views.find((x) => x.id === c.id)!;
              return (
                <th scope="col" key={c.id} colSpan={2} title={titles.get(c.id)}>
                  {/* the card's colour as a swatch: text in it fails WCAG contrast on the panel */}
                  <span className="swatch" style={{ background: c.color }} aria-hidden="true" />
                  {v.label}
                  <span className="muted small baseline-kind" data-testid={`baseline-kind-${c.id}`}> {c.baseline?.pinned ? "vs pinned" : "vs first run"}</span>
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
                const base = c.baseline?.metrics as Metrics | undefined;
                const before = base ? row.get(base) : undefined;
                const tc = row.key === "tps" ? timingChange(now, before, st?.timings) : null;
                const ch = tc ?? change(now, before, row.lowerIsBetter);
                const title = tc
                  ? `${titles.get(c.id)}; coloured only beyond this card's run-to-run jitter (${tc.jitter === null ? "not measured yet" : `±${(100 * tc.jitter).toFixed(0)} %`})`
                  : titles.get(c.id);
                return [
                  <td key={`${c.id}-v`} data-metric={row.key}>{fmt(now ?? null, 4)}</td>,
                  <td key={`${c.id}-d`} className={ch.better === null ? "muted" : ch.better ? "better" : "worse"} title={title}>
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
