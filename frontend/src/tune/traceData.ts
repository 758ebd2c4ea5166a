// From quick-run traces (API, already downsampled to the plot width) to uPlot data for each
// Tune plot. Pure functions: the page only decides which plots to show.
import type { QuickRunResult, TraceChannel, Traces } from "../api/views";
import type { BandSpec, SeriesSpec } from "../plots/TimeSeriesPlot";
import { toDb } from "../plots/downsample";
import { chi2Quantile } from "../plots/chi2";

/**
 * Line width of every Tune trace [CSS px]: one device pixel at the usual pixel ratio, which
 * Chromium's software canvas draws as a hairline. Wider lines are stroked as polygons: with
 * four cards the visible plots took ≈ 30 ms of main-thread raster per slider step at 1.2–1.8 px,
 * ≈ 6 ms at 1 px (tests/e2e/profile-tune.mjs).
 */
const LINE = 1;

export interface RunView {
  id: string;
  label: string;
  color: string;
  result: QuickRunResult;
}

export interface PlotData {
  series: SeriesSpec[];
  data: (number | null)[][];
  bands: BandSpec[];
  yRange?: [number, number];
  note?: string;
}

export function channel(tr: Traces, name: string): TraceChannel | undefined {
  return tr.channels.find((c) => c.name === name);
}

/** Translucent fill of a #rrggbb colour. */
export function alpha(color: string, a: number): string {
  const m = /^#([0-9a-f]{2})([0-9a-f]{2})([0-9a-f]{2})$/i.exec(color);
  if (!m) return color;
  return `rgba(${parseInt(m[1], 16)}, ${parseInt(m[2], 16)}, ${parseInt(m[3], 16)}, ${a})`;
}

/** Runs whose traces share the first run's time axis (same dataset, same width). */
function aligned(runs: RunView[]): { t: number[]; runs: RunView[] } | null {
  const first = runs.find((r) => r.result.traces.t);
  if (!first?.result.traces.t) return null;
  const t = first.result.traces.t;
  return { t, runs: runs.filter((r) => r.result.traces.t?.length === t.length) };
}

/** Parameter states (augmented, zero dynamics) are shown in their own panel. */
export function isParameterState(name: string, description = ""): boolean {
  return /\bparameter\b|augmented/i.test(description) || /^(mu_?p|μp|R_?s|R_?p|C_?p|R0|R1|C1)$/i.test(name);
}

/** Estimate ±2σ of one state for every run, with the truth when the dataset has it. */
export function stateData(runs: RunView[], variable: string): PlotData | null {
  const al = aligned(runs);
  if (!al) return null;
  const series: SeriesSpec[] = [];
  const data: (number | null)[][] = [al.t];
  const bands: BandSpec[] = [];
  // a state that is also measured (a wheel speed, a velocity) shows its measurements too
  const meas = al.runs.map((r) => channel(r.result.traces, `measurement:${variable}`)).find(Boolean);
  if (meas) {
    series.push({ label: "measured", color: "#9aa0a8", width: LINE });
    data.push(meas.y);
  }
  const truth = al.runs.map((r) => channel(r.result.traces, `truth:${variable}`)).find(Boolean);
  for (const r of al.runs) {
    const est = channel(r.result.traces, `estimate:${variable}`);
    if (!est) continue;
    series.push({ label: r.label, color: r.color, width: LINE });
    data.push(est.y);
    if (est.band_lo && est.band_hi) {
      const i = series.length;
      series.push({ label: `${r.label} +2σ`, color: r.color, helper: true });
      series.push({ label: `${r.label} −2σ`, color: r.color, helper: true });
      data.push(est.band_hi, est.band_lo);
      bands.push({ upper: i, lower: i + 1, fill: alpha(r.color, 0.15) });
    }
  }
  // the truth last: drawn on top of every estimate and band
  if (truth) {
    series.push({ label: "truth", color: "#111111", width: LINE, dash: [6, 3] });
    data.push(truth.y);
  }
  return series.length ? { series, data, bands } : null;
}

/** Whether any run carries the truth of a variable (plot titles say "vs truth" only then). */
export function hasTruth(runs: RunView[], variable: string): boolean {
  return runs.some((r) => Boolean(channel(r.result.traces, `truth:${variable}`)));
}

/** The plot without its ±2σ bands (their helper series and fills). */
export function withoutBands(pd: PlotData | null): PlotData | null {
  if (!pd || !pd.bands.length) return pd;
  const drop = new Set(pd.bands.flatMap((b) => [b.upper, b.lower]));
  const keep = pd.series.map((_s, i) => i).filter((i) => !drop.has(i));
  return { ...pd, series: keep.map((i) => pd.series[i]), data: [pd.data[0], ...keep.map((i) => pd.data[i + 1])], bands: [] };
}

/** Measured output (bucket envelope as a band) and each run's fitted output z − residual. */
export function outputData(runs: RunView[], output: string): PlotData | null {
  const al = aligned(runs);
  if (!al) return null;
  const meas = al.runs.map((r) => channel(r.result.traces, `measurement:${output}`)).find(Boolean);
  if (!meas) return null;
  const series: SeriesSpec[] = [{ label: "measured", color: "#8a8f98", width: LINE }];
  const data: (number | null)[][] = [al.t, meas.y];
  const bands: BandSpec[] = [];
  if (meas.lo && meas.hi) {
    series.push({ label: "measured max", color: "#8a8f98", helper: true }, { label: "measured min", color: "#8a8f98", helper: true });
    data.push(meas.hi, meas.lo);
    bands.push({ upper: 1, lower: 2, fill: "rgba(138, 143, 152, 0.25)" });
  }
  for (const r of al.runs) {
    const res = channel(r.result.traces, `residual:${output}`);
    if (!res) continue;
    // bucket means are linear, so mean(z) − mean(z − h) is exactly mean(h)
    const fitted = meas.y.map((z, i) => (z === null || res.y[i] === null ? null : z - (res.y[i] as number)));
    series.push({ label: `${r.label} h(x̂)`, color: r.color, width: LINE });
    data.push(fitted);
  }
  return { series, data, bands };
}

/** Output residuals z − h(x̂) of every run. */
export function residualData(runs: RunView[], output: string): PlotData | null {
  const al = aligned(runs);
  if (!al) return null;
  const series: SeriesSpec[] = [];
  const data: (number | null)[][] = [al.t];
  for (const r of al.runs) {
    const res = channel(r.result.traces, `residual:${output}`);
    if (!res) continue;
    series.push({ label: r.label, color: r.color, width: LINE });
    data.push(res.y);
  }
  return series.length ? { series, data, bands: [] } : null;
}

/**
 * RMSE(t) in dB of one state. With one realisation RMSE(t) = |e(t)|; the trace carries bucket
 * means, so this is |mean error per bucket| — exact when the trace was not merged.
 */
export function rmseDbData(runs: RunView[], variable: string): PlotData | null {
  const al = aligned(runs);
  if (!al) return null;
  const series: SeriesSpec[] = [];
  const data: (number | null)[][] = [al.t];
  for (const r of al.runs) {
    const est = channel(r.result.traces, `estimate:${variable}`);
    const tru = channel(r.result.traces, `truth:${variable}`);
    if (!est || !tru) continue;
    const err = est.y.map((x, i) => (x === null || tru.y[i] === null ? null : Math.abs(x - (tru.y[i] as number))));
    series.push({ label: r.label, color: r.color, width: LINE });
    data.push(toDb(err));
  }
  return series.length ? { series, data, bands: [] } : null;
}

/**
 * NIS of every run with the 95 % χ² band. When the trace was merged each point is the mean of
 * k samples' NIS, which is χ²(k·nz)/k-distributed for a consistent filter: the band narrows.
 */
export function nisData(runs: RunView[], nz: number): PlotData | null {
  const al = aligned(runs);
  if (!al || nz < 1) return null;
  const series: SeriesSpec[] = [];
  const data: (number | null)[][] = [al.t];
  for (const r of al.runs) {
    const nis = channel(r.result.traces, "nis");
    if (!nis) continue;
    series.push({ label: r.label, color: r.color, width: LINE });
    data.push(nis.y);
  }
  if (!series.length) return null;
  const samples = al.runs[0].result.traces.samples;
  const k = Math.max(1, samples / al.t.length);
  const dof = k * nz;
  const lo = chi2Quantile(0.025, dof) / k;
  const hi = chi2Quantile(0.975, dof) / k;
  const i = series.length;
  series.push({ label: "χ² 97.5 %", color: "#1e7d32", width: LINE, dash: [4, 4] });
  series.push({ label: "χ² 2.5 %", color: "#1e7d32", width: LINE, dash: [4, 4] });
  data.push(al.t.map(() => hi), al.t.map(() => lo));
  const note =
    k > 1.5
      ? `each point is the mean of ${k.toFixed(0)} samples; band: χ²(${dof.toFixed(0)})/${k.toFixed(0)}, 95 %`
      : `band: χ²(${nz}), 95 %`;
  return { series, data, bands: [{ upper: i, lower: i + 1, fill: "rgba(30, 125, 50, 0.08)" }], note };
}

