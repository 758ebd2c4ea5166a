// "N sweep" on a card with a window length N (the Gauss–Newton MHE): one click runs the card's
// settings at several N as quick runs, one after the other, and plots ARMSE and time per
// sample against N (the thesis's window study). N values the server answers "too slow for a
// quick run" end the sweep with its reason.
import { useEffect, useRef, useState } from "react";
import { errorText } from "../components/status";
import type { ConfigValue } from "../forms/SchemaForm";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { notQuickReason, quickRun } from "./EstimatorCard";

export const SWEEP_N = [2, 5, 10, 15, 20, 30, 40, 60];

export interface SweepPoint {
  N: number;
  armse: Record<string, number | null>;
  tps: number | null;
}

/** The variable a sweep plots: SOC when there, else the first with a value. */
export function sweepVariable(points: SweepPoint[]): string | null {
  const names = Object.keys(points[0]?.armse ?? {});
  return names.find((n) => n.toLowerCase() === "soc") ?? names[0] ?? null;
}

export function NSweep({ dataset, model, config, index }: { dataset: string; model: string; config: ConfigValue; index: number }) {
  const [points, setPoints] = useState<SweepPoint[]>([]);
  const [running, setRunning] = useState<number | null>(null);
  const [note, setNote] = useState<string | null>(null);
  const [error, setError] = useState<unknown>(null);
  const ctl = useRef<AbortController | null>(null);
  useEffect(() => () => ctl.current?.abort(), []);

  const start = async () => {
    ctl.current?.abort();
    const c = new AbortController();
    ctl.current = c;
    setPoints([]);
    setNote(null);
    setError(null);
    const got: SweepPoint[] = [];
    try {
      for (const N of SWEEP_N) {
        setRunning(N);
        try {
          // two points per trace: only the metrics matter here
          const r = await quickRun({ dataset, model, config: { ...config, N }, width: 2 }, c.signal);
          got.push({ N, armse: r.metrics.armse, tps: r.metrics.time_per_sample_s ?? null });
          setPoints([...got]);
        } catch (e) {
          const reason = notQuickReason(e);
          if (!reason) throw e;
          setNote(`stopped at N = ${N}: ${reason}`);
          break;
        }
      }
    } catch (e) {
      if (!c.signal.aborted) setError(e);
    } finally {
      if (ctl.current === c) setRunning(null);
    }
  };

  const v = sweepVariable(points);
  const xs = points.map((p) => p.N);
  return (
    <>
      <button type="button" className="secondary small" onClick={() => void start()} disabled={running !== null} data-testid={`n-sweep-${index + 1}`}
        title={`Run these settings at N = ${SWEEP_N.join(", ")} and plot ARMSE and time per sample against N`}>
        {running !== null ? `N sweep: N = ${running}…` : "N sweep"}
      </button>
      {points.length || note || error ? (
        <div className="n-sweep" data-testid={`n-sweep-result-${index + 1}`} data-points={points.length}>
          {v ? (
            <TimeSeriesPlot title={`ARMSE of ${v} against N`} xLabel="window N [samples]" yLabel={`ARMSE ${v}`} xKind="value" height={150}
              series={[{ label: `ARMSE ${v}`, color: "#1f77b4", width: 1.6, points: false }]}
              data={[xs, points.map((p) => p.armse[v] ?? null)]} testId={`n-sweep-armse-${index + 1}`} downloads />
          ) : null}
          {points.length ? (
            <TimeSeriesPlot title="Time per sample against N" xLabel="window N [samples]" yLabel="time per sample [µs]" xKind="value" height={150}
              series={[{ label: "µs per sample", color: "#d62728", width: 1.6 }]}
              data={[xs, points.map((p) => (p.tps === null ? null : p.tps * 1e6))]} testId={`n-sweep-time-${index + 1}`} downloads />
          ) : null}
          {note ? <p className="small muted">{note}</p> : null}
          {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
        </div>
      ) : null}
    </>
  );
}
