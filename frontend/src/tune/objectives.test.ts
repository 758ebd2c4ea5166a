// The auto-tune objectives come from the model's answer (GET /api/models `objectives`, read from
// the model's tuning declaration): no list of model names on this side.
import { describe, expect, it } from "vitest";
import { objectivesFor, pickObjective, scoreLabel, type ObjectiveOption } from "./tuning";

const generic: ObjectiveOption[] = [
  { kind: "armse", title: "ARMSE against the truth", truth: true, score: "ARMSE ÷ start's [–]", channels: {} },
  { kind: "residual_rmse", title: "output residual RMSE", truth: false, score: "residual RMSE ÷ start's [–]", channels: {} },
  { kind: "nis", title: "NIS consistency (χ² band)", truth: false, score: "|in χ² band − 95 %| [–]", channels: {} },
];
// a user model with its own channel names that declares the Coulomb objective
const cell: ObjectiveOption[] = [
  ...generic,
  { kind: "coulomb_soc", title: "SOC against Coulomb counting", truth: false, score: "SOC error ÷ start's [–]", channels: { state: "q", current: "amps", capacity: "cap_ah" } },
];

describe("objectivesFor", () => {
  it("offers what the model's answer lists, truth-based ones only with truth", () => {
    expect(objectivesFor(true, cell).map((o) => o.kind)).toEqual(["armse", "residual_rmse", "nis", "coulomb_soc"]);
    expect(objectivesFor(false, cell).map((o) => o.kind)).toEqual(["residual_rmse", "nis", "coulomb_soc"]);
    expect(objectivesFor(true, generic).map((o) => o.kind)).not.toContain("coulomb_soc");
    expect(objectivesFor(true, undefined)).toEqual([]);
  });

  it("keeps the chosen kind while offered, else falls back to the first", () => {
    expect(pickObjective(objectivesFor(false, cell), "coulomb_soc")).toBe("coulomb_soc");
    expect(pickObjective(objectivesFor(false, cell), "armse")).toBe("residual_rmse");
    expect(pickObjective(objectivesFor(true, generic), "coulomb_soc")).toBe("armse");
    expect(pickObjective([], "armse")).toBeNull();
  });

  it("labels the value axis with the server's score", () => {
    expect(scoreLabel(cell, "coulomb_soc")).toBe("SOC error ÷ start's [–]");
    expect(scoreLabel(generic, "coulomb_soc")).toBe("objective [–]");
    expect(scoreLabel(undefined, "armse")).toBe("objective [–]");
  });
});
