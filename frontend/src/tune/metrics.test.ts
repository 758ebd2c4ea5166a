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

  it("lists RMSE, ARMSE, the thesis's metrics, R² and residual rows with units", () => {
    const m = {
      rmse: { SOC: 1e-3 }, armse: { SOC: 1e-4 }, rmse_thesis: { SOC: 8e-4 }, armse_thesis: { SOC: 9e-5 },
      r2: { SOC: 0 }, r2_raw: { SOC: -3.5 }, residual_rmse: { U_t: 1e-3 }, time_per_sample_s: 1e-6, setup_s: 0, failed_samples: 0,
    };
    const rows = metricRows(m, { SOC: "", U_t: "V" });
    expect(rows.map((r) => r.label)).toEqual([
      "RMSE SOC", "ARMSE (last S+1) SOC", "thesis mean RMSE(t) SOC", "thesis ARMSE SOC",
      "R² (floored at 0) SOC", "R² (raw) SOC", "residual RMSE U_t", "time per sample", "flagged samples",
    ]);
    // one definition per name: r2 floored, r2_raw raw
    expect(rows.find((r) => r.key === "r2:SOC")?.get(m)).toBe(0);
    expect(rows.find((r) => r.key === "r2_raw:SOC")?.get(m)).toBe(-3.5);
    // each row reads its own key
    expect(rows.find((r) => r.key === "rmse_thesis:SOC")?.get(m)).toBe(8e-4);
    expect(rows.find((r) => r.key === "armse:SOC")?.get(m)).toBe(1e-4);
    expect(rows.find((r) => r.key === "res:U_t")?.unit).toBe("V");
    expect(rows.find((r) => r.key === "r2:SOC")?.lowerIsBetter).toBe(false);
  });

  it("shows a result from before schema 2 without the thesis rows", () => {
    const rows = metricRows({ rmse: { SOC: 1e-3 }, armse: { SOC: 1e-4 }, r2: {}, residual_rmse: {}, time_per_sample_s: null, setup_s: null, failed_samples: 0 }, {});
    expect(rows.map((r) => r.key)).toEqual(["rmse:SOC", "armse:SOC", "tps", "failed"]);
  });
});
