import { describe, expect, it } from "vitest";
import type { DatasetRow } from "../api/views";
import { monteCarloSpec, simulatedExperiment, SIMULATED_REALISATIONS } from "./MonteCarlo";

const simulated: DatasetRow = {
  name: "tt-sim", samples: 3001, dt: 1, duration_s: 3000, has_truth: true, source: "imported",
  inputs: [], outputs: [], states: [],
  provenance: { generator: "model", noise: 0.01, seed: 3, options: { model: "two_tank", duration: 3000, inputs: { q: 1e-4 } } },
};

describe("simulatedExperiment", () => {
  it("re-simulates a generic-simulator dataset with its spec and noise over several seeds", () => {
    const exp = simulatedExperiment(simulated, "two_tank");
    expect(exp?.realisations).toBe(SIMULATED_REALISATIONS);
    const spec = exp?.spec as Record<string, any>;
    expect(spec.dataset).toEqual({ simulate: "model", options: simulated.provenance!.options });
    expect(spec.noise).toEqual([0.01]);
    expect(spec.base_seed).toBe(3);
    const job = monteCarloSpec(exp!, [{ id: "c1", estimator: "ekf", config: { x0: [1], R: [1e-4] }, color: "#000" } as any], "20261218");
    expect((job.estimators as any[])[0].config).toEqual({ R: [1e-4] });
    expect(job.realisations).toBe(SIMULATED_REALISATIONS);
  });

  it("offers nothing for imported records, other simulators or another model", () => {
    expect(simulatedExperiment({ ...simulated, provenance: { source: "user import" } }, "two_tank")).toBeUndefined();
    expect(simulatedExperiment({ ...simulated, provenance: { generator: "battery-soc", options: {} } }, "two_tank")).toBeUndefined();
    expect(simulatedExperiment(simulated, "battery")).toBeUndefined();
    expect(simulatedExperiment(undefined, "two_tank")).toBeUndefined();
  });
});
