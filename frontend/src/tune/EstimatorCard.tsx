// One estimator column of the Tune page: its type, preset, generated settings form, and the
// quick run behind it (debounced; a newer setting aborts the request in flight).
import { useEffect, useMemo, useRef, useState } from "react";
import { ApiError, api } from "../api/client";
import type { EstimatorInfo, ModelInfo, QuickRunResult } from "../api/views";
import { SchemaForm, type ConfigValue, type ModelDims } from "../forms/SchemaForm";
import { STRICT_MATRICES, checkMatrix, describeForm } from "../forms/schema";
import { errorText } from "../components/status";
import { ExportButton } from "../export/ExportButton";
import { SaveTuning } from "./SaveTuning";
import { SlowRun } from "./SlowRun";
import { LatestRequest } from "./latest";
import { defaultConfig, presetsFor, type Preset } from "./presets";

export interface Column {
  id: string;
  estimator: string;
  config: ConfigValue;
  color: string;
}

export interface RunArgs {
  dataset: string;
  model: string;
  config: ConfigValue;
  width: number;
}

export const DEBOUNCE_MS = 80;

export async function quickRun(args: RunArgs, signal: AbortSignal): Promise<QuickRunResult> {
  const res = await api.post("/api/runs", {
    body: { dataset: args.dataset, model: args.model, config: args.config, width: args.width },
    signal,
  });
  return res as unknown as QuickRunResult;
}

export interface RunState {
  result?: QuickRunResult;
  previous?: QuickRunResult;
  error?: unknown;
  busy: boolean;
  elapsedMs?: number;
}

interface Props {
  column: Column;
  index: number;
  estimators: EstimatorInfo[];
  model: ModelInfo;
  dataset: string;
  width: number;
  presets: Preset[];
  /** the last result of this column (saved with a tuning) */
  onSaved: () => void;
  canRemove: boolean;
  onChange: (c: Column) => void;
  onRemove: () => void;
  onRunState: (id: string, s: Partial<RunState> & { result?: QuickRunResult }) => void;
  state: RunState | undefined;
}

/** GET /api/estimators entries say whether POST /api/exports has a path for the estimator. */
type Exportability = { exportable?: boolean | null; export_reason?: string | null };

export function configFor(est: EstimatorInfo, model: ModelInfo, extra: Preset[] = []): ConfigValue {
  const preset = presetsFor(model.name, est.name, extra)[0];
  const base = defaultConfig(est.name, describeForm(est.schema), model);
  // a preset names only what it changes: the schema's defaults fill in the rest of the form
  return preset ? { ...base, ...preset.config } : base;
}

export function EstimatorCard(p: Props) {
  const { column, estimators, model, dataset, width } = p;
  const info = estimators.find((e) => e.name === column.estimator);
  const fields = useMemo(() => (info ? describeForm(info.schema) : []), [info]);
  const dims: ModelDims = useMemo(
    () => ({ states: model.states, outputs: model.outputs, inputs: model.inputs }),
    [model],
  );
  const presets = presetsFor(model.name, column.estimator, p.presets);
  // show which preset the column started from (its values all still in the settings)
  const [presetId, setPresetId] = useState(
    () => presets.find((pr) => Object.entries(pr.config).every(([k, v]) => JSON.stringify(column.config[k]) === JSON.stringify(v)))?.id ?? "",
  );

  const onRunState = useRef(p.onRunState);
  onRunState.current = p.onRunState;
  const lr = useRef<LatestRequest<RunArgs, QuickRunResult> | null>(null);
  if (lr.current === null) {
    lr.current = new LatestRequest<RunArgs, QuickRunResult>(
      quickRun,
      {
        onStart: () => onRunState.current(column.id, { busy: true }),
        onResult: (result, _a, ms) => onRunState.current(column.id, { result, busy: false, error: undefined, elapsedMs: ms }),
        onError: (error) => onRunState.current(column.id, { error, busy: false }),
      },
      DEBOUNCE_MS,
    );
  }
  useEffect(() => () => lr.current?.cancel(), []);

  // settings the browser can already tell are invalid are not sent (the form shows why)
  const invalid = fields.some((f) => {
    if (f.kind !== "matrix" || column.config[f.name] === null || column.config[f.name] === undefined) return false;
    if (typeof column.config[f.name] === "number") return false;
    const n = f.dim === "states" ? model.states.length : f.dim === "outputs" ? model.outputs.length : f.dim === "inputs" ? model.inputs.length : undefined;
    return checkMatrix(column.config[f.name], n, f.name, STRICT_MATRICES.has(f.name)) !== null;
  });
  const configKey = JSON.stringify(column.config);
  useEffect(() => {
    if (!info?.quick || !dataset || width <= 0 || invalid) return;
    lr.current?.request({ dataset, model: model.name, config: column.config, width });
  }, [configKey, dataset, model.name, width, info?.quick, invalid]); // eslint-disable-line react-hooks/exhaustive-deps

  const fieldErrors: Record<string, string> = {};
  if (p.state?.error instanceof ApiError) {
    for (const e of p.state.error.errors) {
      const f = e.field.replace(/^config\./, "").split(".")[0];
      if (f) fieldErrors[f] = e.message;
    }
  }

  return (
    <section className="panel est-card" style={{ ["--swatch" as string]: column.color }} aria-label={`Estimator ${p.index + 1}`}>
      <header>
        <span className="badge" style={{ background: column.color, color: "#fff" }} aria-hidden="true">
          {p.index + 1}
        </span>
        <h3>
          <label>
            <span className="visually-hidden">Estimator type</span>
            <select
              value={column.estimator}
              aria-label={`Estimator ${p.index + 1} type`}
              onChange={(e) => {
                const est = estimators.find((x) => x.name === e.target.value);
                if (est) p.onChange({ ...column, estimator: est.name, config: configFor(est, model, p.presets) });
              }}
            >
              {estimators.map((e) => (
                <option key={e.name} value={e.name}>
                  {e.name.toUpperCase()}
                  {e.quick ? "" : " (job)"}
                </option>
              ))}
            </select>
          </label>
        </h3>
        {p.canRemove ? (
          <button type="button" className="link small" onClick={p.onRemove} aria-label={`Remove estimator ${p.index + 1}`}>
            Remove
          </button>
        ) : null}
      </header>
      {info?.doc ? <p className="quick-note">{info.doc.split("\n")[0]}</p> : null}
      <div className="numfield">
        <label htmlFor={`${column.id}-preset`}>Preset</label>
        <select
          id={`${column.id}-preset`}
          value={presetId}
          onChange={(e) => {
            setPresetId(e.target.value);
            if (e.target.value === "__default" && info) {
              p.onChange({ ...column, config: defaultConfig(info.name, fields, model) });
            }
            const pr = presets.find((x) => x.id === e.target.value);
            if (pr && info) p.onChange({ ...column, config: { ...defaultConfig(info.name, fields, model), ...pr.config } });
          }}
        >
          <option value="">choose a preset…</option>
          {presets.map((pr) => (
            <option key={pr.id} value={pr.id} title={pr.source}>
              {pr.title}
            </option>
          ))}
          <option value="__default">neutral defaults (from the model's nominal scales)</option>
        </select>
      </div>
      {!info ? (
        <p className="field-error">Unknown estimator {column.estimator}.</p>
      ) : (
        <SchemaForm
          estimator={column.estimator}
          fields={fields}
          value={column.config}
          dims={dims}
          errors={fieldErrors}
          onChange={(config) => p.onChange({ ...column, config })}
        />
      )}
      {info ? (
        <SaveTuning model={model.name} dataset={dataset} config={column.config} metrics={p.state?.result?.metrics} onSaved={p.onSaved} />
      ) : null}
      {info ? (
        <div className="toolbar">
          <ExportButton
            testId={`export-c-${p.index + 1}`}
            disabledReason={(info as Exportability).exportable === false ? ((info as Exportability).export_reason ?? "no export path") : null}
            body={() => ({
              tuning: {
                model: model.name,
                dataset: dataset || null,
                config: column.config as Record<string, unknown>,
                // the last finished run's metrics go into the manifest (none while a newer run is in flight)
                metrics: !p.state?.busy && p.state?.result && !invalid ? (p.state.result.metrics as unknown as Record<string, unknown>) : null,
              },
            })}
          />
        </div>
      ) : null}
      {info && !info.quick ? (
        <SlowRun
          model={model.name}
          dataset={dataset}
          estimator={info.name}
          config={column.config}
          width={width}
          variables={model.states.map((v) => v.name)}
          onResult={(result) => p.onRunState(column.id, { result, busy: false, error: undefined })}
        />
      ) : null}
      {p.state?.error && !(p.state.error instanceof ApiError && Object.keys(fieldErrors).length) ? (
        <div className="field-error" role="alert">
          {errorText(p.state.error)}
        </div>
      ) : null}
    </section>
  );
}
