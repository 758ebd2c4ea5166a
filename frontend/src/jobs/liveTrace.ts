// Live traces of running runs from the job WebSocket: "trace" events carry the samples
// start, start + stride, … < done of one run's estimate (and truth); the connect-time snapshot
// carries each running run's trace so far (one merged chunk). mergeChunk folds them into one
// trace per run, whatever order or how often they arrive. Pure functions (unit-tested).

export type Num = number | null;

/** One "trace" event (or a snapshot's merged trace) as the API sends it. */
export interface TraceChunk {
  run_id: string;
  label?: string;
  done: number;
  total: number;
  start: number;
  stride: number;
  t: Num[];
  state_names: string[];
  x_hat: Num[][];
  x_true: Num[][] | null;
  flags?: number[];
  /** the server's per-run chunk counter (a snapshot entry: the last chunk it holds) */
  seq?: number;
}

/** Everything received of one run so far, on the sample indices `k` (sorted, unique). */
export interface LiveTrace {
  run_id: string;
  label: string;
  done: number;
  total: number;
  state_names: string[];
  k: number[];
  t: Num[];
  /** per state, aligned with k */
  x_hat: Num[][];
  x_true: Num[][] | null;
  flags: number[];
  /** the run's final "run" event has arrived */
  finished?: boolean;
  /** how many times the run started over (a retry): plots keyed on it rebuild */
  restarts: number;
  /** the highest chunk counter seen (when the server numbers its chunks) */
  seq?: number;
}

const isNum = (v: unknown): v is number => typeof v === "number" && Number.isFinite(v);
const isNumOrNull = (v: unknown) => v === null || isNum(v);
const isSeries = (v: unknown, n: number) => Array.isArray(v) && v.length === n && v.every(isNumOrNull);

/** Validate a WebSocket message as a trace chunk (null if malformed: it is dropped). */
export function parseChunk(msg: Record<string, unknown>): TraceChunk | null {
  const { run_id, done, total, start, stride, t, state_names, x_hat, x_true, flags, label, seq } = msg;
  if (typeof run_id !== "string" || !run_id) return null;
  if (![done, total, start, stride].every((v) => isNum(v) && Number.isInteger(v) && v >= 0)) return null;
  if ((stride as number) < 1 || !Array.isArray(t) || !t.every(isNumOrNull)) return null;
  if (!Array.isArray(state_names) || !state_names.every((s) => typeof s === "string")) return null;
  const n = t.length;
  if (!Array.isArray(x_hat) || x_hat.length !== state_names.length || !x_hat.every((s) => isSeries(s, n))) return null;
  if (x_true !== null && x_true !== undefined && (!Array.isArray(x_true) || x_true.length !== state_names.length || !x_true.every((s) => isSeries(s, n)))) return null;
  if (flags !== undefined && flags !== null && (!Array.isArray(flags) || flags.length !== n || !flags.every(isNum))) return null;
  return {
    run_id,
    label: typeof label === "string" ? label : undefined,
    done: done as number,
    total: total as number,
    start: start as number,
    stride: stride as number,
    t: t as Num[],
    state_names: state_names as string[],
    x_hat: x_hat as Num[][],
    x_true: (x_true as Num[][] | null | undefined) ?? null,
    flags: (flags as number[] | null | undefined) ?? undefined,
    seq: isNum(seq) ? seq : undefined,
  };
}

/** The chunk's samples as (index, position in the chunk), cut at `done`. */
function chunkIndices(c: TraceChunk): number[] {
  const out: number[] = [];
  for (let i = 0; i < c.t.length; i++) {
    const k = c.start + i * c.stride;
    if (k >= c.done) break;
    out.push(k);
  }
  return out;
}

function fromChunk(c: TraceChunk, restarts = 0): LiveTrace {
  const ks = chunkIndices(c);
  const n = ks.length;
  return {
    run_id: c.run_id,
    label: c.label ?? c.run_id,
    done: c.done,
    total: c.total,
    state_names: c.state_names,
    k: ks,
    t: c.t.slice(0, n),
    x_hat: c.x_hat.map((s) => s.slice(0, n)),
    x_true: c.x_true ? c.x_true.map((s) => s.slice(0, n)) : null,
    flags: (c.flags ?? []).slice(0, n).concat(Array(Math.max(0, n - (c.flags?.length ?? 0))).fill(0)),
    restarts,
    seq: c.seq,
  };
}

const sameNames = (a: string[], b: string[]) => a.length === b.length && a.every((x, i) => x === b[i]);

/**
 * Does the chunk start a new attempt of the run (a retry, or a second estimator run in the same
 * worker context)? Numbered chunks (`seq`): a newer chunk from sample 0 after earlier ones does
 * (the API's contract); an older or repeated number never does. Without numbers: a chunk from
 * sample 0 whose values differ from the ones we hold for the same samples does, a repeat does
 * not.
 */
function startsOver(prev: LiveTrace, c: TraceChunk): boolean {
  if (!sameNames(prev.state_names, c.state_names) || c.total !== prev.total) return true;
  if (c.start !== 0 || !prev.k.length) return false;
  if (c.seq !== undefined && prev.seq !== undefined) return c.seq > prev.seq;
  const ks = chunkIndices(c);
  let p = 0;
  for (let i = 0; i < ks.length; i++) {
    while (p < prev.k.length && prev.k[p] < ks[i]) p++;
    if (p >= prev.k.length) break;
    if (prev.k[p] !== ks[i]) continue;
    for (let j = 0; j < c.x_hat.length; j++) if (prev.x_hat[j][p] !== c.x_hat[j][i]) return true;
  }
  return false;
}

/** Fold one chunk into a run's trace (prev undefined: the first chunk of the run). */
export function mergeChunk(prev: LiveTrace | undefined, c: TraceChunk): LiveTrace {
  // no samples yet (only progress, or nothing): the chunk starts the trace
  if (!prev || (!prev.k.length && !prev.state_names.length)) return fromChunk(c, prev?.restarts ?? 0);
  if (startsOver(prev, c)) return fromChunk(c, prev.restarts + 1);
  const add = fromChunk(c);
  const label = c.label ?? prev.label;
  const done = Math.max(prev.done, c.done);
  const seq = c.seq === undefined ? prev.seq : Math.max(prev.seq ?? 0, c.seq);
  const nx = prev.state_names.length;
  const truth = prev.x_true ?? add.x_true;
  if (!add.k.length) return { ...prev, label, done, seq };
  const last = prev.k.length ? prev.k[prev.k.length - 1] : -1;
  // common case: the chunk continues where the trace ends
  if (add.k[0] > last) {
    const pad = (xs: Num[][] | null, n: number) => xs ?? Array.from({ length: nx }, () => Array<Num>(n).fill(null));
    return {
      ...prev,
      label,
      done,
      seq,
      k: prev.k.concat(add.k),
      t: prev.t.concat(add.t),
      x_hat: prev.x_hat.map((s, j) => s.concat(add.x_hat[j])),
      x_true: truth ? pad(prev.x_true, prev.k.length).map((s, j) => s.concat(pad(add.x_true, add.k.length)[j])) : null,
      flags: prev.flags.concat(add.flags),
    };
  }
  // out of order or overlapping: merge by sample index (a sample we already hold is kept)
  const at = new Map<number, { src: LiveTrace; i: number }>();
  add.k.forEach((k, i) => at.set(k, { src: add, i }));
  prev.k.forEach((k, i) => at.set(k, { src: prev, i }));
  const ks = [...at.keys()].sort((a, b) => a - b);
  const pick = <T,>(get: (src: LiveTrace, i: number) => T) => ks.map((k) => {
    const { src, i } = at.get(k)!;
    return get(src, i);
  });
  return {
    ...prev,
    label,
    done,
    seq,
    k: ks,
    t: pick((s, i) => s.t[i]),
    x_hat: prev.state_names.map((_, j) => pick((s, i) => s.x_hat[j][i])),
    x_true: truth ? prev.state_names.map((_, j) => pick((s, i) => s.x_true?.[j][i] ?? null)) : null,
    flags: pick((s, i) => s.flags[i] ?? 0),
  };
}

/** Progress of a run without samples (run_progress events, e.g. NNMHE training epochs). */
export function mergeProgress(prev: LiveTrace | undefined, run_id: string, done: number, total: number): LiveTrace {
  if (!prev) return { run_id, label: run_id, done, total, state_names: [], k: [], t: [], x_hat: [], x_true: null, flags: [], restarts: 0 };
  return { ...prev, done: total === prev.total ? Math.max(prev.done, done) : done, total };
}

/** Fraction done in [0, 1], or null when the total is unknown. */
export function fractionDone(tr: Pick<LiveTrace, "done" | "total">): number | null {
  return tr.total > 0 ? Math.min(1, tr.done / tr.total) : null;
}

/** Samples flagged by the estimator (status != 0) among those received. */
export function flaggedCount(tr: LiveTrace): number {
  return tr.flags.reduce((n, f) => n + (f ? 1 : 0), 0);
}

/**
 * The time axis of the live plot: hours when the whole run (total samples, from the sample
 * spacing seen so far) will span more than three hours, as the Tune page's plots do; decided
 * from the run's length, so the unit does not switch while the trace grows.
 */
export function timeAxis(tr: Pick<LiveTrace, "k" | "t" | "total">): { label: string; scale: number } {
  const i = tr.t.findIndex((v) => v !== null);
  let j = -1;
  for (let n = tr.t.length - 1; n > i; n--) if (tr.t[n] !== null) { j = n; break; }
  if (i < 0 || j < 0 || tr.k[j] === tr.k[i]) return { label: "time [s]", scale: 1 };
  const dt = ((tr.t[j] as number) - (tr.t[i] as number)) / (tr.k[j] - tr.k[i]);
  const end = (tr.t[i] as number) + (tr.total - 1 - tr.k[i]) * dt;
  return end > 3 * 3600 ? { label: "time [h]", scale: 1 / 3600 } : { label: "time [s]", scale: 1 };
}
