// A uPlot chart that is created once per series layout and then updated in place with
// setData, so moving a slider never rebuilds the canvas (that is what keeps the Tune page fast).
import { useEffect, useRef, useState } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { downloadBlob, downloadText, fileName, plotCsv } from "./download";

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
  /** plots with the same key share the cursor and the x zoom (drag to zoom, double-click resets) */
  syncKey?: string;
  /** y autoscale from the data at x ≥ yFrom only (skip a start-up transient) */
  yFrom?: number;
  /** PNG and CSV download buttons */
  downloads?: boolean;
}

/** a plot out of view draws new data when it scrolls into view, or once it got none for this
 * long [ms] (the slider rests): while a slider moves only the plots on screen redraw */
const OFFSCREEN_REST_MS = 400;

/** User Timing mark of the first trace on screen, set two animation frames after the first plot
 * with a finite y value was drawn (the frame showing it has been produced); the cold-start
 * benchmark (tests/e2e/bench-first-paint.mjs) reads it */
const FIRST_TRACE_MARK = "estune:first-trace";
let firstTraceMarked = false;

function markFirstTrace(data: TimeSeriesPlotProps["data"]) {
  if (firstTraceMarked || typeof performance === "undefined" || typeof requestAnimationFrame === "undefined") return;
  if (!data.slice(1).some((ys) => ys.some((v) => v !== null && Number.isFinite(v)))) return;
  firstTraceMarked = true;
  requestAnimationFrame(() => requestAnimationFrame(() => performance.mark(FIRST_TRACE_MARK)));
}

// x zoom shared by the plots of one sync key: the zoomed range (null = whole record) and
// the plots that follow it
const zoomGroups = new Map<string, { range: { min: number; max: number } | null; plots: Set<uPlot> }>();
let propagating = false;

function group(key: string) {
  let g = zoomGroups.get(key);
  if (!g) {
    g = { range: null, plots: new Set() };
    zoomGroups.set(key, g);
  }
  return g;
}

/** The x extent of a plot's data (first and last finite x). */
function xExtent(u: uPlot): [number, number] | null {
  const x = u.data[0] as ArrayLike<number | null>;
  let lo: number | null = null;
  let hi: number | null = null;
  for (let i = 0; i < x.length; i++) if (x[i] !== null && Number.isFinite(x[i] as number)) { lo = x[i]; break; }
  for (let i = x.length - 1; i >= 0; i--) if (x[i] !== null && Number.isFinite(x[i] as number)) { hi = x[i]; break; }
  return lo === null || hi === null ? null : [lo, hi];
}

/** The zoom group's range after one plot's x scale was set by the user (null: not zoomed). */
function zoomOf(u: uPlot): { min: number; max: number } | null {
  const { min, max } = u.scales.x;
  const ext = xExtent(u);
  if (min === undefined || max === undefined || min === null || max === null || !ext) return null;
  const tol = 1e-9 * Math.max(1, Math.abs(ext[1] - ext[0]));
  return min <= ext[0] + tol && max >= ext[1] - tol ? null : { min, max };
}

function layoutKey(p: TimeSeriesPlotProps): string {
  return JSON.stringify([p.title, p.xLabel, p.yLabel, p.series, p.bands, p.height, p.yRange, p.xKind, p.syncKey, p.yFrom]);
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
      y: p.yRange ? { range: p.yRange } : { range: (u) => dataRange(u, p.series, p.yFrom) },
    },
    axes: [
      { label: p.xLabel, values: (_u, splits) => splits.map(fmtTick) },
      { label: p.yLabel, size: 64, values: (_u, splits) => splits.map(fmtTick) },
    ],
    legend: { live: true },
    cursor: { drag: { x: true, y: false }, ...(p.syncKey ? { sync: { key: p.syncKey, setSeries: false } } : {}) },
    hooks: {
      // a zoom (drag) or reset (double-click) on one plot of the group moves all of them
      setScale: [
        // the x window on the figure, for tests and the benchmark (linked zoom)
        (u, key) => {
          if (key !== "x") return;
          const fig = u.root.closest("figure");
          fig?.setAttribute("data-xmin", String(u.scales.x.min));
          fig?.setAttribute("data-xmax", String(u.scales.x.max));
        },
        ...(p.syncKey
        ? [
            (u: uPlot, key: string) => {
              if (key !== "x" || propagating) return;
              const g = group(p.syncKey!);
              if (!g.plots.has(u)) return;
              g.range = zoomOf(u);
              propagating = true;
              try {
                for (const o of g.plots) {
                  if (o === u) continue;
                  const ext = xExtent(o);
                  const r = g.range ?? (ext ? { min: ext[0], max: ext[1] } : null);
                  if (r) o.setScale("x", r);
                }
              } finally {
                propagating = false;
              }
            },
          ]
        : []),
      ],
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
export function seriesRange(
  data: ArrayLike<number | null | undefined>[],
  series: SeriesSpec[],
  window?: { from?: number; to?: number },
): [number, number] {
  let lo = Infinity;
  let hi = -Infinity;
  const x = data[0] ?? [];
  const inWindow = (k: number) => {
    if (!window) return true;
    const xv = x[k];
    if (xv === null || xv === undefined) return false;
    return (window.from === undefined || xv >= window.from) && (window.to === undefined || xv <= window.to);
  };
  series.forEach((s, i) => {
    if (s.helper) return;
    const ys = data[i + 1] ?? [];
    for (let k = 0; k < ys.length; k++) {
      if (!inWindow(k)) continue;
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

/** y range of the lines inside the visible x window (a zoom rescales y), from yFrom on. */
function dataRange(u: uPlot, series: SeriesSpec[], yFrom?: number): [number, number] {
  const data = u.data;
  const min = u.scales.x?.min;
  const max = u.scales.x?.max;
  const from = Math.max(min ?? -Infinity, yFrom ?? -Infinity);
  const window = { from: Number.isFinite(from) ? from : undefined, to: max ?? undefined };
  const r = seriesRange(data, series, window);
  // nothing drawn in the window (e.g. all of it before yFrom): the whole record
  return r[0] === 0 && r[1] === 1 ? seriesRange(data, series) : r;
}

/** The plot as a PNG: white background, title, a legend line and the canvas. */
function plotPng(u: uPlot, p: TimeSeriesPlotProps): Promise<Blob> {
  const src = u.ctx.canvas;
  const dpr = src.width / Math.max(1, u.width);
  const head = Math.round(44 * dpr);
  const out = document.createElement("canvas");
  out.width = src.width;
  out.height = src.height + head;
  const ctx = out.getContext("2d")!;
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, out.width, out.height);
  ctx.fillStyle = "#111111";
  ctx.font = `600 ${Math.round(14 * dpr)}px sans-serif`;
  ctx.fillText(p.title, 8 * dpr, 17 * dpr);
  ctx.font = `${Math.round(11 * dpr)}px sans-serif`;
  let x = 8 * dpr;
  for (const s of p.series) {
    if (s.helper) continue;
    ctx.fillStyle = s.color;
    ctx.fillRect(x, 27 * dpr, 14 * dpr, 3 * dpr);
    x += 18 * dpr;
    ctx.fillStyle = "#333333";
    ctx.fillText(s.label, x, 33 * dpr);
    x += ctx.measureText(s.label).width + 14 * dpr;
  }
  ctx.drawImage(src, 0, head);
  return new Promise((resolve, reject) => out.toBlob((b) => (b ? resolve(b) : reject(new Error("PNG: the browser could not encode the canvas"))), "image/png"));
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
    markFirstTrace(latest.current.data);
    plot.current = u;
    const syncKey = latest.current.syncKey;
    const g = syncKey ? group(syncKey) : null;
    g?.plots.add(u);
    if (g?.range) u.setScale("x", g.range);
    const ro = new ResizeObserver(() => {
      const w = Math.max(200, el.clientWidth);
      if (Math.abs(w - u.width) > 2) u.setSize({ width: w, height: u.height });
    });
    ro.observe(el);
    return () => {
      ro.disconnect();
      g?.plots.delete(u);
      u.destroy();
      plot.current = null;
    };
  }, [key]);

  // everything else is an in-place data update: at once for a plot on screen, later for one
  // out of view (OFFSCREEN_REST_MS), so a slider step draws only what the user sees
  const fig = useRef<HTMLElement>(null);
  const version = useRef(0);
  const onScreen = useRef(true);
  const pending = useRef<{ data: TimeSeriesPlotProps["data"]; timer: ReturnType<typeof setTimeout> } | null>(null);
  const apply = (data: TimeSeriesPlotProps["data"]) => {
    if (pending.current) clearTimeout(pending.current.timer);
    pending.current = null;
    if (!plot.current) return;
    plot.current.setData(data as uPlot.AlignedData);
    // new data resets the x scale: keep the group's zoom
    const g = latest.current.syncKey ? zoomGroups.get(latest.current.syncKey) : undefined;
    if (g?.range) {
      propagating = true;
      try {
        plot.current.setScale("x", g.range);
      } finally {
        propagating = false;
      }
    }
    markFirstTrace(data);
    // a counter the browser tests and the benchmark watch for "the plot has new data"
    version.current += 1;
    fig.current?.setAttribute("data-version", String(version.current));
  };
  const applyRef = useRef(apply);
  applyRef.current = apply;
  useEffect(() => {
    const el = fig.current;
    if (!el || typeof IntersectionObserver === "undefined") return;
    const io = new IntersectionObserver(
      (entries) => {
        onScreen.current = entries[entries.length - 1].isIntersecting;
        if (onScreen.current && pending.current) applyRef.current(pending.current.data);
      },
      { rootMargin: "0px" },
    );
    io.observe(el);
    return () => {
      io.disconnect();
      if (pending.current) clearTimeout(pending.current.timer);
      pending.current = null;
    };
  }, []);
  useEffect(() => {
    if (!plot.current) return;
    if (onScreen.current) return apply(props.data);
    // out of view: the newest data, drawn once none came for OFFSCREEN_REST_MS (or in view)
    if (pending.current) clearTimeout(pending.current.timer);
    const timer = setTimeout(() => pending.current && applyRef.current(pending.current.data), OFFSCREEN_REST_MS);
    pending.current = { data: props.data, timer };
  }, [props.data]); // eslint-disable-line react-hooks/exhaustive-deps

  const [downloadError, setDownloadError] = useState<string | null>(null);
  const png = () => {
    const u = plot.current;
    if (!u) return;
    setDownloadError(null);
    plotPng(u, props).then((b) => downloadBlob(fileName(props.title, "png"), b)).catch((e: unknown) => setDownloadError(String(e instanceof Error ? e.message : e)));
  };
  const csv = () => {
    const labels = props.series.map((s) => s.label);
    downloadText(fileName(props.title, "csv"), plotCsv(props.xLabel, labels, props.data), "text/csv");
  };

  return (
    <figure ref={fig} className="plot" data-testid={props.testId} aria-label={`${props.title}: ${props.yLabel} against ${props.xLabel}`}>
      {props.downloads ? (
        <div className="plot-downloads">
          <button type="button" className="link small" onClick={png} aria-label={`Download “${props.title}” as PNG`}>PNG</button>
          <button type="button" className="link small" onClick={csv} aria-label={`Download “${props.title}” data as CSV`}>CSV</button>
        </div>
      ) : null}
      <div ref={host} className="plot-host" />
      {downloadError ? <div className="field-error" role="alert">{downloadError}</div> : null}
    </figure>
  );
}
