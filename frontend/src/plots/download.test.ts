import { describe, expect, it } from "vitest";
import { fileName, plotCsv } from "./download";

describe("plot downloads", () => {
  it("writes one CSV row per x with empty cells for gaps", () => {
    const csv = plotCsv("time [s]", ["1 EKF", 'say "hi", ok'], [[0, 10], [1.5, null], [Number.NaN, 2]]);
    expect(csv).toBe('time [s],1 EKF,"say ""hi"", ok"\n0,1.5,\n10,,2\n');
  });

  it("names files after the title", () => {
    expect(fileName("SOC: estimate ±2σ vs truth", "png")).toBe("soc-estimate-2-vs-truth.png");
    expect(fileName("", "csv")).toBe("plot.csv");
  });
});
