import { describe, expect, it } from "vitest";
import type { Column } from "./EstimatorCard";
import { applyBest, historySeries, importanceBars, progressText, runningBest, startBody, tunableEntries, type StudyView, type TrialRow } from "./tuning";

const names = { states: ["U_p", "SOC", "R_s", "R_p", "C_p"], outputs: ["U_t"] };
const card: Column = {
  id: "c1",
  estimator: "ekf",
  color: "#000",
  config: { estimator: "ekf", P0: [0.1, 0.01, 1e-5, 1e-5, 1e4], Q: [1e-2, 0, 1e-6, 1e-6, 1e-2], R: [1e-3], x0: [0, 0.9, 0.05, 0.05, 500], jit: true },
};

const trial = (number: number, state: string, value: number | null): TrialRow => ({ number, state, value, time_per_sample_s: null, params: {}, base: number === 0, raw: null, error: null, duration_s: null });

describe("running best and the history plot", () => {
  it("keeps the lowest complete value in trial order, skipping unfinished and failed trials", () => {
    const trials = [trial(2, "COMPLETE", 3), trial(0, "COMPLETE", 2), trial(1, "FAIL", null), trial(3, "COMPLETE", 0.5), trial(4, "RUNNING", null), trial(5, "COMPLETE", 0.7)];
    expect(runningBest(trials)).toEqual([
      { number: 0, value: 2, best: 2 },
      { number: 2, value: 3, best: 2 },
      { number: 3, value: 0.5, best: 0.5 },
      { number: 5, value: 0.7, best: 0.5 },
    ]);
  });

  it("drops values a log axis cannot draw", () => {
    const [x, v, b] = historySeries([
      { number: 0, value: 1, best: 1 },
      { number: 1, value: 0, best: 0 },
      { number: 2, value: Infinity, best: 0 },
    ]);
    expect(x).toEqual([0, 1, 2]);
    expect(v).toEqual([1, null, null]);
    expect(b).toEqual([1, null, null]);
  });
});

describe("importances", () => {
  it("orders largest first (ties by name) with widths relative to the largest", () => {
    const bars = importanceBars([
      { param: "R[0]", importance: 0.2 },
      { param: "Q[4]", importance: 0.6 },
      { param: "P0[1]", importance: 0.1 },
      { param: "P0[0]", importance: 0.1 },
    ]);
    expect(bars.map((b) => b.param)).toEqual(["Q[4]", "R[0]", "P0[0]", "P0[1]"]);
    expect(bars[0].width).toBe(100);
    expect(bars[1].width).toBeCloseTo(100 / 3, 6);
    expect(importanceBars([])).toEqual([]);
  });
});

describe("starting a study from a card", () => {
  it("lists the searchable entries by variable name, never x0, zeros or booleans", () => {
    const keys = tunableEntries(card.config, names).map((e) => `${e.key}=${e.label}`);
    expect(keys).toContain("Q[4]=Q C_p");
    expect(keys).toContain("R[0]=R U_t");
    expect(keys.some((k) => k.startsWith("Q[1]"))).toBe(false); // zero: no scale to search
    expect(keys.some((k) => k.startsWith("x0"))).toBe(false);
    expect(keys.some((k) => k.startsWith("jit"))).toBe(false);
    expect(keys).toHaveLength(5 + 4 + 1);
  });

  it("fixes the chosen entries at the card's values", () => {
    const entries = tunableEntries(card.config, names);
    const body = startBody({ columnId: "c1", objective: "armse", nTrials: 10, spread: 100, pareto: true, fixed: ["R[0]", "P0[4]"] }, card, "battery-soc-sim", "battery", entries);
    expect(body.overrides).toEqual({ "R[0]": { fixed: 1e-3 }, "P0[4]": { fixed: 1e4 } });
    expect(body.objective).toEqual({ kind: "armse", time_per_sample: true });
    expect(body.base).toBe(card.config);
    expect(body).toMatchObject({ dataset: "battery-soc-sim", model: "battery", estimator: "ekf", n_trials: 10, spread: 100 });
  });
});

describe("applying the best config", () => {
  it("replaces the study's keys in the card's settings and keeps the rest", () => {
    const best = { estimator: "ekf", P0: [1, 2, 3, 4, 5], Q: [1e-3, 0, 1e-7, 1e-7, 1], R: [1e-6], x0: [0, 0.9, 0.05, 0.05, 500] };
    const next = applyBest(card, best);
    expect(next.config.R).toEqual([1e-6]);
    expect(next.config.P0).toEqual([1, 2, 3, 4, 5]);
    expect(next.config.jit).toBe(true);
    expect(next.id).toBe("c1");
    expect(card.config.R).toEqual([1e-3]); // the old column is not mutated
    best.R[0] = 5;
    expect(next.config.R).toEqual([1e-6]); // nor shares arrays with the study's answer
  });

  it("refuses a config of another estimator", () => {
    expect(() => applyBest(card, { estimator: "ukf", R: [1] })).toThrow(/estimator/);
  });
});

/** A study as GET /api/tuning/{study} answers it before its first trial, with `over` set. */
function studyView(over: Partial<StudyView>): StudyView {
  return {
    study: "s", estimator: "ekf", job: null, directions: ["minimize"], objective: null, reference: null, space: null,
    finished: 0, n_trials_target: null, counts: {}, trials: [], history: [], best: null, pareto: null,
    importances: { available: false, reason: "no finished trials", values: [] }, ...over,
  };
}

it("says how many trials are done and which failed", () => {
  const view = studyView({ finished: 7, n_trials_target: 10, counts: { COMPLETE: 5, FAIL: 2, RUNNING: 1 } });
  expect(progressText(view)).toBe("7 / 10 trials (2 failed)");
});
