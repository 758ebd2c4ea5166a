// Display downsampling. The API already downsamples traces to the plot's width; the browser
// still has to (a) cope with series longer than the pixels it has (e.g. a resized window or a
// full-resolution trace from a job), and (b) draw ±2σ bands and dB curves from what it got.
// Min/max envelopes keep spikes visible, which plain decimation would hide.

export type Series = ArrayLike<number | null>;

/**
 * Min/max envelope: split [0, n) into `buckets` equal index ranges and keep, per bucket, the
 * points at the minimum and the maximum (in time order). Returns indices into the input, so the
 * same selection can be applied to every series that shares the time axis.
 */
export function minMaxIndices(y: Series, buckets: number): number[] {
  const n = y.length;
  if (buckets <= 0) throw new Error("buckets: must be positive");
  if (n <= 2 * buckets) return Array.from({ length: n }, (_, i) => i);
  const out: number[] = [];
  for (let b = 0; b < buckets; b++) {
    const lo = Math.floor((b * n) / buckets);
    const hi = Math.floor(((b + 1) * n) / buckets);
    let iMin = -1;
    let iMax = -1;
    for (let i = lo; i < hi; i++) {
      const v = y[i];
      if (v === null || Number.isNaN(v)) continue;
      if (iMin < 0 || v < (y[iMin] as number)) iMin = i;
      if (iMax < 0 || v > (y[iMax] as number)) iMax = i;
    }
    if (iMin < 0) {
      out.push(lo); // all-missing bucket: keep one point so the gap shows
    } else if (iMin === iMax) {
      out.push(iMin);
    } else {
      out.push(Math.min(iMin, iMax), Math.max(iMin, iMax));
    }
  }
  return out;
}

/** Union of the min/max envelopes of several series, so none of their extremes is lost. */
export function envelopeIndices(series: Series[], buckets: number): number[] {
  if (series.length === 0) return [];
  const n = series[0].length;
  if (n <= 2 * buckets) return Array.from({ length: n }, (_, i) => i);
  const keep = new Uint8Array(n);
  for (const s of series) for (const i of minMaxIndices(s, buckets)) keep[i] = 1;
  keep[0] = 1;
  keep[n - 1] = 1;
  const out: number[] = [];
  for (let i = 0; i < n; i++) if (keep[i]) out.push(i);
  return out;
}

export function pick(y: Series, idx: number[]): (number | null)[] {
  return idx.map((i) => {
    const v = y[i];
    return v === null || v === undefined || Number.isNaN(v) ? null : v;
  });
}

/**
 * Downsample a set of series sharing the time axis `t` to about `width` pixels (two points per
 * pixel column at most). Returns uPlot-shaped data: [t, ...series].
 */
export function downsampleForDisplay(t: Series, series: Series[], width: number): (number | null)[][] {
  for (const s of series) {
    if (s.length !== t.length) throw new Error(`series: length ${s.length} differs from t (${t.length})`);
  }
  const idx = envelopeIndices(series.length ? series : [t], Math.max(1, Math.floor(width)));
  return [pick(t, idx), ...series.map((s) => pick(s, idx))];
}

/** ±k·σ band edges; missing σ gives missing edges (no band drawn there). */
export function band(mean: Series, std: Series, k = 2): { lower: (number | null)[]; upper: (number | null)[] } {
  const lower: (number | null)[] = [];
  const upper: (number | null)[] = [];
  for (let i = 0; i < mean.length; i++) {
    const m = mean[i];
    const s = std[i];
    if (m === null || s === null || !Number.isFinite(m) || !Number.isFinite(s)) {
      lower.push(null);
      upper.push(null);
    } else {
      lower.push(m - k * s);
      upper.push(m + k * s);
    }
  }
  return { lower, upper };
}

/** 20·log10(x) for an RMSE curve in dB, as the thesis plots it; x ≤ 0 has no dB value. */
export function toDb(y: Series): (number | null)[] {
  return Array.from({ length: y.length }, (_, i) => {
    const v = y[i];
    return v !== null && v > 0 && Number.isFinite(v) ? 20 * Math.log10(v) : null;
  });
}
