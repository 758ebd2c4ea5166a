// Series helpers for the plots. Traces arrive downsampled to the plot's width (the API's
// downsample.py keeps min/max envelopes), so the browser only derives curves from them.

export type Series = ArrayLike<number | null>;

/** 20·log10(x) for an RMSE curve in dB, as the thesis plots it; x ≤ 0 has no dB value. */
export function toDb(y: Series): (number | null)[] {
  return Array.from({ length: y.length }, (_, i) => {
    const v = y[i];
    return v !== null && v > 0 && Number.isFinite(v) ? 20 * Math.log10(v) : null;
  });
}
