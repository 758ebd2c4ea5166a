import { describe, expect, it } from "vitest";
import { METRIC_DEFINITIONS, metricLabel } from "./metricNames";

describe("metric names", () => {
  it("labels the conventional and the thesis's definitions apart", () => {
    expect(metricLabel("rmse")).toBe("RMSE");
    expect(metricLabel("armse")).toBe("ARMSE (last S+1)");
    expect(metricLabel("rmse_thesis")).toBe("thesis mean RMSE(t)");
    expect(metricLabel("armse_thesis")).toBe("thesis ARMSE");
    expect(new Set(["rmse", "armse", "rmse_thesis", "armse_thesis", "rmse_mc", "armse_mc"].map(metricLabel)).size).toBe(6);
  });

  it("keeps unknown keys and says in one line which is which", () => {
    expect(metricLabel("nis_mean")).toBe("nis_mean");
    expect(METRIC_DEFINITIONS).toContain("sqrt(mean e²)");
    expect(METRIC_DEFINITIONS).toContain("thesis ARMSE");
    expect(METRIC_DEFINITIONS.includes("\n")).toBe(false);
  });
});
