import { describe, expect, it } from "vitest";
import { checkMatrix, describeForm, diagonalOf, dimOf, fullFromDiagonal, type JsonSchema } from "./schema";

// The shape pydantic 2 emits for a KalmanConfig subclass (MatrixSpec = list[float] | list[list[float]]).
const matrixSpec: JsonSchema = {
  anyOf: [
    { items: { type: "number" }, type: "array" },
    { items: { items: { type: "number" }, type: "array" }, type: "array" },
  ],
};
const ekfSchema: JsonSchema = {
  title: "Config",
  type: "object",
  additionalProperties: false,
  properties: {
    estimator: { const: "ekf", default: "ekf", title: "Estimator", type: "string" },
    x0: { anyOf: [{ items: { type: "number" }, type: "array" }, { type: "null" }], default: null, title: "X0", "x-dim": "states", "x-kind": "vector" },
    P0: { ...matrixSpec, title: "P0", "x-dim": "states", "x-kind": "covariance", "x-scale": "log", "x-definite": "positive" },
    Q: { ...matrixSpec, title: "Q", "x-dim": "states", "x-kind": "covariance", "x-scale": "log", "x-definite": "semidefinite" },
    R: { ...matrixSpec, title: "R", "x-dim": "outputs", "x-kind": "covariance", "x-scale": "log", "x-definite": "positive" },
    clip_to_bounds: { default: true, title: "Clip To Bounds", type: "boolean", "x-advanced": true },
    covariance_update: { default: "joseph", enum: ["joseph", "symmetrised"], title: "Covariance Update", type: "string", "x-advanced": true },
    jit: { default: true, title: "Jit", type: "boolean", "x-advanced": true },
  },
  required: ["P0", "Q", "R"],
};

describe("describeForm", () => {
  it("derives one field per setting, skipping the estimator discriminator", () => {
    const fields = describeForm(ekfSchema);
    expect(fields.map((f) => f.name)).toEqual(["x0", "P0", "Q", "R", "clip_to_bounds", "covariance_update", "jit"]);
  });

  it("recognises covariance matrices, nullable vectors, enums and booleans", () => {
    const byName = Object.fromEntries(describeForm(ekfSchema).map((f) => [f.name, f]));
    expect(byName.P0.kind).toBe("matrix");
    expect(byName.P0.required).toBe(true);
    expect(byName.x0.kind).toBe("vector");
    expect(byName.x0.nullable).toBe(true);
    expect(byName.covariance_update.kind).toBe("enum");
    expect(byName.covariance_update.options).toEqual(["joseph", "symmetrised"]);
    expect(byName.jit.kind).toBe("boolean");
    expect(byName.jit.advanced).toBe(true); // the schema's x-advanced, not the field's name
    expect(byName.R.advanced).toBe(false);
  });

  it("sizes P0/Q by states and R by outputs from their x-dim", () => {
    const byName = Object.fromEntries(describeForm(ekfSchema).map((f) => [f.name, f]));
    expect(byName.P0.dim).toBe("states");
    expect(byName.Q.dim).toBe("states");
    expect(byName.R.dim).toBe("outputs");
    expect(byName.R).toMatchObject({ xKind: "covariance", scale: "log", definite: "positive" });
    // definiteness comes from the schema's x-definite, not from the field's name
    expect(byName.Q.definite).toBe("semidefinite");
    expect(byName.x0.definite).toBeUndefined();
  });

  it("follows $ref into $defs and keeps integer bounds (an MHE window)", () => {
    const schema: JsonSchema = {
      $defs: { Solver: { enum: ["ipopt", "sqp"], type: "string", title: "Solver" } },
      properties: {
        N: { type: "integer", minimum: 1, maximum: 500, default: 10, title: "N", "x-kind": "count", "x-range": [1, 100], "x-scale": "linear" },
        solver: { $ref: "#/$defs/Solver", default: "ipopt" },
        rho: { ...matrixSpec, title: "Rho", description: "arrival weight per state", "x-dim": "states" },
      },
    };
    const [N, solver, rho] = describeForm(schema);
    expect(N).toMatchObject({ kind: "integer", minimum: 1, maximum: 500, default: 10, xKind: "count", range: [1, 100], scale: "linear" });
    expect(solver).toMatchObject({ kind: "enum", options: ["ipopt", "sqp"], default: "ipopt" });
    expect(rho).toMatchObject({ kind: "matrix", dim: "states" });
  });

  it("treats a oneOf of consts as a choice and exclusive bounds as minimum", () => {
    const schema: JsonSchema = {
      properties: {
        points: { oneOf: [{ const: "julier" }, { const: "merwe" }], title: "Points" },
        alpha: { type: "number", exclusiveMinimum: 0, maximum: 1, title: "Alpha" },
      },
    };
    const [points, alpha] = describeForm(schema);
    expect(points.kind).toBe("enum");
    expect(points.options).toEqual(["julier", "merwe"]);
    expect(alpha).toMatchObject({ kind: "number", minimum: 0, maximum: 1 });
  });

  it("treats 'a number or one per entry' as a weight vector on log sliders", () => {
    const schema: JsonSchema = {
      properties: { rho: { anyOf: [{ type: "number" }, { type: "array", items: { type: "number" } }, { type: "null" }], default: null, "x-dim": "states" } },
    };
    const [rho] = describeForm(schema);
    expect(rho).toMatchObject({ kind: "matrix", diagonalOnly: true, nullable: true, dim: "states" });
  });

  it("reads the dimension from x-dim only, never from the field or estimator name", () => {
    // MHE's Q weights the measurements: the schema says so, whatever the name suggests
    expect(dimOf({ "x-dim": "outputs" })).toBe("outputs");
    expect(dimOf({ "x-dim": "parameters" })).toBe("parameters");
    expect(dimOf({ description: "process noise per state" })).toBe("unknown");
    expect(dimOf({ "x-dim": "slots" })).toBe("unknown");
    const [q] = describeForm({ properties: { Q: { ...matrixSpec } } });
    expect(q.dim).toBe("unknown");
  });
});

describe("matrix values", () => {
  it("converts between diagonal and full form", () => {
    const full = fullFromDiagonal([1, 2, 3]);
    expect(full).toEqual([[1, 0, 0], [0, 2, 0], [0, 0, 3]]);
    expect(diagonalOf(full)).toEqual([1, 2, 3]);
    expect(diagonalOf([4, 5])).toEqual([4, 5]);
  });

  it("reports size, sign and symmetry problems naming the field", () => {
    expect(checkMatrix([1, 2], 3, "Q")).toBe("Q: 2 entries, expected 3");
    expect(checkMatrix([1, -2, 3], 3, "Q")).toMatch(/^Q: entries must be finite/);
    expect(checkMatrix([[1, 2], [3, 1]], 2, "P0")).toMatch(/^P0: the matrix must be symmetric/);
    expect(checkMatrix([[1, 0.5], [0.5, 1]], 2, "P0")).toBeNull();
    expect(checkMatrix([[1, 0]], 2, "P0")).toBe("P0: 1 rows, expected 2");
    expect(checkMatrix([[1, 2], [2, 1]], 2, "P0", true)).toBe("P0: the matrix must be positive definite");
    expect(checkMatrix([[1, 1], [1, 1]], 2, "Q")).toBeNull(); // semi-definite is fine for Q
    expect(checkMatrix([[1, 1], [1, 1]], 2, "P0", true)).toMatch(/positive definite/);
    expect(checkMatrix([[-1]], 1, "R", true)).toMatch(/positive definite/);
    expect(checkMatrix([0, 1], 2, "R", true)).toMatch(/> 0/);
  });
});
