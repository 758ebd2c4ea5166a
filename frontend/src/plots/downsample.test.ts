import { describe, expect, it } from "vitest";
import { band, downsampleForDisplay, envelopeIndices, minMaxIndices, toDb } from "./downsample";

describe("min/max envelope", () => {
  it("keeps short series untouched", () => {
    expect(minMaxIndices([3, 1, 2], 10)).toEqual([0, 1, 2]);
  });

  it("keeps a single-sample spike that plain decimation would drop", () => {
    const y = Array.from({ length: 10_000 }, () => 0);
    y[4321] = 50;
    y[7777] = -20;
    const idx = minMaxIndices(y, 100);
    expect(idx.length).toBeLessThanOrEqual(200);
    expect(idx).toContain(4321);
    expect(idx).toContain(7777);
    // indices stay in time order so the line is drawn left to right
    expect([...idx].sort((a, b) => a - b)).toEqual(idx);
  });

  it("ignores missing values and still marks an all-missing bucket", () => {
    const y: (number | null)[] = Array.from({ length: 400 }, (_, i) => (i < 100 ? null : Math.sin(i)));
    const idx = minMaxIndices(y, 4);
    expect(idx[0]).toBe(0); // the all-missing first bucket keeps one point (drawn as a gap)
    expect(idx.slice(1).every((i) => i >= 100)).toBe(true);
  });

  it("unions the extremes of every series and keeps the end points", () => {
    const a = Array.from({ length: 1000 }, (_, i) => (i === 10 ? 9 : 0));
    const b = Array.from({ length: 1000 }, (_, i) => (i === 990 ? -9 : 0));
    const idx = envelopeIndices([a, b], 20);
    expect(idx).toContain(10);
    expect(idx).toContain(990);
    expect(idx[0]).toBe(0);
    expect(idx[idx.length - 1]).toBe(999);
  });
});

describe("downsampleForDisplay", () => {
  it("returns uPlot-shaped columns of equal length with NaN as gaps", () => {
    const t = Array.from({ length: 5000 }, (_, i) => i * 0.01);
    const y = t.map((x) => Math.sin(x));
    y[10] = Number.NaN;
    const [tt, yy] = downsampleForDisplay(t, [y], 300);
    expect(tt.length).toBe(yy.length);
    expect(tt.length).toBeLessThanOrEqual(600 + 2);
    expect(yy).not.toContain(Number.NaN);
    expect(Math.max(...(yy.filter((v) => v !== null) as number[]))).toBeCloseTo(1, 3);
  });

  it("rejects a series whose length differs from the time axis", () => {
    expect(() => downsampleForDisplay([0, 1, 2], [[1, 2]], 10)).toThrow(/length 2 differs/);
  });
});

describe("bands and dB", () => {
  it("builds ±2σ edges and leaves gaps where σ is missing", () => {
    const { lower, upper } = band([1, 2, 3], [0.5, null, 1]);
    expect(lower).toEqual([0, null, 1]);
    expect(upper).toEqual([2, null, 5]);
  });

  it("plots RMSE in dB as 20·log10 and has no value for zero", () => {
    expect(toDb([1, 0.1, 0, 10])).toEqual([0, -20, null, 20]);
  });
});
