import { describe, expect, it } from "vitest";
import { bestKeys, datasetLabel, groupByVariable, unitOf, unitTable, withUnit } from "./groups";

const r = (key: string, variable: string, mean: number | null, metric = "armse") => ({ key, variable, metric, mean });

describe("compare groups", () => {
  it("names simulated data by its simulator and noise", () => {
    expect(datasetLabel("sim:battery-soc", "0.01")).toBe("battery-soc (simulated, noise 0.01)");
    expect(datasetLabel("sim:battery-soc")).toBe("battery-soc (simulated)");
    expect(datasetLabel("battery-soc-sim", "0.01")).toBe("battery-soc-sim");
  });

  it("reads units from the model description", () => {
    const u = unitTable([{ name: "battery", states: [{ name: "SOC", unit: "-" }], outputs: [{ name: "U_t", unit: "V" }], inputs: [{ name: "I", unit: "A" }] }]);
    expect(unitOf(u, "battery", "U_t")).toBe("V");
    expect(unitOf(u, "battery", "SOC")).toBe("1");
    expect(unitOf(u, "battery", "slip")).toBe("");
    expect(unitOf(u, "other", "U_t")).toBe("");
    expect(withUnit("U_t", "V")).toBe("U_t [V]");
    expect(withUnit("slip", "")).toBe("slip");
  });

  it("marks the lowest row of each variable as best, never the worst or a lone row", () => {
    const rows = [r("a", "SOC", 3e-3), r("b", "SOC", 1e-3), r("c", "SOC", 9e-3), r("d", "V", 0.2), r("e", "F", 5), r("f", "F", 5), r("g", "SOC", null)];
    const best = bestKeys(rows);
    expect([...best]).toEqual(["b"]); // V has one row; F's rows are equal
    expect(best.has("c")).toBe(false);
    // R²: higher is better
    expect([...bestKeys([r("a", "SOC", 0.9, "r2"), r("b", "SOC", 0.5, "r2")])]).toEqual(["a"]);
    // a worse value in another variable does not decide
    expect([...bestKeys([r("a", "SOC", 1), r("b", "SOC", 2), r("c", "V", 0.001), r("d", "V", 10)])].sort()).toEqual(["a", "c"]);
  });

  it("groups rows by variable, keeping the order inside a group", () => {
    const g = groupByVariable([r("a", "V", 2), r("b", "SOC", 1), r("c", "V", 1)]);
    expect(g.map((x) => [x.variable, x.rows.map((y) => y.key)])).toEqual([["SOC", ["b"]], ["V", ["a", "c"]]]);
  });
});
