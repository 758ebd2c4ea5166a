import { describe, expect, it } from "vitest";
import { seriesRange } from "./TimeSeriesPlot";

describe("plot y range", () => {
  it("follows the lines, not the ±2σ band edges", () => {
    const series = [
      { label: "est", color: "#000" },
      { label: "+2σ", color: "#000", helper: true },
      { label: "−2σ", color: "#000", helper: true },
    ];
    const [lo, hi] = seriesRange([[0, 1, 2], [1, 2, 3], [600, 600, 600], [-600, -600, -600]], series);
    expect(lo).toBeCloseTo(0.9);
    expect(hi).toBeCloseTo(3.1);
  });

  it("survives flat and empty data", () => {
    expect(seriesRange([[0, 1], [5, 5]], [{ label: "a", color: "#000" }])).toEqual([4.75, 5.25]);
    expect(seriesRange([[0, 1], [null, null]], [{ label: "a", color: "#000" }])).toEqual([0, 1]);
  });
});

describe("plot y range in a window", () => {
  it("leaves out samples before the window (a start-up transient)", () => {
    const series = [{ label: "est", color: "#000" }];
    const data = [[0, 1, 2, 3], [100, 2, 3, 4]];
    expect(seriesRange(data, series)[1]).toBeGreaterThan(100);
    const [lo, hi] = seriesRange(data, series, { from: 1 });
    expect(lo).toBeCloseTo(1.9);
    expect(hi).toBeCloseTo(4.1);
    expect(seriesRange(data, series, { from: 1, to: 2 })).toEqual([1.95, 3.05]);
  });
});
