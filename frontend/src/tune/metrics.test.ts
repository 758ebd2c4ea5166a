import { describe, expect, it } from "vitest";
import { change, fmtChange, metricRows } from "./metrics";

describe("metric changes", () => {
  it("marks a smaller RMSE as better and a smaller R² as worse", () => {
    expect(change(0.5, 1, true)).toEqual({ relative: -0.5, better: true });
    expect(change(0.5, 1, false)).toEqual({ relative: -0.5, better: false });
  });

  it("has no change without a previous value or for non-finite values", () => {
    expect(change(1, undefined, true).relative).toBeNull();
    expect(change(Number.NaN, 1, true).relative).toBeNull();
    expect(change(1, 1, true)).toEqual({ relative: 0, better: null });
  });

  it("formats percentages", () => {
    expect(fmtChange({ relative: -0.5, better: true })).toBe("-50.0 %");
    expect(fmtChange({ relative: 2.5, better: false })).toBe("+250 %");
    expect(fmtChange({ relative: 0.001234, better: false })).toBe("+0.12 %");
    expect(fmtChange({ relative: null, better: null })).toBe("");
  });

  it("lists RMSE, ARMSE, R² and residual rows with units", () => {
    const rows = metricRows(
      { rmse: { SOC: 1e-3 }, armse: { SOC: 1e-4 }, r2: { SOC: 0.9 }, residual_rmse: { U_t: 1e-3 }, time_per_sample_s: 1e-6, setup_s: 0, failed_samples: 0 },
      { SOC: "", U_t: "V" },
    );
    expect(rows.map((r) => r.label)).toEqual(["RMSE SOC", "ARMSE SOC", "R² SOC", "residual RMSE U_t", "time per sample", "flagged samples"]);
    expect(rows.find((r) => r.key === "res:U_t")?.unit).toBe("V");
    expect(rows.find((r) => r.key === "r2:SOC")?.lowerIsBetter).toBe(false);
  });
});
