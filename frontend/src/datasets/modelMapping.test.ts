import { describe, expect, it } from "vitest";
import { buildMapping, parseCsvPreview, type ColumnSetting } from "./csv";
import { editedParams, guessRolesFromModel, missingChannels, modelKeys, paramFields, paramOfError, type ModelChannels } from "./modelMapping";

const ev: ModelChannels = {
  name: "ev",
  states: [{ name: "v", unit: "m/s" }, { name: "omega1", unit: "rad/s" }, { name: "mu", unit: "" }],
  inputs: [{ name: "T", unit: "N m" }],
  outputs: [{ name: "v", unit: "m/s" }, { name: "omega1", unit: "rad/s" }],
};

describe("guessRolesFromModel", () => {
  it("takes roles from the model's channel names; output and state -> output+truth", () => {
    const p = parseCsvPreview("time,T,v,omega1,mu,extra,label\n0,1,2,3,4,5,a\n1,1,2,3,4,5,b\n");
    const g = guessRolesFromModel(p, ev);
    expect(g.map((c) => c.role)).toEqual(["time", "input", "output+truth", "output+truth", "truth", "ignore", "ignore"]);
    expect(g[1]).toEqual({ role: "input", channel: "T", unit: "N m" });
    expect(g[4]).toEqual({ role: "truth", channel: "mu", unit: "" });
  });

  it("matches case-insensitively with the model's spelling, and u:/z:/x: prefixes", () => {
    const battery: ModelChannels = { name: "battery", states: [{ name: "SOC" }, { name: "U_p", unit: "V" }], inputs: [{ name: "i", unit: "A" }], outputs: [{ name: "U_t", unit: "V" }] };
    const p = parseCsvPreview("t,I,u_t,soc,x:U_p\n0,1,2,3,4\n");
    const g = guessRolesFromModel(p, battery);
    expect(g.map((c) => [c.role, c.channel])).toEqual([
      ["time", "t"],
      ["input", "i"],
      ["output", "U_t"],
      ["truth", "SOC"],
      ["truth", "U_p"],
    ]);
  });

  it("a column named t that is a model channel is not the time", () => {
    const m: ModelChannels = { name: "m", states: [{ name: "t" }], inputs: [], outputs: [{ name: "y" }] };
    const g = guessRolesFromModel(parseCsvPreview("time,t,y\n0,1,2\n"), m);
    expect(g.map((c) => c.role)).toEqual(["time", "truth", "output"]);
  });

  it("missingChannels lists model inputs/outputs with no column", () => {
    const cols = [{ role: "input" as const, channel: "T" }, { role: "output+truth" as const, channel: "v" }];
    expect(missingChannels(cols, ev)).toEqual({ inputs: [], outputs: ["omega1"] });
  });
});

describe("the mapping with model keys", () => {
  it("an output+truth column is in both outputs and truth; model and model_params travel with it", () => {
    const cols: ColumnSetting[] = [
      { column: "time", role: "time", channel: "time", unit: "s" },
      { column: "T", role: "input", channel: "T", unit: "N m" },
      { column: "v", role: "output+truth", channel: "v", unit: "m/s" },
      { column: "mu", role: "truth", channel: "mu", unit: "" },
      { column: "extra", role: "ignore", channel: "extra", unit: "" },
    ];
    const m = { ...buildMapping(cols), ...modelKeys("ev", { m: 1500 }) };
    expect(m.inputs).toEqual({ T: "T" });
    expect(m.outputs).toEqual({ v: "v" });
    expect(m.truth).toEqual({ v: "v", mu: "mu" });
    expect(m.units).toEqual({ T: "N m", v: "m/s" });
    expect(m).toMatchObject({ model: "ev", model_params: { ev: { m: 1500 } } });
    expect(modelKeys("ev", {})).toEqual({ model: "ev" });
    expect(modelKeys(null, { a: 1 })).toEqual({});
  });
});

describe("parameters panel", () => {
  const battery = {
    params: { C_n: 2.1002, eta: 1, ocv_coeffs: [3.8, 0.24, 0.33], n: 3 },
    params_schema: {
      $defs: { Basis: { enum: ["soc", "centered"], type: "string", title: "Basis" } },
      properties: {
        C_n: { type: "number", description: "nominal capacity [Ah]" },
        eta: { type: "number" },
        ocv_coeffs: { type: "array", items: { type: "number" } },
        ocv_basis: { $ref: "#/$defs/Basis", default: "centered" },
        n: { type: "integer" },
        table: { anyOf: [{ type: "array", items: { type: "array" } }, { type: "null" }], default: null },
      },
    },
  };

  it("fields from the schema: numbers, comma lists, a select for an enum ($ref)", () => {
    const f = paramFields(battery);
    expect(f.map((x) => [x.name, x.kind, x.initial])).toEqual([
      ["C_n", "number", "2.1002"],
      ["eta", "number", "1"],
      ["ocv_coeffs", "numbers", "3.8, 0.24, 0.33"],
      ["ocv_basis", "choice", "centered"],
      ["n", "integer", "3"],
      ["table", "json", ""],
    ]);
    expect(f[3].choices).toEqual(["soc", "centered"]);
    expect(f[0].description).toBe("nominal capacity [Ah]");
  });

  it("only edited values are carried, typed; bad ones are named like the server does", () => {
    const f = paramFields(battery);
    const out = editedParams(f, { C_n: "2.3", eta: "1", ocv_coeffs: "3.7, 0.5,0.1, -0.2", ocv_basis: "soc", n: "2.5" }, "battery");
    expect(out.values).toEqual({ C_n: 2.3, ocv_coeffs: [3.7, 0.5, 0.1, -0.2], ocv_basis: "soc" });
    expect(out.errors).toEqual({ n: "mapping.model_params.battery.n: '2.5' is not a whole number" });
    expect(editedParams(f, { ocv_coeffs: "1, a" }, "battery").errors.ocv_coeffs).toMatch(/item 2 'a' is not a number/);
    expect(editedParams(f, { ocv_basis: "linear" }, "battery").errors.ocv_basis).toMatch(/one of soc, centered/);
  });

  it("paramOfError finds the parameter of a server message", () => {
    expect(paramOfError("mapping.model_params.battery.ocv_coeffs: need at least 2 values", "battery")).toBe("ocv_coeffs");
    expect(paramOfError("mapping.outputs: column 'x' not found", "battery")).toBeNull();
  });
});
