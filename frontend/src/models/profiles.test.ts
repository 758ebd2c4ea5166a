import { describe, expect, it } from "vitest";
import { defaultProfile, fieldOf, parseList, profileSpec, simulationBody, type ProfileForm, type SimulationForm } from "./profiles";

const base = (patch: Partial<ProfileForm>): ProfileForm => ({ ...defaultProfile(2), ...patch });

describe("profileSpec", () => {
  it("builds each kind with its numbers", () => {
    expect(profileSpec(base({ kind: "constant", value: "1.5" }), "inputs.F")).toEqual({ kind: "constant", value: 1.5 });
    expect(profileSpec(base({ kind: "steps", times: "0, 2,5", values: "0 1 -1" }), "inputs.F")).toEqual({ kind: "steps", times: [0, 2, 5], values: [0, 1, -1] });
    expect(profileSpec(base({ kind: "random_walk", std: "0.5", hold: "0.2", start: "1", lower: "", upper: "3" }), "inputs.F")).toEqual({
      kind: "random_walk",
      std: 0.5,
      hold: 0.2,
      start: 1,
      upper: 3,
    });
    expect(profileSpec(base({ kind: "chirp", amplitude: "2", f0: "0.1", f1: "5", offset: "-1" }), "inputs.F")).toEqual({
      kind: "chirp",
      amplitude: 2,
      f0: 0.1,
      f1: 5,
      offset: -1,
    });
  });

  it("names the field and the bad item", () => {
    expect(() => profileSpec(base({ kind: "constant", value: "abc" }), "inputs.F")).toThrow(/^inputs\.F\.value: 'abc' is not a number/);
    expect(() => profileSpec(base({ kind: "steps", times: "0, 1", values: "1" }), "inputs.F")).toThrow(/^inputs\.F\.values: 1 values for 2 times/);
    expect(() => profileSpec(base({ kind: "steps", times: "0, 3, 2", values: "1,2,3" }), "inputs.F")).toThrow(/^inputs\.F\.times: times must increase/);
    expect(() => profileSpec(base({ kind: "random_walk", hold: "0" }), "inputs.F")).toThrow(/^inputs\.F\.hold: must be greater than 0/);
    expect(() => profileSpec(base({ kind: "random_walk", lower: "2", upper: "1" }), "inputs.F")).toThrow(/^inputs\.F\.upper/);
    expect(() => profileSpec(base({ kind: "chirp", f1: "" }), "inputs.F")).toThrow(/^inputs\.F\.f1: enter a number/);
    expect(() => parseList("1, x", "a")).toThrow(/^a: item 2 'x' is not a number/);
  });
});

describe("defaultProfile", () => {
  it("follows the record's timing: chirp from 2 periods per record to a fifth of Nyquist", () => {
    const p = defaultProfile(-3, { duration: 10000, Ts: 10 });
    expect(p.kind).toBe("chirp");
    expect([p.amplitude, p.f0, p.f1]).toEqual(["3", "0.0002", "0.01"]);
    expect(p.times).toBe("0, 2000, 5000");
    expect(p.values).toBe("0, 3, -3");
    expect(profileSpec(p, "inputs.i")).toEqual({ kind: "chirp", amplitude: 3, f0: 0.0002, f1: 0.01, offset: 0 });
  });
});

describe("simulationBody", () => {
  const form: SimulationForm = {
    duration: "10",
    Ts: "",
    seed: "3",
    noise: "0.02",
    inputs: { F: base({ kind: "constant", value: "1" }) },
  };

  it("is the POST /api/simulations body, Ts only when given", () => {
    expect(simulationBody("mass_spring", ["F"], form)).toEqual({
      spec: { model: "mass_spring", duration: 10, inputs: { F: { kind: "constant", value: 1 } } },
      seed: 3,
      noise: 0.02,
      width: 800,
    });
    const b = simulationBody("mass_spring", ["F"], { ...form, Ts: "0.05" }, { modelText: "name: x", saveAs: "ms-sim", width: 400 });
    expect(b.spec.Ts).toBe(0.05);
    expect(b.model_text).toBe("name: x");
    expect(b.save_as).toBe("ms-sim");
    expect(b.width).toBe(400);
  });

  it("refuses bad numbers and missing profiles with the field", () => {
    expect(() => simulationBody("m", ["F"], { ...form, duration: "0" })).toThrow(/^duration:/);
    expect(() => simulationBody("m", ["F"], { ...form, Ts: "20" })).toThrow(/^Ts: must be shorter/);
    expect(() => simulationBody("m", ["F"], { ...form, seed: "1.5" })).toThrow(/^seed:/);
    expect(() => simulationBody("m", ["F"], { ...form, noise: "-1" })).toThrow(/^noise:/);
    expect(() => simulationBody("m", ["F", "G"], form)).toThrow(/^inputs\.G: no profile/);
    expect(simulationBody("m", ["F"], { ...form, noise: "" }).noise).toBe(0);
  });

  it("fieldOf finds the field of a message", () => {
    expect(fieldOf("inputs.F.values: 1 values for 2 times")).toBe("inputs.F.values");
    expect(fieldOf("duration: enter a number")).toBe("duration");
    expect(fieldOf("something went wrong")).toBeNull();
  });
});
