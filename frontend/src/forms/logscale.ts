// Log-scale slider mapping for covariances: a slider step is a fixed ratio, so 1e-12 and 1e4
// are equally easy to reach. The slider works in integer steps of STEPS_PER_DECADE.

export const STEPS_PER_DECADE = 20;

export interface LogRange {
  /** log10 of the smallest and largest slider value */
  minExp: number;
  maxExp: number;
}

/** A slider range that spans the value with room either side (at least 6 decades each way). */
export function rangeAround(value: number, decades = 6): LogRange {
  const e = value > 0 && Number.isFinite(value) ? Math.log10(value) : 0;
  return { minExp: Math.floor(e) - decades, maxExp: Math.ceil(e) + decades };
}

/** Slider position (integer step) for a value; values ≤ 0 sit at the bottom of the range. */
export function toStep(value: number, r: LogRange): number {
  if (!(value > 0)) return r.minExp * STEPS_PER_DECADE;
  const e = Math.min(r.maxExp, Math.max(r.minExp, Math.log10(value)));
  return Math.round(e * STEPS_PER_DECADE);
}

/** Value for a slider step, rounded to 3 significant digits so typed and slid values agree. */
export function fromStep(step: number): number {
  return roundSig(10 ** (step / STEPS_PER_DECADE), 3);
}

export function roundSig(x: number, digits: number): number {
  if (x === 0 || !Number.isFinite(x)) return x;
  return Number(x.toPrecision(digits));
}

/** Compact number formatting for labels and tables: 1.23e-4, 0.0123, 12.3, 1.23e+5. */
export function fmt(value: number | string | null | undefined, digits = 3): string {
  // stored records may carry numbers as strings (e.g. a noise level); show them as numbers
  const x = typeof value === "string" ? (value.trim() === "" ? NaN : Number(value)) : value;
  if (x === null || x === undefined || Number.isNaN(x)) return "—";
  if (!Number.isFinite(x)) return x > 0 ? "∞" : "−∞";
  if (x === 0) return "0";
  const a = Math.abs(x);
  if (a >= 1e-2 && a < 1e4) return String(Number(x.toPrecision(digits)));
  return x.toExponential(digits - 1).replace("e+", "e");
}

/** Parse typed entry: "1e-3", "0.001", "1 × 10^-3" are all accepted. */
export function parseNumber(text: string): number | null {
  const t = text.trim().replace(/\s*[×x*]\s*10\^/i, "e").replace(/−/g, "-");
  if (t === "") return null;
  const v = Number(t);
  return Number.isFinite(v) ? v : null;
}
