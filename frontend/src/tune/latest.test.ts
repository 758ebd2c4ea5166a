import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { LatestRequest } from "./latest";

describe("LatestRequest", () => {
  beforeEach(() => vi.useFakeTimers());
  afterEach(() => vi.useRealTimers());

  it("runs the first change at once and collapses the rest of a burst into one trailing call", async () => {
    const calls: number[] = [];
    const results: number[] = [];
    const lr = new LatestRequest<number, number>(
      async (a) => {
        calls.push(a);
        return a * 10;
      },
      { onResult: (r) => results.push(r), onError: () => {} },
      100,
    );
    lr.request(1);
    expect(calls).toEqual([1]); // leading edge: no debounce delay for a single step
    lr.request(2);
    lr.request(3);
    await vi.advanceTimersByTimeAsync(50);
    expect(calls).toEqual([1]);
    await vi.advanceTimersByTimeAsync(100);
    expect(calls).toEqual([1, 3]);
    expect(results).toEqual([10, 30]);
    // after a quiet period the next change runs at once again
    await vi.advanceTimersByTimeAsync(200);
    lr.request(4);
    expect(calls).toEqual([1, 3, 4]);
  });

  it("aborts the request in flight and never shows a stale answer", async () => {
    const signals: AbortSignal[] = [];
    const resolvers: ((v: string) => void)[] = [];
    const results: string[] = [];
    const lr = new LatestRequest<string, string>(
      (_a, signal) => {
        signals.push(signal);
        return new Promise((resolve) => resolvers.push(resolve));
      },
      { onResult: (r) => results.push(r), onError: () => {} },
      0,
    );
    lr.request("old");
    lr.request("new");
    await vi.advanceTimersByTimeAsync(0);
    expect(signals[0].aborted).toBe(true);
    expect(signals[1].aborted).toBe(false);
    expect(lr.aborted).toBe(1);
    resolvers[1]("new-result");
    resolvers[0]("old-result"); // arrives late: must be ignored
    await vi.advanceTimersByTimeAsync(0);
    expect(results).toEqual(["new-result"]);
  });

  it("reports errors of the latest request only, and not aborts", async () => {
    const errors: unknown[] = [];
    const lr = new LatestRequest<number, number>(
      (a, signal) =>
        new Promise((_resolve, reject) => {
          signal.addEventListener("abort", () => reject(new DOMException("aborted", "AbortError")));
          if (a === 2) setTimeout(() => reject(new Error("R: must be positive")), 5);
        }),
      { onResult: () => {}, onError: (e) => errors.push(e) },
      0,
    );
    lr.request(1);
    lr.request(2);
    await vi.advanceTimersByTimeAsync(10);
    expect(errors).toHaveLength(1);
    expect(String(errors[0])).toContain("R: must be positive");
  });

  it("cancel() stops a pending debounce and an active request", async () => {
    const fetcher = vi.fn(async () => 1);
    const lr = new LatestRequest<number, number>(fetcher, { onResult: () => {}, onError: () => {} }, 50);
    lr.request(1); // leading call
    lr.request(2); // pending trailing call
    lr.cancel();
    fetcher.mockClear();
    await vi.advanceTimersByTimeAsync(100);
    expect(fetcher).not.toHaveBeenCalled();
    expect(lr.pending).toBe(false);
  });
});
