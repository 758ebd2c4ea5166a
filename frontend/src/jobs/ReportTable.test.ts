import { describe, expect, it } from "vitest";
import { monteCarloSpec, armseJob } from "../tune/MonteCarlo";
import { createElement } from "react";
import { renderToStaticMarkup } from "react-dom/server";
import type { SummaryRow } from "../api/views";
import { ReportTable, ratio } from "./ReportTable";

describe("report values", () => {
  it("shows ours beside the published value and its source, and the ratio", () => {
    const rows: SummaryRow[] = [
      { estimator: "ekf", label: "EKF", variable: "SOC", metric: "armse_thesis", noise: 0.01, mean: 2e-3, std: 1e-4, n: 10, published: 4e-3, source: "Table 9.3" },
      { estimator: "ukf", label: "UKF", variable: "SOC", metric: "armse_thesis", noise: 0.01, mean: 3e-3, std: null, n: 1 },
      { estimator: "ekf", label: "EKF", variable: "SOC", metric: "armse", noise: 0.01, mean: 5e-3, std: 2e-4, n: 10, published: null, source: "" },
    ];
    const html = renderToStaticMarkup(createElement(ReportTable, { rows }));
    // opens on the metric with published values: the armse row is not shown
    expect(html).toContain("2 of 3 rows");
    expect(html).toContain('<td title="Table 9.3">4.000e-3');
    expect(html).toContain("(Table 9.3)");
    expect(html).toContain("<td>0.5</td>"); // ours / published of the EKF row
    expect(html).toContain("<td>—</td>"); // no published value for UKF: no ratio
  });

  it("gives ours/published only when both are usable", () => {
    expect(ratio(2, 4)).toBe(0.5);
    expect(ratio(2, 0)).toBeNull();
    expect(ratio(null, 4)).toBeNull();
  });
});

describe("Monte Carlo from the Tune page", () => {
  const examples = [
    { name: "battery-soc-sim", file: "jobs/battery-soc-sim.yaml", model: "battery", realisations: 5, spec: { job: "battery-soc-sim" } },
    { name: "battery-soc-sim-armse", file: "jobs/battery-soc-sim-armse.yaml", job: "battery-soc-sim-armse", title: "ARMSE", model: "battery", realisations: 10,
      spec: { job: "battery-soc-sim-armse", realisations: 10, x0: { uniform: {} }, estimators: [{ estimator: "ekf" }], published: [{ value: 1 }], reproduces: ["T9.3"] } },
    { name: "ev", file: "jobs/ev.yaml", model: "ev_longitudinal", realisations: 20, spec: {} },
  ];

  it("picks the model's experiment with the most realisations", () => {
    expect(armseJob(examples, "battery")?.name).toBe("battery-soc-sim-armse");
    expect(armseJob(examples, "quarter_car")).toBeUndefined();
  });

  it("keeps the experiment's data and x0 draws and uses the page's estimators without a fixed x0", () => {
    const spec = monteCarloSpec(examples[1], [
      { id: "c1", estimator: "ekf", color: "#000", config: { estimator: "ekf", x0: [1, 2], R: [1e-6] } },
      { id: "c2", estimator: "ukf", color: "#111", config: { estimator: "ukf", R: [1e-5] } },
    ], "20261213143000");
    expect(spec.job).toBe("battery-soc-sim-armse-dashboard-20261213143000");
    expect(spec.realisations).toBe(10);
    expect(spec.x0).toEqual({ uniform: {} });
    expect(spec.estimators).toEqual([
      { estimator: "ekf", label: "1 EKF (dashboard)", config: { estimator: "ekf", R: [1e-6] } },
      { estimator: "ukf", label: "2 UKF (dashboard)", config: { estimator: "ukf", R: [1e-5] } },
    ]);
    expect(spec.published).toEqual([]);
    expect(spec.reproduces).toEqual([]);
    // the example itself is untouched
    expect((examples[1].spec as Record<string, unknown>).job).toBe("battery-soc-sim-armse");
  });
});
