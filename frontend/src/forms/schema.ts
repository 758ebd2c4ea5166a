// Turn an estimator config's JSON schema (pydantic `model_json_schema()`) into form field
// descriptors. The form is generated, never hand-written per estimator, so a new estimator or a
// new setting shows up in the browser without frontend changes.

export type JsonSchema = {
  type?: string | string[];
  title?: string;
  description?: string;
  default?: unknown;
  enum?: unknown[];
  const?: unknown;
  anyOf?: JsonSchema[];
  oneOf?: JsonSchema[];
  allOf?: JsonSchema[];
  items?: JsonSchema;
  properties?: Record<string, JsonSchema>;
  required?: string[];
  minimum?: number;
  maximum?: number;
  exclusiveMinimum?: number;
  exclusiveMaximum?: number;
  $ref?: string;
  [extension: string]: unknown;
};

/** Which model dimension a vector/matrix setting runs over: the field's `x-dim` in the schema
 * (backend estimators/fields.py; "parameters" = the model's identified parameters). */
type Dim = "states" | "outputs" | "inputs" | "parameters" | "unknown";
const DIMS: readonly Dim[] = ["states", "outputs", "inputs", "parameters"];

type FieldKind =
  | "matrix" //   covariance or weight: a diagonal list or a full matrix (MatrixSpec)
  | "vector" //   list of numbers (x0, bounds, arrival weights)
  | "number"
  | "integer"
  | "boolean"
  | "enum"
  | "string";

export interface FieldDescriptor {
  name: string;
  label: string;
  kind: FieldKind;
  description?: string;
  required: boolean;
  nullable: boolean;
  default?: unknown;
  options?: (string | number)[];
  minimum?: number;
  maximum?: number;
  dim: Dim;
  /** true for fields an ordinary user rarely changes (shown collapsed) */
  advanced: boolean;
  /** a weight vector (scalar or per entry, never a full matrix), e.g. MHE's arrival ρ */
  diagonalOnly?: boolean;
  /** the schema's `x-kind` (covariance, weight, vector, count, scalar, choice, flag, ...) */
  xKind?: string;
  /** the schema's `x-range` slider hint and its `x-scale` */
  range?: [number, number];
  scale?: "log" | "linear";
  /** the schema's `x-definite` of a covariance or weight: "positive" refuses zeros */
  definite?: "positive" | "semidefinite";
}


function resolveRef(ref: string, root: JsonSchema): JsonSchema {
  // only local refs ("#/$defs/Name") appear in pydantic schemas
  const parts = ref.replace(/^#\//, "").split("/");
  let node: unknown = root;
  for (const p of parts) node = (node as Record<string, unknown>)?.[p];
  if (!node || typeof node !== "object") throw new Error(`schema: cannot resolve ${ref}`);
  return node as JsonSchema;
}

/** Follow $ref and single-element allOf wrappers (pydantic emits both). */
function deref(s: JsonSchema, root: JsonSchema): JsonSchema {
  let cur = s;
  for (let i = 0; i < 16; i++) {
    if (cur.$ref) {
      const { $ref, ...rest } = cur;
      cur = { ...resolveRef($ref, root), ...rest };
    } else if (cur.allOf && cur.allOf.length === 1) {
      const { allOf, ...rest } = cur;
      cur = { ...deref(allOf[0], root), ...rest };
    } else return cur;
  }
  throw new Error("schema: $ref cycle");
}

function types(s: JsonSchema): string[] {
  if (Array.isArray(s.type)) return s.type;
  return s.type ? [s.type] : [];
}

function isNumberArray(s: JsonSchema, root: JsonSchema): boolean {
  if (!types(s).includes("array") || !s.items) return false;
  const it = deref(s.items, root);
  return types(it).includes("number") || types(it).includes("integer");
}

function isMatrixArray(s: JsonSchema, root: JsonSchema): boolean {
  if (!types(s).includes("array") || !s.items) return false;
  return isNumberArray(deref(s.items, root), root);
}

/** The dimension a vector/matrix runs over: its declared `x-dim`, never guessed from a name. */
export function dimOf(s: JsonSchema): Dim {
  const hint = s["x-dim"];
  return DIMS.includes(hint as Dim) ? (hint as Dim) : "unknown";
}

function rangeOf(s: JsonSchema): Pick<FieldDescriptor, "xKind" | "range" | "scale" | "definite"> {
  const r = s["x-range"];
  const range = Array.isArray(r) && r.length === 2 && r.every((x) => typeof x === "number") ? (r as [number, number]) : undefined;
  const scale = s["x-scale"] === "log" || s["x-scale"] === "linear" ? s["x-scale"] : undefined;
  const xKind = typeof s["x-kind"] === "string" ? s["x-kind"] : undefined;
  const definite = s["x-definite"] === "positive" || s["x-definite"] === "semidefinite" ? s["x-definite"] : undefined;
  return { xKind, range, scale, definite };
}

function nonNull(s: JsonSchema, root: JsonSchema): { inner: JsonSchema[]; nullable: boolean } {
  const alts = s.anyOf ?? s.oneOf;
  if (!alts) return { inner: [s], nullable: types(s).includes("null") };
  const resolved = alts.map((a) => deref(a, root));
  const inner = resolved.filter((a) => !(types(a).length === 1 && types(a)[0] === "null"));
  return { inner, nullable: inner.length < resolved.length };
}

/** Describe one property of the config schema as a form field. */
function describeField(
  name: string,
  raw: JsonSchema,
  root: JsonSchema,
  required: boolean,
): FieldDescriptor {
  const s = deref(raw, root);
  const { inner, nullable } = nonNull(s, root);
  const base = {
    name,
    label: s.title ?? name,
    description: s.description,
    required,
    nullable,
    default: s.default,
    advanced: s["x-advanced"] === true,
    ...rangeOf(s),
  };
  const dim = dimOf(s);
  const hasMatrix = inner.some((a) => isMatrixArray(a, root));
  const hasVector = inner.some((a) => isNumberArray(a, root));
  if (hasMatrix && hasVector) return { ...base, kind: "matrix", dim };
  // "a number or one per entry": a weight vector, tuned on a log scale like a covariance
  const hasScalar = inner.some((a) => types(a).includes("number") && !types(a).includes("array"));
  if (hasVector && hasScalar) return { ...base, kind: "matrix", dim, diagonalOnly: true };
  if (hasVector && inner.length === 1) return { ...base, kind: "vector", dim };
  const one = inner.length === 1 ? inner[0] : undefined;
  const options = one?.enum ?? (inner.every((a) => a.const !== undefined) ? inner.map((a) => a.const) : undefined);
  if (options && options.length) {
    return { ...base, kind: "enum", options: options as (string | number)[], dim: "unknown" };
  }
  const t = one ? types(one) : [];
  const bounds = one
    ? {
        minimum: one.minimum ?? one.exclusiveMinimum,
        maximum: one.maximum ?? one.exclusiveMaximum,
      }
    : {};
  if (t.includes("integer")) return { ...base, ...bounds, kind: "integer", dim: "unknown" };
  if (t.includes("number")) return { ...base, ...bounds, kind: "number", dim: "unknown" };
  if (t.includes("boolean")) return { ...base, kind: "boolean", dim: "unknown" };
  if (hasVector) return { ...base, kind: "vector", dim };
  return { ...base, kind: "string", dim: "unknown" };
}

/** All editable fields of an estimator config schema, in declaration order. */
export function describeForm(schema: JsonSchema): FieldDescriptor[] {
  const root = schema;
  const s = deref(schema, root);
  const req = new Set(s.required ?? []);
  return Object.entries(s.properties ?? {})
    .filter(([name]) => name !== "estimator")
    .map(([name, p]) => describeField(name, p, root, req.has(name)));
}

/** Length of a vector/matrix field given the model's dimensions (undefined when unknown). */
export function dimSize(
  dim: Dim,
  sizes: { states: number; outputs: number; inputs: number; parameters?: number },
): number | undefined {
  return dim === "unknown" ? undefined : sizes[dim];
}

/** A usable starting value for a field when neither the schema nor a preset gives one. */
export function initialValue(f: FieldDescriptor, n: number | undefined): unknown {
  if (f.default !== undefined) return f.default;
  if (f.kind === "matrix") return Array.from({ length: n ?? 1 }, () => 1);
  if (f.kind === "vector") return f.nullable ? null : Array.from({ length: n ?? 1 }, () => 0);
  if (f.kind === "boolean") return false;
  if (f.kind === "integer" || f.kind === "number") return f.minimum ?? 1;
  if (f.kind === "enum") return f.options?.[0];
  return f.nullable ? null : "";
}

/** Is this matrix value a diagonal list (vs a full matrix given as a list of rows)? */
export function isDiagonal(v: unknown): v is number[] {
  return Array.isArray(v) && v.every((x) => typeof x === "number");
}

/** Diagonal of a full matrix, or the list itself. */
export function diagonalOf(v: unknown): number[] {
  if (isDiagonal(v)) return v;
  if (Array.isArray(v)) return v.map((row, i) => (Array.isArray(row) ? Number(row[i]) : NaN));
  return [];
}

/** A full matrix built from a diagonal. */
export function fullFromDiagonal(d: number[]): number[][] {
  return d.map((x, i) => d.map((_, j) => (i === j ? x : 0)));
}

/** Cholesky test: is the symmetric matrix positive definite (semi-definite with `semi`)? */
function isPositiveDefinite(a: number[][], semi = false): boolean {
  const n = a.length;
  const L = a.map(() => new Array<number>(n).fill(0));
  const scale = Math.max(1e-300, ...a.map((r, i) => Math.abs(r[i])));
  for (let i = 0; i < n; i++) {
    for (let j = 0; j <= i; j++) {
      let sum = a[i][j];
      for (let k = 0; k < j; k++) sum -= L[i][k] * L[j][k];
      if (i === j) {
        if (sum <= (semi ? -1e-12 * scale : 0)) return false;
        L[i][i] = Math.sqrt(Math.max(sum, 0));
      } else {
        L[i][j] = L[j][j] > 0 ? sum / L[j][j] : 0;
      }
    }
  }
  return true;
}

/**
 * Check a matrix value against its expected size and definiteness (`strict`: positive
 * definite, as P0 and R must be; else semi-definite, as Q may be); an error message or null.
 */
export function checkMatrix(v: unknown, n: number | undefined, label: string, strict = false): string | null {
  if (isDiagonal(v)) {
    if (n !== undefined && v.length !== n) return `${label}: ${v.length} entries, expected ${n}`;
    if (v.some((x) => !Number.isFinite(x) || x < 0 || (strict && x === 0))) {
      return `${label}: entries must be finite and ${strict ? "> 0" : "≥ 0"}`;
    }
    return null;
  }
  if (!Array.isArray(v)) return `${label}: give a diagonal or a matrix`;
  const rows = v as unknown[];
  if (n !== undefined && rows.length !== n) return `${label}: ${rows.length} rows, expected ${n}`;
  for (let i = 0; i < rows.length; i++) {
    const r = rows[i];
    if (!Array.isArray(r) || r.length !== rows.length) return `${label}: the matrix must be square`;
    for (let j = 0; j < r.length; j++) {
      if (!Number.isFinite(r[j])) return `${label}: entry (${i + 1}, ${j + 1}) is not a number`;
      const rj = rows[j] as number[];
      if (Math.abs(r[j] - rj[i]) > 1e-12 * Math.max(1, Math.abs(r[j]))) {
        return `${label}: the matrix must be symmetric (entry ${i + 1},${j + 1})`;
      }
    }
  }
  if (!isPositiveDefinite(rows as number[][], !strict)) {
    return `${label}: the matrix must be positive ${strict ? "definite" : "semi-definite"}`;
  }
  return null;
}

