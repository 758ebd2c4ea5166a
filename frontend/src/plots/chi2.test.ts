import { describe, expect, it } from "vitest";
import { chi2Cdf, chi2Quantile } from "./chi2";

describe("chi-square quantiles", () => {
  // reference values from standard tables (e.g. scipy.stats.chi2.ppf)
  it.each([
    [0.975, 1, 5.023886],
    [0.025, 1, 0.000982069],
    [0.975, 2, 7.377759],
    [0.025, 5, 0.8312116],
    [0.975, 5, 12.83250],
    [0.5, 10, 9.341818],
  ])("q(%f, dof %i) = %f", (p, dof, want) => {
    expect(chi2Quantile(p, dof)).toBeCloseTo(want, 4);
  });

  it("inverts the CDF", () => {
    for (const dof of [1, 3, 20]) {
      expect(chi2Cdf(chi2Quantile(0.9, dof), dof)).toBeCloseTo(0.9, 9);
    }
  });

  it("rejects probabilities outside (0, 1)", () => {
    expect(() => chi2Quantile(1, 2)).toThrow(/p: must be/);
  });
});
