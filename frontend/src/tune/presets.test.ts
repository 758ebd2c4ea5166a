import { describe, expect, it } from "vitest";
import type { ExampleJob, Tuning } from "../api/views";
import { describeForm, type JsonSchema } from "../forms/schema";
import { defaultConfig, presetsFor, presetsFromJobs, presetsFromTunings, tuningScore, type ModelNominals } from "./presets";
import { singleRunJob } from "./SlowRun";

const job: ExampleJob = {
  name: "battery-soc-sim",
  file: "jobs/battery-soc-sim.yaml",
  title: "Battery SOC",
  model: "battery",
  reproduces: ["T9.2"],
  estimators: [
    { estimator: "ekf", label: "EKF thesis", config: { P0: [0.1], Q: [1e-2], R: [1e-3] } },
    { estimator: "ekf", label: "EKF noise-matched", config: { P0: [1e-4], Q: [1e-10], R: [1.0] } },
  ],
  spec: { x0: { fixed: [0, 0.9, 0.05, 0.05, 500] }, estimators: [{}, { match_noise: true }] },
};

describe("presets from job files", () => {
  it("turns estimator entries into presets with the job's fixed x0", () => {
    const ps = presetsFromJobs([job]);
    expect(ps).toHaveLength(1); // the match_noise entry's R is a placeholder: skipped
    expect(ps[0]).toMatchObject({ model: "battery", estimator: "ekf", title: "EKF thesis — battery-soc-sim (T9.2)" });
    expect(ps[0].config).toEqual({ x0: [0, 0.9, 0.05, 0.05, 500], P0: [0.1], Q: [1e-2], R: [1e-3], estimator: "ekf" });
    expect(presetsFor("battery", "ukf", ps)).toEqual([]);
  });

  it("puts the reproductions of published tables first", () => {
    const other: ExampleJob = { ...job, name: "battery-rw26", reproduces: [], estimators: [job.estimators![0]] };
    expect(presetsFromJobs([other, job]).map((p) => p.title)).toEqual(["EKF thesis — battery-soc-sim (T9.2)", "EKF thesis — battery-rw26"]);
  });

  it("skips files that failed to parse", () => {
    expect(presetsFromJobs([{ name: "bad", file: "jobs/bad.yaml", error: "file: cannot read" }])).toEqual([]);
  });
});

describe("stored tunings", () => {
  const t = (name: string, armse: Record<string, number> | null): Tuning => ({
    id: name, name, model: "battery", estimator: "ekf", dataset: null, config: { R: [1] }, model_params: null, metrics: armse ? { armse } : null, notes: "", created_at: "",
  });
  it("put the best (lowest mean ARMSE) first and those without metrics last", () => {
    const ps = presetsFromTunings([t("b", { SOC: 2e-3, U_p: 4e-3 }), t("none", null), t("a", { SOC: 1e-3 })]);
    expect(ps.map((p) => p.title)).toEqual(["saved: a", "saved: b", "saved: none"]);
    expect(tuningScore(t("x", { SOC: 1, U_p: 3 }))).toBe(2);
  });
});

describe("neutral defaults", () => {
  // U_p, SOC; U_t
  const model: ModelNominals = { states: [{ nominal: 0.05 }, { nominal: 0.5 }], outputs: [{ nominal: 3.7 }] };
  const spec: JsonSchema = { anyOf: [{ type: "array", items: { type: "number" } }, { type: "array", items: { type: "array", items: { type: "number" } } }] };
  it("scale P0, Q and R with the nominal values and keep schema defaults", () => {
    const fields = describeForm({ properties: { P0: { ...spec, "x-dim": "states" }, Q: { ...spec, "x-dim": "states" }, R: { ...spec, "x-dim": "outputs" }, jit: { type: "boolean", default: true } }, required: ["P0", "Q", "R"] });
    const cfg = defaultConfig("ekf", fields, model);
    expect(cfg).toEqual({ estimator: "ekf", P0: [2.5e-5, 0.0025], Q: [2.5e-9, 2.5e-7], R: [0.00137], jit: true });
  });
});

describe("slow estimators as a job", () => {
  it("is one run on the registered dataset, scoring every state", () => {
    const spec = singleRunJob("battery", "battery-soc-sim", "mhe", { estimator: "mhe", N: 10 }, "20261213", ["U_p", "SOC"]);
    expect(spec).toEqual({
      job: "tune-mhe-20261213",
      title: "Tune page: MHE on battery-soc-sim",
      model: { name: "battery" },
      dataset: { name: "battery-soc-sim" },
      x0: { truth: true },
      estimators: [{ estimator: "mhe", label: "MHE (Tune page)", config: { estimator: "mhe", N: 10 } }],
      metrics: { variables: ["U_p", "SOC"] },
    });
  });
});
