// Model-first import: with a model chosen, the CSV columns' roles are guessed from the model's
// channel names, and a parameters panel (from the model's params_schema) adds the values the
// user edits to the mapping as `model_params: {MODEL: {...}}` (ARCHITECTURE "Datasets that
// carry parameters and truth"). Pure functions: the page holds the state.
import type { CsvPreview, Role } from "./csv";

/** The part of a model description (GET /api/models) that the import form reads. */
export interface ModelChannels {
  name: string;
  states: { name: string; unit?: string }[];
  inputs: { name: string; unit?: string }[];
  outputs: { name: string; unit?: string }[];
  params?: unknown;
  params_schema?: unknown;
}

export interface GuessedColumn {
  role: Role;
  /** the model's spelling of the channel ("" when the column matches none) */
  channel: string;
  unit: string;
}

const TIME = /^(t|time|time_s|time \[s\]|seconds?)$/i;

/**
 * Roles of the columns from the model's channel names: a column named like an input is an
 * input, like an output an output, like a state truth; named like both an output and a state,
 * it is the output and that state's truth. `u:`, `z:`, `x:` prefixes (estune's own Parquet
 * names) pick the role outright. An exact match wins over a case-insensitive one. Columns that
 * match nothing are ignored (the model would not read them); the time column is found by name.
 */
export function guessRolesFromModel(p: CsvPreview, model: ModelChannels): GuessedColumn[] {
  const unitOf = (list: { name: string; unit?: string }[], n: string) => list.find((v) => v.name === n)?.unit ?? "";
  const find = (list: { name: string }[], name: string): string | undefined => {
    const exact = list.find((v) => v.name === name);
    if (exact) return exact.name;
    const lower = name.toLowerCase();
    const loose = list.filter((v) => v.name.toLowerCase() === lower);
    return loose.length === 1 ? loose[0].name : undefined;
  };
  const timeIdx = p.columns.findIndex((c) => TIME.test(c) && !find([...model.inputs, ...model.outputs, ...model.states], c));
  return p.columns.map((col, j) => {
    if (j === timeIdx) return { role: "time", channel: col, unit: "s" };
    const prefixed = /^([uzx]):(.+)$/.exec(col);
    if (prefixed) {
      const [, kind, rest] = prefixed;
      const list = kind === "u" ? model.inputs : kind === "z" ? model.outputs : model.states;
      const hit = find(list, rest);
      if (hit) return { role: kind === "u" ? "input" : kind === "z" ? "output" : "truth", channel: hit, unit: unitOf(list, hit) };
    }
    const input = find(model.inputs, col);
    if (input) return { role: "input", channel: input, unit: unitOf(model.inputs, input) };
    const output = find(model.outputs, col);
    const state = find(model.states, col);
    if (output && state && output === state) return { role: "output+truth", channel: output, unit: unitOf(model.outputs, output) || unitOf(model.states, state) };
    if (output) return { role: "output", channel: output, unit: unitOf(model.outputs, output) };
    if (state) return { role: "truth", channel: state, unit: unitOf(model.states, state) };
    return { role: "ignore", channel: col, unit: "" };
  });
}

/** Which of the model's channels no column was given for (the page warns before sending). */
export function missingChannels(cols: { role: Role; channel: string }[], model: ModelChannels): { inputs: string[]; outputs: string[] } {
  const has = (roles: Role[], n: string) => cols.some((c) => roles.includes(c.role) && c.channel === n);
  return {
    inputs: model.inputs.map((v) => v.name).filter((n) => !has(["input"], n)),
    outputs: model.outputs.map((v) => v.name).filter((n) => !has(["output", "output+truth"], n)),
  };
}

// ---- parameters panel ------------------------------------------------------------------

export type ParamKind = "number" | "integer" | "boolean" | "numbers" | "choice" | "json";

export interface ParamField {
  name: string;
  kind: ParamKind;
  title: string;
  description: string;
  /** the model's current value, as the form shows it */
  initial: string;
  /** for `choice` */
  choices?: string[];
}

type Obj = Record<string, unknown>;
const isObj = (v: unknown): v is Obj => typeof v === "object" && v !== null && !Array.isArray(v);

/** Follow a local `$ref` and unwrap `anyOf`/`allOf` of one non-null schema (pydantic's shapes). */
function resolve(schema: unknown, root: Obj): Obj {
  let s: unknown = schema;
  for (let guard = 0; guard < 8 && isObj(s); guard++) {
    if (typeof s.$ref === "string") {
      const path = s.$ref.replace(/^#\//, "").split("/");
      let t: unknown = root;
      for (const k of path) t = isObj(t) ? t[k] : undefined;
      s = { ...(isObj(t) ? t : {}), ...Object.fromEntries(Object.entries(s).filter(([k]) => k !== "$ref")) };
      continue;
    }
    const alt = (s.anyOf ?? s.allOf ?? s.oneOf) as unknown[] | undefined;
    if (Array.isArray(alt)) {
      const nonNull = alt.filter((a) => !(isObj(a) && a.type === "null"));
      if (nonNull.length === 1) {
        const rest = Object.fromEntries(Object.entries(s).filter(([k]) => !["anyOf", "allOf", "oneOf"].includes(k)));
        s = { ...rest, ...(isObj(nonNull[0]) ? nonNull[0] : {}) };
        continue;
      }
    }
    break;
  }
  return isObj(s) ? s : {};
}

function show(v: unknown, kind: ParamKind): string {
  if (v === undefined || v === null) return "";
  if (kind === "numbers" && Array.isArray(v)) return v.map((x) => String(x)).join(", ");
  if (kind === "json") return JSON.stringify(v);
  return String(v);
}

/** The form fields of a model's parameters (its Params JSON schema, values from `params`). */
export function paramFields(model: Pick<ModelChannels, "params" | "params_schema">): ParamField[] {
  const root = isObj(model.params_schema) ? model.params_schema : {};
  const props = isObj(root.properties) ? root.properties : {};
  const values = isObj(model.params) ? model.params : {};
  return Object.entries(props).map(([name, raw]) => {
    const s = resolve(raw, root);
    const items = resolve(s.items, root);
    let kind: ParamKind = "json";
    let choices: string[] | undefined;
    if (Array.isArray(s.enum) && s.enum.every((e) => typeof e === "string")) {
      kind = "choice";
      choices = s.enum as string[];
    } else if (s.type === "number") kind = "number";
    else if (s.type === "integer") kind = "integer";
    else if (s.type === "boolean") kind = "boolean";
    else if (s.type === "array" && (items.type === "number" || items.type === "integer")) kind = "numbers";
    const value = name in values ? values[name] : s.default;
    return {
      name,
      kind,
      title: typeof s.title === "string" ? s.title : name,
      description: typeof s.description === "string" ? s.description : "",
      initial: show(value, kind),
      ...(choices ? { choices } : {}),
    };
  });
}

/** One typed value of a field; errors name `mapping.model_params.MODEL.PARAM` like the server. */
export function parseParam(f: ParamField, text: string, model: string): unknown {
  const field = `mapping.model_params.${model}.${f.name}`;
  const s = text.trim();
  switch (f.kind) {
    case "number":
    case "integer": {
      const x = Number(s);
      if (s === "" || !Number.isFinite(x)) throw new Error(`${field}: '${s}' is not a number`);
      if (f.kind === "integer" && !Number.isInteger(x)) throw new Error(`${field}: '${s}' is not a whole number`);
      return x;
    }
    case "boolean":
      if (s !== "true" && s !== "false") throw new Error(`${field}: must be true or false`);
      return s === "true";
    case "numbers": {
      const items = s.split(/[\s,;]+/).filter((p) => p !== "");
      if (!items.length) throw new Error(`${field}: enter a comma list of numbers`);
      return items.map((p, i) => {
        const x = Number(p);
        if (!Number.isFinite(x)) throw new Error(`${field}: item ${i + 1} '${p}' is not a number`);
        return x;
      });
    }
    case "choice":
      if (!f.choices?.includes(s)) throw new Error(`${field}: one of ${f.choices?.join(", ")}`);
      return s;
    case "json":
      try {
        return JSON.parse(s);
      } catch {
        throw new Error(`${field}: not valid JSON`);
      }
  }
}

/**
 * The edited parameters: only fields whose text differs from the model's value are carried
 * (so the dataset stores what is particular to it). Every bad field is reported, not just the
 * first: `errors` maps parameter name to message.
 */
export function editedParams(fields: ParamField[], edits: Record<string, string>, model: string): { values: Record<string, unknown>; errors: Record<string, string> } {
  const values: Record<string, unknown> = {};
  const errors: Record<string, string> = {};
  for (const f of fields) {
    const text = edits[f.name];
    if (text === undefined || text.trim() === f.initial.trim()) continue;
    try {
      values[f.name] = parseParam(f, text, model);
    } catch (e) {
      errors[f.name] = (e as Error).message;
    }
  }
  return { values, errors };
}

/** The mapping's model keys: `{model, model_params: {MODEL: {...}}}` (params only if edited). */
export function modelKeys(model: string | null | undefined, params: Record<string, unknown>): { model?: string; model_params?: Record<string, Record<string, unknown>> } {
  if (!model) return {};
  return Object.keys(params).length ? { model, model_params: { [model]: params } } : { model };
}

/** The parameter a server message is about: "mapping.model_params.battery.C_n: ..." -> "C_n". */
export function paramOfError(message: string, model: string): string | null {
  const esc = model.replace(/[.*+?^${}()|[\]\\]/g, "\\$&");
  const m = new RegExp(`model_params\\.${esc}\\.([A-Za-z_][A-Za-z0-9_]*)`).exec(message);
  return m ? m[1] : null;
}
