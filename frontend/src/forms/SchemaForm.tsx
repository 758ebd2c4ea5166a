// The settings form of one estimator, generated from its config's JSON schema (see schema.ts).
import { memo, useCallback, useId, useRef, useState } from "react";
import { LogSlider } from "./LogSlider";
import { fmt, parseNumber } from "./logscale";
import {
  checkMatrix,
  diagonalOf,
  dimSize,
  fullFromDiagonal,
  isDiagonal,
  type FieldDescriptor,
} from "./schema";

export interface VarInfo {
  name: string;
  unit: string;
}

export interface ModelDims {
  states: VarInfo[];
  outputs: VarInfo[];
  inputs: VarInfo[];
}

export type ConfigValue = Record<string, unknown>;

export interface SchemaFormProps {
  estimator: string;
  fields: FieldDescriptor[];
  value: ConfigValue;
  onChange: (next: ConfigValue) => void;
  dims: ModelDims;
  /** per-field server errors (from a failed run) */
  errors?: Record<string, string>;
}

/** "V" -> "V²", "m/s" -> "(m/s)²": the unit of a variance of that signal. */
export function unitSquared(unit: string): string {
  if (!unit) return "";
  return /^[A-Za-zΩμ°]+$/.test(unit) ? `${unit}²` : `(${unit})²`;
}

function varsFor(f: FieldDescriptor, dims: ModelDims): VarInfo[] | undefined {
  // the model's identified parameters are not part of its variables here
  return f.dim === "unknown" || f.dim === "parameters" ? undefined : dims[f.dim];
}

function entryLabel(vars: VarInfo[] | undefined, i: number): string {
  return vars?.[i]?.name ?? `#${i + 1}`;
}

function MatrixField({ f, value, onChange, dims, estimator }: {
  f: FieldDescriptor;
  value: unknown;
  onChange: (v: unknown) => void;
  dims: ModelDims;
  estimator: string;
}) {
  const vars = varsFor(f, dims);
  const n = dimSize(f.dim, { states: dims.states.length, outputs: dims.outputs.length, inputs: dims.inputs.length });
  if (value === null || value === undefined) {
    // optional weight left to the estimator's default
    return (
      <fieldset className="matrix-field" data-field={f.name}>
        <legend title={f.description}>{f.label}</legend>
        <label className="check">
          <input type="checkbox" checked={false} onChange={() => onChange(Array.from({ length: n ?? 1 }, () => 1))} /> set {f.name}
          <span className="muted"> (now: the estimator's default)</span>
        </label>
      </fieldset>
    );
  }
  if (typeof value === "number") {
    // a scalar weight applies to every entry
    return (
      <fieldset className="matrix-field" data-field={f.name}>
        <legend title={f.description}>{f.label} <span className="muted">scalar (every entry)</span></legend>
        <LogSlider testId={`${estimator}-${f.name}-all`} label={`${f.name} (all)`} value={value} allowZero onChange={onChange} />
        <button type="button" className="link small" onClick={() => onChange(Array.from({ length: n ?? 1 }, () => value))}>
          Set per entry
        </button>
      </fieldset>
    );
  }
  const full = !isDiagonal(value);
  const diag = diagonalOf(value);
  const allowZero = f.definite !== "positive";
  const problem = checkMatrix(value, n, f.name, !allowZero);
  return (
    <fieldset className="matrix-field" data-field={f.name}>
      <legend title={f.description}>
        {f.label}
        <span className="muted"> {full ? "full matrix" : f.diagonalOnly ? "per entry" : "diagonal"}</span>
      </legend>
      {!full
        ? diag.map((x, i) => (
            <LogSlider
              key={i}
              testId={`${estimator}-${f.name}-${i}`}
              label={`${f.name} ${entryLabel(vars, i)}`}
              unit={vars && f.xKind === "covariance" ? unitSquared(vars[i]?.unit ?? "") : undefined}
              value={x}
              allowZero={allowZero}
              onChange={(v) => onChange(diag.map((d, j) => (j === i ? v : d)))}
            />
          ))
        : <MatrixGrid value={value as number[][]} vars={vars} name={f.name} onChange={onChange} />}
      {problem ? <div className="field-error" role="alert">{problem}</div> : null}
      {!f.diagonalOnly || full ? (
        <button
          type="button"
          className="link small"
          onClick={() => onChange(full ? diagonalOf(value) : fullFromDiagonal(diag))}
        >
          {full ? "Use diagonal only" : "Enter full matrix"}
        </button>
      ) : null}
      {f.nullable ? (
        <button type="button" className="link small" onClick={() => onChange(null)}>
          Use the default
        </button>
      ) : null}
    </fieldset>
  );
}

function MatrixGrid({ value, vars, name, onChange }: {
  value: number[][];
  vars: VarInfo[] | undefined;
  name: string;
  onChange: (v: number[][]) => void;
}) {
  const set = (i: number, j: number, text: string) => {
    const v = parseNumber(text);
    if (v === null) return;
    // keep it symmetric: editing (i, j) also sets (j, i)
    const next = value.map((row) => [...row]);
    next[i][j] = v;
    next[j][i] = v;
    onChange(next);
  };
  return (
    <table className="matrix-grid">
      <thead>
        <tr>
          <th />
          {value.map((_, j) => <th key={j} scope="col">{entryLabel(vars, j)}</th>)}
        </tr>
      </thead>
      <tbody>
        {value.map((row, i) => (
          <tr key={i}>
            <th scope="row">{entryLabel(vars, i)}</th>
            {row.map((x, j) => (
              <td key={j}>
                <input
                  type="text"
                  inputMode="decimal"
                  className="num"
                  aria-label={`${name}[${i + 1},${j + 1}]`}
                  defaultValue={fmt(x, 4)}
                  key={`${i}-${j}-${x}`}
                  onBlur={(e) => set(i, j, e.target.value)}
                  onKeyDown={(e) => e.key === "Enter" && set(i, j, (e.target as HTMLInputElement).value)}
                />
              </td>
            ))}
          </tr>
        ))}
      </tbody>
    </table>
  );
}

function VectorField({ f, value, onChange, dims }: {
  f: FieldDescriptor;
  value: unknown;
  onChange: (v: unknown) => void;
  dims: ModelDims;
}) {
  const vars = varsFor(f, dims);
  const n = vars?.length ?? (Array.isArray(value) ? value.length : 1);
  const isNull = value === null || value === undefined;
  const arr = Array.isArray(value) ? (value as number[]) : [];
  const id = useId();
  return (
    <fieldset className="vector-field" data-field={f.name}>
      <legend title={f.description}>{f.label}</legend>
      {f.nullable ? (
        <label className="check">
          <input
            id={id}
            type="checkbox"
            checked={isNull}
            onChange={(e) => onChange(e.target.checked ? null : Array.from({ length: n }, (_, i) => arr[i] ?? 0))}
          />
          default{f.name === "x0" ? " (dataset truth at t₀, else the model's nominal state)" : ""}
        </label>
      ) : null}
      {!isNull
        ? arr.map((x, i) => (
            <NumberInput
              key={i}
              label={`${f.name} ${entryLabel(vars, i)}`}
              unit={vars?.[i]?.unit}
              value={x}
              onChange={(v) => onChange(arr.map((d, j) => (j === i ? v : d)))}
            />
          ))
        : null}
    </fieldset>
  );
}

/** A slider over the schema's x-range hint (x-scale log: equal ratios per step). */
function RangeSlider({ label, value, onChange, range, log, integer }: {
  label: string;
  value: number;
  onChange: (v: number) => void;
  range: [number, number];
  log: boolean;
  integer?: boolean;
}) {
  const [lo, hi] = range;
  const useLog = log && lo > 0;
  const toPos = (v: number) => (useLog ? Math.log10(Math.max(v, lo)) : v);
  const fromPos = (p: number) => {
    const v = useLog ? 10 ** p : p;
    return integer ? Math.round(v) : Number(v.toPrecision(3));
  };
  const [a, b] = [toPos(lo), toPos(hi)];
  return (
    <input
      type="range"
      aria-label={`${label} slider`}
      min={a}
      max={b}
      step={integer && !useLog ? 1 : (b - a) / 200}
      value={Math.min(b, Math.max(a, toPos(value)))}
      onChange={(e) => onChange(fromPos(Number(e.target.value)))}
    />
  );
}

function NumberInput({ label, unit, value, onChange, integer, min, max, range, log }: {
  label: string;
  unit?: string;
  value: number;
  onChange: (v: number) => void;
  integer?: boolean;
  min?: number;
  max?: number;
  range?: [number, number];
  log?: boolean;
}) {
  const id = useId();
  const [text, setText] = useState<string | null>(null);
  const [error, setError] = useState<string | null>(null);
  const commit = (t: string) => {
    const v = parseNumber(t);
    if (v === null) return setError("not a number");
    if (integer && !Number.isInteger(v)) return setError("must be a whole number");
    if (min !== undefined && v < min) return setError(`must be ≥ ${min}`);
    if (max !== undefined && v > max) return setError(`must be ≤ ${max}`);
    setError(null);
    setText(null);
    if (v !== value) onChange(v);
  };
  return (
    <div className="numfield">
      <label htmlFor={id}>
        {label}
        {unit ? <span className="unit"> [{unit}]</span> : null}
      </label>
      <input
        id={id}
        type="text"
        inputMode={integer ? "numeric" : "decimal"}
        className={error ? "num invalid" : "num"}
        aria-invalid={error ? true : undefined}
        value={text ?? (integer ? String(value) : fmt(value, 4))}
        onChange={(e) => setText(e.target.value)}
        onBlur={(e) => commit(e.target.value)}
        onKeyDown={(e) => e.key === "Enter" && commit((e.target as HTMLInputElement).value)}
      />
      {range ? (
        <RangeSlider label={label} value={value} range={range} log={Boolean(log)} integer={integer} onChange={(v) => {
          setText(null);
          setError(null);
          if (v !== value) onChange(v);
        }} />
      ) : null}
      {error ? <span className="field-error" role="alert">{error}</span> : null}
    </div>
  );
}

interface FieldProps {
  f: FieldDescriptor;
  value: unknown;
  /** sets this field in the form's latest value (so a field re-renders only when its own value
   * changes: a slider step re-renders one field, not the whole form) */
  onChange: (v: unknown) => void;
  dims: ModelDims;
  estimator: string;
}

const Field = memo(FieldView, (a: FieldProps, b: FieldProps) =>
  a.f === b.f && a.value === b.value && a.dims === b.dims && a.estimator === b.estimator);

function FieldView({ f, value, onChange, dims, estimator }: FieldProps) {
  const id = useId();
  switch (f.kind) {
    case "matrix":
      return <MatrixField f={f} value={value} onChange={onChange} dims={dims} estimator={estimator} />;
    case "vector":
      return <VectorField f={f} value={value} onChange={onChange} dims={dims} />;
    case "boolean":
      return (
        <label className="check" title={f.description}>
          <input type="checkbox" checked={Boolean(value)} onChange={(e) => onChange(e.target.checked)} /> {f.label}
        </label>
      );
    case "enum":
      return (
        <div className="numfield">
          <label htmlFor={id} title={f.description}>{f.label}</label>
          <select id={id} value={String(value ?? "")} onChange={(e) => {
            const opt = f.options?.find((o) => String(o) === e.target.value);
            onChange(opt ?? e.target.value);
          }}>
            {f.options?.map((o) => <option key={String(o)} value={String(o)}>{String(o)}</option>)}
          </select>
        </div>
      );
    case "integer":
    case "number":
      if (value === null && f.nullable) {
        return (
          <label className="check" title={f.description}>
            <input type="checkbox" checked={false} onChange={() => onChange(f.minimum ?? 1)} /> set {f.label}
          </label>
        );
      }
      return (
        <NumberInput
          label={f.label}
          value={Number(value ?? 0)}
          integer={f.kind === "integer"}
          min={f.minimum}
          max={f.maximum}
          range={f.range}
          log={f.scale === "log"}
          onChange={onChange}
        />
      );
    default:
      return (
        <div className="numfield">
          <label htmlFor={id} title={f.description}>{f.label}</label>
          <input id={id} type="text" value={String(value ?? "")} onChange={(e) => onChange(e.target.value)} />
        </div>
      );
  }
}

export function SchemaForm({ estimator, fields, value, onChange, dims, errors }: SchemaFormProps) {
  // the latest value and handler, so a field's onChange never merges into a stale value
  const latest = useRef({ value, onChange });
  latest.current = { value, onChange };
  const set = useCallback((name: string, v: unknown) => latest.current.onChange({ ...latest.current.value, [name]: v }), []);
  const basic = fields.filter((f) => !f.advanced);
  const advanced = fields.filter((f) => f.advanced);
  const render = (f: FieldDescriptor) => (
    <div key={f.name} className="form-row">
      <Field f={f} value={value[f.name]} onChange={(v) => set(f.name, v)} dims={dims} estimator={estimator} />
      {errors?.[f.name] ? <div className="field-error" role="alert">{errors[f.name]}</div> : null}
    </div>
  );
  return (
    <div className="schema-form">
      {basic.map(render)}
      {advanced.length ? (
        <details>
          <summary>Advanced settings</summary>
          {advanced.map(render)}
        </details>
      ) : null}
    </div>
  );
}
