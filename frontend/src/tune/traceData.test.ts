import { describe, expect, it } from "vitest";
import type { QuickRunResult } from "../api/views";
import { chi2Quantile } from "../plots/chi2";
import { hasTruth, isParameterState, nisData, outputData, rmseDbData, stateData, withoutBands, type RunView } from "./traceData";

function run(id: string, est: number[], extra: Partial<QuickRunResult["traces"]> = {}): RunView {
  const t = est.map((_, i) => i * 10);
  return {
    id,
    label: id,
    color: "#1f77b4",
    result: {
      model: "battery", dataset: "d", estimator: "ekf", config: {}, samples: est.length, dataset_checksum: "",
      metrics: { rmse: {}, armse: {}, r2: {}, residual_rmse: {}, time_per_sample_s: 1e-6, setup_s: 0, failed_samples: 0 },
      status_counts: {}, elapsed_s: 0,
      traces: {
        method: "minmax", samples: est.length, t,
        channels: [
          { name: "estimate:SOC", role: "estimate", variable: "SOC", unit: "", y: est, band_lo: est.map((x) => x - 0.1), band_hi: est.map((x) => x + 0.1) },
          { name: "truth:SOC", role: "truth", variable: "SOC", unit: "", y: est.map(() => 0.5) },
          { name: "measurement:U_t", role: "measurement", variable: "U_t", unit: "V", y: est.map(() => 3.7) },
          { name: "residual:U_t", role: "residual", variable: "U_t", unit: "V", y: est.map(() => 0.01) },
          { name: "nis", role: "nis", variable: "", unit: "", y: est.map(() => 1) },
        ],
        ...extra,
      },
    },
  };
}

describe("Tune plot data", () => {
  it("draws each estimate with its ±2σ band as a fill, then the truth on top", () => {
    const pd = stateData([run("a", [0.4, 0.5, 0.6]), run("b", [0.6, 0.5, 0.4])], "SOC")!;
    expect(pd.series.map((s) => s.label)).toEqual(["a", "a +2σ", "a −2σ", "b", "b +2σ", "b −2σ", "truth"]);
    expect(pd.data).toHaveLength(8); // t + 7 series
    expect(pd.bands).toEqual([
      { upper: 1, lower: 2, fill: expect.any(String) },
      { upper: 4, lower: 5, fill: expect.any(String) },
    ]);
    expect(pd.data[2][0]).toBeCloseTo(0.5);
    expect(pd.data[7]).toEqual([0.5, 0.5, 0.5]);
  });

  it("drops the bands on request and tells where truth exists", () => {
    const runs = [run("a", [0.4, 0.5, 0.6]), run("b", [0.6, 0.5, 0.4])];
    const pd = withoutBands(stateData(runs, "SOC"))!;
    expect(pd.series.map((s) => s.label)).toEqual(["a", "b", "truth"]);
    expect(pd.data.map((d) => d[0])).toEqual([0, 0.4, 0.6, 0.5]);
    expect(pd.bands).toEqual([]);
    expect(hasTruth(runs, "SOC")).toBe(true);
    expect(hasTruth(runs, "U_p")).toBe(false);
  });

  it("adds the measurements of a state that is also an output", () => {
    const r = run("a", [1, 2, 3]);
    r.result.traces.channels.push({ name: "measurement:SOC", role: "measurement", variable: "SOC", unit: "", y: [1.1, 2.1, 2.9] });
    const pd = stateData([r], "SOC")!;
    expect(pd.series.map((s) => s.label)).toEqual(["measured", "a", "a +2σ", "a −2σ", "truth"]);
    expect(pd.data[1]).toEqual([1.1, 2.1, 2.9]);
    expect(pd.bands[0]).toMatchObject({ upper: 2, lower: 3 });
  });

  it("skips runs whose time axis differs (an answer for an older width)", () => {
    const pd = stateData([run("a", [1, 2, 3]), run("b", [1, 2])], "SOC")!;
    expect(pd.series.filter((s) => !s.helper).map((s) => s.label)).toEqual(["a", "truth"]);
  });

  it("recovers the fitted output h(x̂) = z − residual", () => {
    const pd = outputData([run("a", [1, 2])], "U_t")!;
    expect(pd.data[2]).toEqual([3.69, 3.69].map((v) => expect.closeTo(v, 12)));
  });

  it("plots |error| in dB", () => {
    const pd = rmseDbData([run("a", [0.6, 0.5])], "SOC")!;
    expect(pd.data[1][0]).toBeCloseTo(-20, 6);
    expect(pd.data[1][1]).toBeNull(); // zero error has no dB value
  });

  it("narrows the NIS band for bucket means: χ²(k·nz)/k", () => {
    const r = run("a", [1, 1, 1, 1]);
    r.result.traces.samples = 400; // 100 samples per point
    const pd = nisData([r], 1)!;
    const hi = pd.data[pd.bands[0].upper + 1][0] as number;
    const lo = pd.data[pd.bands[0].lower + 1][0] as number;
    expect(hi).toBeCloseTo(chi2Quantile(0.975, 100) / 100, 10);
    expect(lo).toBeCloseTo(chi2Quantile(0.025, 100) / 100, 10);
    expect(hi).toBeLessThan(chi2Quantile(0.975, 1));
    expect(pd.note).toMatch(/mean of 100 samples/);
  });

  it("recognises augmented parameters by their description or name", () => {
    expect(isParameterState("R_s", "series resistance (augmented parameter)")).toBe(true);
    expect(isParameterState("mu_p")).toBe(true);
    expect(isParameterState("SOC", "state of charge")).toBe(false);
  });
});
