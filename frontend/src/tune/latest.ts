// "Only the latest request counts": the first change of a quiet period runs at once (leading
// edge, so a single step is not delayed), further changes within the debounce window collapse
// into one trailing request, the request still in flight is aborted when a newer one starts,
// and a stale answer never overwrites a newer one.

export type Fetcher<A, R> = (args: A, signal: AbortSignal) => Promise<R>;

export interface LatestCallbacks<A, R> {
  onStart?: (args: A) => void;
  onResult: (result: R, args: A, elapsedMs: number) => void;
  onError: (error: unknown, args: A) => void;
}

export class LatestRequest<A, R> {
  private timer: ReturnType<typeof setTimeout> | null = null;
  private controller: AbortController | null = null;
  private seq = 0;
  private lastFire = -Infinity;
  /** number of requests aborted because a newer one replaced them (for tests and the UI) */
  aborted = 0;

  constructor(
    private readonly fetcher: Fetcher<A, R>,
    private readonly cb: LatestCallbacks<A, R>,
    private readonly debounceMs = 120,
  ) {}

  /** Run now if nothing ran within the debounce window, else replace the pending trailing call. */
  request(args: A, immediate = false): void {
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
    const quiet = performance.now() - this.lastFire >= this.debounceMs;
    if (immediate || this.debounceMs <= 0 || quiet) {
      void this.fire(args);
      return;
    }
    this.timer = setTimeout(() => {
      this.timer = null;
      void this.fire(args);
    }, this.debounceMs);
  }

  private async fire(args: A): Promise<void> {
    this.lastFire = performance.now();
    if (this.controller) {
      this.controller.abort();
      this.aborted += 1;
    }
    const controller = new AbortController();
    this.controller = controller;
    const mine = ++this.seq;
    const t0 = performance.now();
    this.cb.onStart?.(args);
    try {
      const result = await this.fetcher(args, controller.signal);
      if (mine !== this.seq) return; // a newer request owns the screen
      this.controller = null;
      this.cb.onResult(result, args, performance.now() - t0);
    } catch (err) {
      if (mine !== this.seq || controller.signal.aborted) return;
      this.controller = null;
      this.cb.onError(err, args);
    }
  }

  /** Cancel everything (page left, settings cleared). */
  cancel(): void {
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
    this.seq++;
    this.controller?.abort();
    this.controller = null;
  }

  get pending(): boolean {
    return this.timer !== null || this.controller !== null;
  }
}
