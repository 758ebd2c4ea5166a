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
