// What the metrics table's change column compares with (a card's baseline run, not its last
// intermediate slider position) and when a timing change is more than run-to-run jitter.
import { change, type Change } from "./metrics";

/** Timings kept per card for the jitter estimate. */
export const TIMING_HISTORY = 6;
/** Fewer timings than this: no jitter estimate yet, so no timing change is coloured. */
export const MIN_TIMINGS = 3;

/** The card's last timings with a new one appended (at most TIMING_HISTORY). */
export function pushTiming(history: number[] | undefined, t: number | null | undefined): number[] {
  const h = [...(history ?? [])];
  if (t !== null && t !== undefined && Number.isFinite(t) && t > 0) h.push(t);
  return h.slice(-TIMING_HISTORY);
}

function median(xs: number[]): number {
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
}

/**
 * Run-to-run jitter of a card's time per sample: the largest relative distance of one of its
 * last timings from their median; null with fewer than MIN_TIMINGS timings.
 */
export function timingJitter(history: number[] | undefined): number | null {
  const h = (history ?? []).filter((x) => Number.isFinite(x) && x > 0);
  if (h.length < MIN_TIMINGS) return null;
  const med = median(h);
  return Math.max(...h.map((x) => Math.abs(x - med) / med));
}

/**
 * A timing change: its relative value always, better/worse only when it exceeds the card's
 * jitter (and at least 10 %); unknown jitter colours nothing.
 */
export function timingChange(now: number | null | undefined, before: number | null | undefined, history: number[] | undefined): Change & { jitter: number | null } {
  const c = change(now, before, true);
  const jitter = timingJitter(history);
  if (c.relative === null || jitter === null || Math.abs(c.relative) <= Math.max(jitter, 0.1)) return { ...c, better: null, jitter };
  return { ...c, jitter };
}

/** Words for the change column's title: what the change is measured against. */
export function baselineTitle(b: { pinned: boolean; at: string } | undefined): string {
  if (!b) return "no baseline yet";
  const at = b.at ? new Date(b.at).toLocaleTimeString() : "";
  return b.pinned ? `change against the pinned run${at ? ` (${at})` : ""}` : `change against this card's first run${at ? ` (${at})` : ""}`;
}
