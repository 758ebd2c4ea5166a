// A uPlot chart that is created once per series layout and then updated in place with
// setData, so moving a slider never rebuilds the canvas (that is what keeps the Tune page fast).
import { useEffect, useRef } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";

export interface SeriesSpec {
  label: string;
  color: string;
  width?: number;
  dash?: number[];
  /** draw markers only (measurements) */
  points?: boolean;
  /** hidden from the legend and the cursor (band edges) */
  helper?: boolean;
}

export interface BandSpec {
  /** indices into `series` (0-based, excluding x) of the upper and lower edges */
  upper: number;
  lower: number;
  fill: string;
}

export interface TimeSeriesPlotProps {
  title: string;
  xLabel: string;
  yLabel: string;
  series: SeriesSpec[];
  /** [x, ...one array per series] */
  data: (number | null)[][];
  bands?: BandSpec[];
  height?: number;
  /** fixed y range (e.g. a chi-square band) — otherwise auto */
  yRange?: [number, number];
  logX?: boolean;
  xKind?: "time" | "value";
  testId?: string;
}

function layoutKey(p: TimeSeriesPlotProps): string {
  return JSON.stringify([p.title, p.xLabel, p.yLabel, p.series, p.bands, p.height, p.yRange, p.xKind]);
}

function buildOptions(p: TimeSeriesPlotProps, width: number): uPlot.Options {
  const series: uPlot.Series[] = [
    { label: p.xLabel },
    ...p.series.map<uPlot.Series>((s) => ({
      label: s.label,
      stroke: s.color,
      width: s.width ?? 1.5,
      dash: s.dash,
      spanGaps: false,
      points: s.points ? { show: true, size: 3, stroke: s.color, fill: s.color } : { show: false },
      paths: s.points ? () => null : undefined,
      ...(s.helper ? { width: 0, stroke: "transparent" } : {}),
      value: (_u: uPlot, v: number | null) => (v === null || v === undefined ? "—" : fmtTick(v)),
    })),
  ];
  return {
    title: p.title,
    width,
    height: p.height ?? 220,
    series,
    bands: (p.bands ?? []).map((b) => ({ series: [b.upper + 1, b.lower + 1], fill: b.fill })),
    scales: {
      x: { time: false },
      y: p.yRange ? { range: p.yRange } : { range: (u) => dataRange(u, p.series) },
    },
    axes: [
      { label: p.xLabel, values: (_u, splits) => splits.map(fmtTick) },
      { label: p.yLabel, size: 64, values: (_u, splits) => splits.map(fmtTick) },
    ],
    legend: { live: true },
    cursor: { drag: { x: true, y: false } },
    hooks: {
      // band edges are drawn as a fill, not as lines: keep them out of the legend
      init: [
        (u) => {
          const rows = u.root.querySelectorAll<HTMLElement>(".u-legend .u-series");
          p.series.forEach((s, i) => {
            if (s.helper && rows[i + 1]) rows[i + 1].style.display = "none";
          });
        },
      ],
    },
  };
}

/**
 * y range from the drawn lines only: band edges (helper series) may be far wider than the
 * estimate (a large P0), and letting them set the scale would flatten every line.
 */
export function seriesRange(data: ArrayLike<number | null | undefined>[], series: SeriesSpec[]): [number, number] {
  let lo = Infinity;
  let hi = -Infinity;
  series.forEach((s, i) => {
    if (s.helper) return;
    const ys = data[i + 1] ?? [];
    for (let k = 0; k < ys.length; k++) {
      const v = ys[k];
      if (v !== null && v !== undefined && Number.isFinite(v)) {
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
  });
  if (!Number.isFinite(lo)) return [0, 1];
  const pad = hi > lo ? 0.05 * (hi - lo) : Math.max(Math.abs(hi) * 0.05, 1e-12);
  return [lo - pad, hi + pad];
}

function dataRange(u: uPlot, series: SeriesSpec[]): [number, number] {
  return seriesRange(u.data as unknown as (number | null)[][], series);
}

export function fmtTick(v: number): string {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e6 || a < 1e-3) return v.toExponential(1).replace("e+", "e");
  return String(Number(v.toPrecision(4)));
}

export function TimeSeriesPlot(props: TimeSeriesPlotProps) {
  const host = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  const key = layoutKey(props);
  const latest = useRef(props);
  latest.current = props;

  // (re)create only when the layout changes
  useEffect(() => {
    const el = host.current;
    if (!el) return;
    const width = Math.max(200, el.clientWidth);
    const u = new uPlot(buildOptions(latest.current, width), latest.current.data as uPlot.AlignedData, el);
    plot.current = u;
    const ro = new ResizeObserver(() => {
      const w = Math.max(200, el.clientWidth);
      if (Math.abs(w - u.width) > 2) u.setSize({ width: w, height: u.height });
    });
    ro.observe(el);
    return () => {
      ro.disconnect();
      u.destroy();
      plot.current = null;
    };
  }, [key]);

  // everything else is an in-place data update
  const fig = useRef<HTMLElement>(null);
  const version = useRef(0);
  useEffect(() => {
    if (!plot.current) return;
    plot.current.setData(props.data as uPlot.AlignedData);
    // a counter the browser tests and the benchmark watch for "the plot has new data"
    version.current += 1;
    fig.current?.setAttribute("data-version", String(version.current));
  }, [props.data]);

  return (
    <figure ref={fig} className="plot" data-testid={props.testId} aria-label={`${props.title}: ${props.yLabel} against ${props.xLabel}`}>
      <div ref={host} className="plot-host" />
    </figure>
  );
}
