// Accuracy–speed scatter (log–log SVG): one point per tuning, x = time per sample, y = the
// metric's mean. SVG so it exports to PNG without a plotting library's help.
import { forwardRef, useState } from "react";
import { fmt } from "../forms/logscale";

export interface Point {
  x: number;
  y: number;
  label: string;
  color: string;
  best?: boolean;
}

const W = 640;
const H = 360;
const M = { l: 70, r: 16, t: 28, b: 48 };

export function logTicks(lo: number, hi: number): number[] {
  const out: number[] = [];
  for (let e = Math.floor(Math.log10(lo)); e <= Math.ceil(Math.log10(hi)); e++) out.push(10 ** e);
  return out;
}

export const Scatter = forwardRef<SVGSVGElement, { points: Point[]; xLabel: string; yLabel: string; title: string }>(function Scatter(
  { points, xLabel, yLabel, title },
  ref,
) {
  // a point's label shows while it is hovered or focused (labels of close points would overlap)
  const [active, setActive] = useState<number | null>(null);
  const ok = points.filter((p) => p.x > 0 && p.y > 0 && Number.isFinite(p.x) && Number.isFinite(p.y));
  if (!ok.length) return <p className="muted">No tuning has both a {yLabel} and a time per sample yet.</p>;
  const xs = ok.map((p) => Math.log10(p.x));
  const ys = ok.map((p) => Math.log10(p.y));
  const pad = (a: number, b: number) => (b - a < 1e-9 ? [a - 0.5, b + 0.5] : [a - 0.08 * (b - a), b + 0.08 * (b - a)]);
  const [x0, x1] = pad(Math.min(...xs), Math.max(...xs));
  const [y0, y1] = pad(Math.min(...ys), Math.max(...ys));
  const sx = (v: number) => M.l + ((Math.log10(v) - x0) / (x1 - x0)) * (W - M.l - M.r);
  const sy = (v: number) => H - M.b - ((Math.log10(v) - y0) / (y1 - y0)) * (H - M.t - M.b);
  const xt = logTicks(10 ** x0, 10 ** x1).filter((t) => Math.log10(t) >= x0 && Math.log10(t) <= x1);
  const yt = logTicks(10 ** y0, 10 ** y1).filter((t) => Math.log10(t) >= y0 && Math.log10(t) <= y1);
  return (
    <svg ref={ref} viewBox={`0 0 ${W} ${H}`} width="100%" role="img" aria-label={`${title}: ${yLabel} against ${xLabel}`} className="scatter" xmlns="http://www.w3.org/2000/svg" data-testid="scatter">
      <rect x="0" y="0" width={W} height={H} fill="#fff" />
      <text x={W / 2} y={18} textAnchor="middle" fontSize="14" fontWeight="600">{title}</text>
      {xt.map((t) => (
        <g key={`x${t}`}>
          <line x1={sx(t)} x2={sx(t)} y1={M.t} y2={H - M.b} stroke="#e5e7eb" />
          <text x={sx(t)} y={H - M.b + 16} textAnchor="middle" fontSize="11">{fmt(t, 1)}</text>
        </g>
      ))}
      {yt.map((t) => (
        <g key={`y${t}`}>
          <line x1={M.l} x2={W - M.r} y1={sy(t)} y2={sy(t)} stroke="#e5e7eb" />
          <text x={M.l - 6} y={sy(t) + 4} textAnchor="end" fontSize="11">{fmt(t, 1)}</text>
        </g>
      ))}
      <rect x={M.l} y={M.t} width={W - M.l - M.r} height={H - M.t - M.b} fill="none" stroke="#9ca3af" />
      <text x={(M.l + W - M.r) / 2} y={H - 10} textAnchor="middle" fontSize="12">{xLabel}</text>
      <text transform={`translate(16 ${(M.t + H - M.b) / 2}) rotate(-90)`} textAnchor="middle" fontSize="12">{yLabel}</text>
      {ok.map((p, i) => (
        <circle
          key={i}
          cx={sx(p.x)}
          cy={sy(p.y)}
          r={p.best ? 6 : 4.5}
          fill={p.color}
          stroke={p.best ? "#111" : "#fff"}
          strokeWidth={p.best ? 2 : 1}
          tabIndex={0}
          role="img"
          aria-label={`${p.label}${p.best ? " (best)" : ""}: ${fmt(p.y, 4)} at ${fmt(p.x, 3)} s/sample`}
          data-testid="scatter-point"
          onMouseEnter={() => setActive(i)}
          onMouseLeave={() => setActive((a) => (a === i ? null : a))}
          onFocus={() => setActive(i)}
          onBlur={() => setActive((a) => (a === i ? null : a))}
        >
          <title>{`${p.label}: ${fmt(p.y, 4)} at ${fmt(p.x, 3)} s/sample`}</title>
        </circle>
      ))}
      {active !== null && ok[active] ? (() => {
        const p = ok[active];
        const right = sx(p.x) > W * 0.6;
        const text = `${p.label}${p.best ? " (best)" : ""}: ${fmt(p.y, 3)}`;
        const w = Math.min(W - M.l, 6.2 * text.length + 10);
        const x = right ? sx(p.x) - 10 - w : sx(p.x) + 10;
        const y = Math.max(M.t, sy(p.y) - 26);
        return (
          <g pointerEvents="none" data-testid="scatter-label">
            <rect x={x} y={y} width={w} height={20} rx={3} fill="#111827" opacity={0.88} />
            <text x={x + 5} y={y + 14} fontSize="11" fill="#fff">{text}</text>
          </g>
        );
      })() : null}
    </svg>
  );
});

/** Render an SVG element to a PNG data URL (2× for sharpness). */
export async function svgToPng(svg: SVGSVGElement, scale = 2): Promise<string> {
  const xml = new XMLSerializer().serializeToString(svg);
  const img = new Image();
  const url = URL.createObjectURL(new Blob([xml], { type: "image/svg+xml" }));
  try {
    await new Promise<void>((resolve, reject) => {
      img.onload = () => resolve();
      img.onerror = () => reject(new Error("png: the SVG could not be rendered"));
      img.src = url;
    });
    const c = document.createElement("canvas");
    c.width = W * scale;
    c.height = H * scale;
    const ctx = c.getContext("2d")!;
    ctx.scale(scale, scale);
    ctx.drawImage(img, 0, 0, W, H);
    return c.toDataURL("image/png");
  } finally {
    URL.revokeObjectURL(url);
  }
}

export function download(name: string, href: string): void {
  const a = document.createElement("a");
  a.href = href;
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}
