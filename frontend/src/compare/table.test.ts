import { describe, expect, it } from "vitest";
import { applyView, groupKey, joinRows, stableJson, toCsv, type ComparisonRow, type StoredRunLite } from "./table";
import { rmseCurve } from "../pages/ComparePage";

const row = (over: Partial<ComparisonRow>): ComparisonRow => ({
  dataset: "d", model: "battery", estimator: "ekf", label: "EKF", config: { R: [1], Q: [2] }, noise: "0.01",
  variable: "SOC", metric: "armse", mean: 1, std: 0.1, n: 2, jobs: [], ...over,
});
const run = (id: string, over: Partial<StoredRunLite>): StoredRunLite => ({
  id, status: "succeeded", dataset: "d", estimator: "ekf", label: "EKF", noise: "0.01", config: { Q: [2], R: [1] }, metrics: { time_per_sample_s: 1e-5 }, ...over,
});

describe("comparison table", () => {
  it("keys configs independently of key order", () => {
    expect(stableJson({ b: 1, a: [1, { d: 2, c: 3 }] })).toBe('{"a":[1,{"c":3,"d":2}],"b":1}');
    expect(groupKey(row({}))).toBe(groupKey(run("x", {})));
  });

  it("joins the mean time per sample of the same tuning's runs and marks the best", () => {
    const rows = [row({}), row({ label: "EKF b", config: { R: [3] }, mean: 0.5 })];
    const runs = [run("1", {}), run("2", { metrics: { time_per_sample_s: 3e-5 } }), run("3", { label: "EKF b", config: { R: [3] }, metrics: { time_per_sample_s: 2e-5 } }), run("4", { status: "failed" })];
    const out = joinRows(rows, runs, [rows[1]]);
    expect(out[0].time_per_sample_s).toBeCloseTo(2e-5);
    expect(out[0].runIds).toEqual(["1", "2"]);
    expect(out[0].best).toBe(false);
    expect(out[1].best).toBe(true);
    expect(out[1].runIds).toEqual(["3"]);
    // URL-safe short ids, different per row
    expect(out[0].id).toMatch(/^[0-9a-z]+$/);
    expect(out[0].id).not.toBe(out[1].id);
  });

  it("filters and sorts, missing numbers last", () => {
    const rows = joinRows([row({ mean: 3 }), row({ label: "B", mean: null }), row({ label: "C", mean: 1 }), row({ label: "D", variable: "U_t" })], [], []);
    const v = { metric: "armse", variable: "SOC", dataset: "", estimator: "", text: "", sort: "mean", desc: false };
    expect(applyView(rows, v).map((r) => r.label)).toEqual(["C", "EKF", "B"]);
    expect(applyView(rows, { ...v, desc: true }).map((r) => r.label)).toEqual(["EKF", "C", "B"]);
    expect(applyView(rows, { ...v, text: "c" }).map((r) => r.label)).toEqual(["C"]);
    expect(applyView(rows, { ...v, sort: "label" }).map((r) => r.label)).toEqual(["B", "C", "EKF"]);
  });

  it("exports CSV with quoting", () => {
    const csv = toCsv(joinRows([row({ label: 'say "hi", ok' })], [], []));
    const [head, line] = csv.trim().split("\n");
    expect(head.split(",")).toContain("time_per_sample_s");
    expect(line).toContain('"say ""hi"", ok"');
    expect(line).toContain('"{""Q"":[2],""R"":[1]}"');
  });
});

describe("RMSE(t) of a tuning", () => {
  it("is the root mean square of the runs' errors per time point", () => {
    const tr = (est: number[]) => ({
      method: "minmax" as const, samples: 2, t: [0, 1],
      channels: [
        { name: "estimate:SOC", role: "estimate" as const, variable: "SOC", unit: "", y: est },
        { name: "truth:SOC", role: "truth" as const, variable: "SOC", unit: "", y: [0, 0] },
      ],
    });
    const c = rmseCurve([tr([3, 1]), tr([4, -1])], "SOC")!;
    expect(c.t).toEqual([0, 1]);
    expect(c.y[0]).toBeCloseTo(Math.sqrt((9 + 16) / 2));
    expect(c.y[1]).toBeCloseTo(1);
    expect(rmseCurve([tr([1, 1])], "U_p")).toBeNull();
  });
});
