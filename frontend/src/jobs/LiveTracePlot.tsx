// A running run's live trace: a determinate progress bar (samples done of total) and the
// estimate of one state (with the truth when the dataset has it) growing in place as chunks
// arrive. The uPlot chart keeps its layout (title, series) while the run goes, so every chunk is
// a setData, not a rebuild.
import { useId, useMemo, useState } from "react";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { flaggedCount, fractionDone, timeAxis, type LiveTrace } from "./liveTrace";

export interface LiveTracePlotProps {
  trace: LiveTrace;
  color?: string;
  height?: number;
  testId?: string;
  /** "samples" for estimators, e.g. "epochs" for training progress */
  unit?: string;
}

export function LiveProgress({ done, total, unit = "samples", label }: { done: number; total: number; unit?: string; label?: string }) {
  const f = fractionDone({ done, total });
  return (
    <label className="stack small live-progress">
      <span>
        {label ? `${label}: ` : ""}
        {total > 0 ? `${done} of ${total} ${unit}` : `${done} ${unit}`}
        {f !== null ? ` (${Math.round(f * 100)} %)` : ""}
      </span>
      {total > 0 ? <progress max={total} value={Math.min(done, total)} /> : <progress />}
    </label>
  );
}

export function LiveTracePlot({ trace, color = "#1f77b4", height = 200, testId, unit }: LiveTracePlotProps) {
  const selectId = useId();
  const [picked, setPicked] = useState("");
  const names = trace.state_names;
  const variable = names.includes(picked) ? picked : (names.find((n) => /soc/i.test(n)) ?? names[0] ?? "");
  const j = names.indexOf(variable);
  const hasTruth = Boolean(trace.x_true && j >= 0 && trace.x_true[j].some((v) => v !== null));
  const axis = timeAxis(trace);
  const xLabel = axis.label;
  const plot = useMemo(() => {
    if (j < 0 || !trace.k.length) return null;
    const series = [
      ...(hasTruth ? [{ label: "truth", color: "#111111", dash: [6, 3] }] : []),
      { label: `${trace.label} (live)`, color, width: 1.5 },
    ];
    const t = axis.scale === 1 ? trace.t : trace.t.map((v) => (v === null ? null : v * axis.scale));
    const data = [t, ...(hasTruth ? [trace.x_true![j]] : []), trace.x_hat[j]];
    return { series, data };
  }, [trace, j, hasTruth, color, axis.scale]);
  const flagged = flaggedCount(trace);
  return (
    <div className="live-trace" data-testid={testId} data-samples={trace.k.length} data-done={trace.done} data-total={trace.total}>
      <LiveProgress done={trace.done} total={trace.total} unit={unit} label={trace.label} />
      {names.length > 1 ? (
        <div className="numfield small">
          <label htmlFor={selectId}>state</label>
          <select id={selectId} value={variable} onChange={(e) => setPicked(e.target.value)}>
            {names.map((n) => <option key={n}>{n}</option>)}
          </select>
        </div>
      ) : null}
      {plot ? (
        <TimeSeriesPlot
          // a retried run starts a new chart
          key={`${trace.restarts}:${variable}:${hasTruth}`}
          title={`${variable}: live estimate${hasTruth ? " vs truth" : ""}`}
          xLabel={xLabel}
          yLabel={variable}
          series={plot.series}
          data={plot.data}
          height={height}
          testId={testId ? `${testId}-plot` : undefined}
        />
      ) : names.length ? (
        <p className="muted small">Waiting for the first samples…</p>
      ) : null}
      {flagged ? <p className="muted small">{flagged} of the {trace.k.length} samples shown were flagged by the estimator.</p> : null}
    </div>
  );
}
