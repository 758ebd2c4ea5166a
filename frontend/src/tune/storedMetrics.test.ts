import { describe, expect, it } from "vitest";
import { storedRunMetrics } from "./storedMetrics";

describe("a stored run's metrics as a quick run's", () => {
  it("keeps the per-variable maps and scalars of an estimation record", () => {
    const m = storedRunMetrics({ rmse: { SOC: 0.01, U_p: null }, armse: { SOC: 0.02 }, r2: { SOC: 0.9 }, residual_rmse: { U_t: 1e-3 }, time_per_sample_s: 2e-5, setup_s: 0.1, failed_samples: 3, timing_batch: 1 });
    expect(m).toEqual({
      rmse: { SOC: 0.01, U_p: null }, armse: { SOC: 0.02 }, rmse_thesis: {}, armse_thesis: {}, r2: { SOC: 0.9 }, r2_raw: {},
      residual_rmse: { U_t: 1e-3 }, time_per_sample_s: 2e-5, setup_s: 0.1, failed_samples: 3,
    });
  });

  it("drops what is not a number (another job kind's metrics, a missing record)", () => {
    const m = storedRunMetrics({ rmse: { SOC: "0.1", U_p: 0.2 }, armse: [1, 2], time_per_sample_s: "fast", failed_samples: null });
    expect(m.rmse).toEqual({ U_p: 0.2 });
    expect(m.armse).toEqual({});
    expect(m.time_per_sample_s).toBeNull();
    expect(m.failed_samples).toBe(0);
    expect(storedRunMetrics(null).rmse).toEqual({});
  });
});
