import { describe, expect, it } from "vitest";
import { flaggedCount, fractionDone, mergeChunk, mergeProgress, parseChunk, timeAxis, type LiveTrace, type TraceChunk } from "./liveTrace";
import { replayJobEvents } from "./fixtures/replayJobEvents";
import { fixtureSamples, traceChunks as events, traceMessages } from "./fixtures/traceEvents";

function fold(chunks: TraceChunk[], start?: LiveTrace): LiveTrace {
  return chunks.reduce<LiveTrace | undefined>((tr, c) => mergeChunk(tr, c), start)!;
}

/** What the run sent, sample by sample, straight from the events (the reference). */
function reference(chunks: TraceChunk[]) {
  const soc = new Map<number, number | null>();
  const t = new Map<number, number | null>();
  for (const c of chunks) {
    const j = c.state_names.indexOf("SOC");
    c.t.forEach((tt, i) => {
      const k = c.start + i * c.stride;
      if (k < c.done) {
        soc.set(k, c.x_hat[j][i]);
        t.set(k, tt);
      }
    });
  }
  const ks = [...soc.keys()].sort((a, b) => a - b);
  return { k: ks, soc: ks.map((k) => soc.get(k)), t: ks.map((k) => t.get(k)) };
}

// a fixed permutation (no Math.random: the test must be repeatable)
function shuffled<T>(xs: T[]): T[] {
  const out = xs.slice();
  let seed = 7;
  for (let i = out.length - 1; i > 0; i--) {
    seed = (seed * 1103515245 + 12345) % 2147483648;
    const j = seed % (i + 1);
    [out[i], out[j]] = [out[j], out[i]];
  }
  return out;
}

describe("live trace merging", () => {
  const ref = reference(events);
  const soc = (tr: LiveTrace) => tr.x_hat[tr.state_names.indexOf("SOC")];

  it("the fixture is a real run streamed in several chunks", () => {
    expect(events.length).toBeGreaterThan(4);
    expect(events).toHaveLength(traceMessages.length); // parseChunk accepted every message
    expect(events[events.length - 1].done).toBe(fixtureSamples);
  });

  it("appends chunks in order into one trace per run", () => {
    const tr = fold(events);
    expect(tr.k).toEqual(ref.k);
    expect(soc(tr)).toEqual(ref.soc);
    expect(tr.t).toEqual(ref.t);
    expect(tr.done).toBe(fixtureSamples);
    expect(tr.total).toBe(fixtureSamples);
    expect(tr.x_true).not.toBeNull();
    expect(tr.x_true!.every((s) => s.length === tr.k.length)).toBe(true);
    expect(tr.flags).toHaveLength(tr.k.length);
    expect(flaggedCount(tr)).toBe(events.flatMap((e) => e.flags ?? []).filter(Boolean).length);
    expect(fractionDone(tr)).toBe(1);
    expect(tr.restarts).toBe(0);
  });

  it("gives the same trace from out-of-order and repeated chunks", () => {
    const messy = [...shuffled(events), events[2], events[0], events[5]];
    expect(messy.map((e) => e.start)).not.toEqual(events.map((e) => e.start));
    const tr = fold(messy);
    const inOrder = fold(events);
    expect(tr.k).toEqual(inOrder.k);
    expect(tr.x_hat).toEqual(inOrder.x_hat);
    expect(tr.x_true).toEqual(inOrder.x_true);
    expect(tr.flags).toEqual(inOrder.flags);
    expect(tr.done).toBe(inOrder.done);
    expect(tr.restarts).toBe(0); // a repeated first chunk is not a restart
  });

  it("part way through, done and the samples so far agree", () => {
    const tr = fold(events.slice(0, 3));
    expect(tr.done).toBe(events[2].done);
    expect(tr.k[tr.k.length - 1]).toBeLessThan(tr.done);
    expect(fractionDone(tr)).toBeCloseTo(events[2].done / events[2].total);
  });

  it("continues from the snapshot's merged trace (a page opened mid-run)", () => {
    const head = fold(events.slice(0, 4));
    // the snapshot's entry: one chunk with the whole history so far
    const snapshot: TraceChunk = { run_id: head.run_id, label: head.label, done: head.done, total: head.total, start: 0, stride: events[0].stride, t: head.t, state_names: head.state_names, x_hat: head.x_hat, x_true: head.x_true, flags: head.flags };
    // the live stream goes on, and may repeat the last chunk the snapshot already had
    const tr = fold([snapshot, events[3], ...events.slice(4)]);
    expect(tr.k).toEqual(ref.k);
    expect(soc(tr)).toEqual(ref.soc);
  });

  it("starts over when the run starts again with other values (a retry)", () => {
    const first = fold(events.slice(0, 5));
    const retry: TraceChunk = { ...events[0], x_hat: events[0].x_hat.map((s) => s.map((v) => (v === null ? null : v + 1))) };
    const tr = mergeChunk(first, retry);
    expect(tr.restarts).toBe(1);
    expect(tr.k).toEqual([0]);
    expect(tr.done).toBe(events[0].done);
  });

  it("drops samples at or beyond done, and malformed chunks", () => {
    const tr = mergeChunk(undefined, { ...events[1], done: events[1].start + 1 });
    expect(tr.k).toEqual([events[1].start]);
    const bad = [
      { ...events[1], t: [1] },
      { ...events[1], stride: 0 },
      { ...events[1], done: -1 },
      { ...events[1], state_names: ["a"] },
      { ...events[1], run_id: "" },
      { ...events[1], x_hat: events[1].x_hat.map(() => ["x", "y"]) },
    ];
    for (const b of bad) expect(parseChunk(b)).toBeNull();
    expect(parseChunk({ ...events[1], x_true: null })?.x_true).toBeNull();
  });

  it("keeps progress-only runs (training) and lets a first chunk take over", () => {
    const p = mergeProgress(undefined, "r", 3, 10);
    expect(fractionDone(p)).toBeCloseTo(0.3);
    expect(mergeProgress(p, "r", 2, 10).done).toBe(3); // never goes back
    const tr = mergeChunk(p, { ...events[0], run_id: "r" });
    expect(tr.k).toEqual([0]);
    expect(tr.restarts).toBe(0);
  });
});

describe("live traces in the job state", () => {
  const job = { id: "j", name: "tune-mhe", kind: "estimation", status: "running", progress: { running: 1, total: 1 }, error: null };
  it("reads the snapshot's traces, then trace and run_progress events, until the run's end", () => {
    const head = fold(events.slice(0, 2));
    const snap = { type: "snapshot", job, logs: [], traces: { [head.run_id]: { done: head.done, total: head.total, start: 0, stride: 3, t: head.t, state_names: head.state_names, x_hat: head.x_hat, x_true: head.x_true, flags: head.flags, label: head.label } } };
    const s = replayJobEvents([
      snap,
      ...traceMessages.slice(2),
      { type: "run_progress", run_id: "other", done: 5, total: 50 },
      { type: "trace", run_id: "broken", done: 1 }, // malformed: ignored
      { type: "run", run_id: events[0].run_id, status: "succeeded", label: "MHE", seed: 0, noise: 0 },
      traceMessages[3], // late: the run is over
    ]);
    const tr = s.traces[events[0].run_id];
    expect(tr.k).toEqual(fold(events).k);
    expect(tr.finished).toBe(true);
    expect(s.traces.other.done).toBe(5);
    expect(s.traces.broken).toBeUndefined();
  });
});

describe("live plot time axis", () => {
  it("uses hours when the whole run spans more than three hours, from the first chunks", () => {
    // 3241 samples at 10 s (the bundled battery record): 9 h, known after two samples
    expect(timeAxis({ k: [0, 3], t: [0, 30], total: 3241 })).toEqual({ label: "time [h]", scale: 1 / 3600 });
    // the fixture: 61 samples at 10 s
    const tr = fold(events.slice(0, 2));
    expect(timeAxis(tr)).toEqual({ label: "time [s]", scale: 1 });
    expect(timeAxis({ k: [0], t: [0], total: 5000 })).toEqual({ label: "time [s]", scale: 1 });
  });
});

describe("numbered chunks (seq, as the API sends them)", () => {
  const numbered = events.map((e, i) => ({ ...e, seq: i + 1 }));

  it("a repeated or late chunk from sample 0 is merged, a newer one starts over", () => {
    const tr = fold(numbered.slice(0, 5));
    expect(tr.seq).toBe(5);
    const repeat = mergeChunk(tr, numbered[0]); // seq 1 again: same trace
    expect(repeat.restarts).toBe(0);
    expect(repeat.k).toEqual(tr.k);
    // a retry sends the same first samples again, with a newer number: replace
    const retry = mergeChunk(tr, { ...numbered[0], seq: 6 });
    expect(retry.restarts).toBe(1);
    expect(retry.k).toEqual(fold([numbered[0]]).k);
    expect(retry.done).toBe(numbered[0].done);
  });

  it("the snapshot's entry carries the counter: later live chunks continue it", () => {
    const head = fold(numbered.slice(0, 3));
    const snap: TraceChunk = { run_id: head.run_id, done: head.done, total: head.total, start: 0, stride: 3, t: head.t, state_names: head.state_names, x_hat: head.x_hat, x_true: head.x_true, flags: head.flags, seq: 3 };
    const tr = fold([snap, ...shuffled(numbered.slice(3))]);
    expect(tr.k).toEqual(fold(events).k);
    expect(tr.restarts).toBe(0);
    expect(tr.seq).toBe(numbered.length);
  });
});
