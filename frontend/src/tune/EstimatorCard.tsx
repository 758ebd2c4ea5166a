// One estimator column of the Tune page: its type, preset, generated settings form, and the
// quick run behind it (debounced; a newer setting aborts the request in flight).
import { memo, useEffect, useMemo, useRef } from "react";
import { ApiError, api } from "../api/client";
import type { EstimatorInfo, ModelInfo, QuickRunResult } from "../api/views";
import { SchemaForm, type ConfigValue, type ModelDims } from "../forms/SchemaForm";
import { checkMatrix, describeForm } from "../forms/schema";
import { errorText } from "../components/status";
import { ExportButton } from "../export/ExportButton";
import { SaveTuning } from "./SaveTuning";
import { SlowRun } from "./SlowRun";
import { LatestRequest } from "./latest";
import { NSweep } from "./NSweep";
import { defaultConfig, presetsFor, type Preset } from "./presets";
import { presetModified, type Baseline } from "./session";

export interface Column {
  id: string;
  estimator: string;
  config: ConfigValue;
  color: string;
  /** the preset the card started from ("" none); the box says "modified" once edited */
  preset?: string;
  /** the run the metrics table's change column compares with */
  baseline?: Baseline;
  /** left out of the plots */
  hidden?: boolean;
}

export interface RunArgs {
  dataset: string;
  model: string;
  config: ConfigValue;
  width: number;
}

export const DEBOUNCE_MS = 80;

export async function quickRun(args: RunArgs, signal: AbortSignal): Promise<QuickRunResult> {
  return api.post("/api/runs", {
    body: { dataset: args.dataset, model: args.model, config: args.config, width: args.width },
    signal,
  });
}

export interface RunState {
  result?: QuickRunResult;
  previous?: QuickRunResult;
  error?: unknown;
  busy: boolean;
  elapsedMs?: number;
  /** the card's last few times per sample (the timing change's jitter rule) */
  timings?: number[];
  /** the server's reason these settings are not a quick run here: the card runs them as a job */
  jobOnly?: string;
}

/** The quick run's refusal of settings that are too slow to answer in a request. */
export function notQuickReason(error: unknown): string | null {
  if (!(error instanceof ApiError) || error.status !== 422) return null;
  const hit = error.errors.find((e) => e.field === "config.estimator");
  return hit ? hit.message.replace(/^config\.estimator:\s*/, "") : null;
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
  /** the card's new column (every callback here is stable: the card is memoised, so a run of
   * another card or a slider of this one re-renders only this card) */
  onChange: (c: Column) => void;
  onRemove: (id: string) => void;
  onRunState: (id: string, s: Partial<RunState> & { result?: QuickRunResult }) => void;
  state: RunState | undefined;
  /** pin the card's current result as its baseline */
  onPin: (id: string) => void;
  /** a slow run's progress line for the page's status bar (null when none) */
  onProgress?: (id: string, text: string | null) => void;
}

/** GET /api/estimators entries say whether POST /api/exports has a path for the estimator. */
type Exportability = { exportable?: boolean | null; export_reason?: string | null };

export function configFor(est: EstimatorInfo, model: ModelInfo, extra: Preset[] = []): ConfigValue {
  const preset = presetsFor(model.name, est.name, extra)[0];
  const base = defaultConfig(est.name, describeForm(est.schema), model);
  // a preset names only what it changes: the schema's defaults fill in the rest of the form
  return preset ? { ...base, ...preset.config } : base;
}

/** The id of the preset configFor starts from ("" when none). */
export function firstPresetId(est: EstimatorInfo, model: ModelInfo, extra: Preset[] = []): string {
  return presetsFor(model.name, est.name, extra)[0]?.id ?? "";
}

/** One card; memoised (see Props.onChange). */
export const EstimatorCard = memo(function EstimatorCard(p: Props) {
  const { column, estimators, model, dataset, width } = p;
  const info = estimators.find((e) => e.name === column.estimator);
  const fields = useMemo(() => (info ? describeForm(info.schema) : []), [info]);
  const dims: ModelDims = useMemo(
    () => ({ states: model.states, outputs: model.outputs, inputs: model.inputs }),
    [model],
  );
  const presets = presetsFor(model.name, column.estimator, p.presets);
  // the preset the column started from; "modified" once a value of it was changed
  const presetId = column.preset ?? "";
  const preset = presets.find((pr) => pr.id === presetId);
  const modified = presetId === "__default" ? false : presetModified(preset?.config, column.config);

  const onRunState = useRef(p.onRunState);
  onRunState.current = p.onRunState;
  const lr = useRef<LatestRequest<RunArgs, QuickRunResult> | null>(null);
  if (lr.current === null) {
    lr.current = new LatestRequest<RunArgs, QuickRunResult>(
      quickRun,
      {
        onStart: () => onRunState.current(column.id, { busy: true }),
        onResult: (result, _a, ms) => onRunState.current(column.id, { result, busy: false, error: undefined, elapsedMs: ms, jobOnly: undefined }),
        onError: (error) => {
          const reason = notQuickReason(error);
          // too slow to answer in a request: the card offers the job path with the reason
          if (reason) onRunState.current(column.id, { busy: false, error: undefined, jobOnly: reason, result: undefined });
          else onRunState.current(column.id, { error, busy: false });
        },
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
    return checkMatrix(column.config[f.name], n, f.name, f.definite === "positive") !== null;
  });
  const configKey = JSON.stringify(column.config);
  // every card tries the quick run: the server's rule (declared cost × samples) decides, and a
  // refusal turns the card to the job path with the reason
  useEffect(() => {
    if (!info || !dataset || width <= 0 || invalid) return;
    lr.current?.request({ dataset, model: model.name, config: column.config, width });
  }, [configKey, dataset, model.name, width, info?.name, invalid]); // eslint-disable-line react-hooks/exhaustive-deps

  // errors of fields the form shows go next to them; every other error shows on the card
  const formFields = new Set(fields.map((f) => f.name));
  const fieldErrors: Record<string, string> = {};
  let unplaced = Boolean(p.state?.error);
  if (p.state?.error instanceof ApiError) {
    unplaced = !p.state.error.errors.length;
    for (const e of p.state.error.errors) {
      const f = e.field.replace(/^config\./, "").split(".")[0];
      if (f && formFields.has(f)) fieldErrors[f] = e.message;
      else unplaced = true;
    }
  }
  const jobOnly = p.state?.jobOnly;
  const result = p.state?.result;
  const hasN = typeof column.config.N === "number";

  return (
    <section className="panel est-card" style={{ ["--swatch" as string]: column.color }} aria-label={`Estimator ${p.index + 1}`} data-card-id={column.id}>
      <header>
        {/* a run in flight rings the badge: nothing in the sidebar moves (a line inserted here
            shifted every card below it and repainted the whole sidebar, twice per slider step) */}
        <span className={`badge${p.state?.busy ? " badge-busy" : ""}`} style={{ background: column.color, color: "#fff" }} aria-hidden="true">
          {p.index + 1}
        </span>
        {p.state?.busy ? (
          <span className="visually-hidden" role="status" data-testid={`card-busy-${p.index + 1}`}>
            running {column.estimator.toUpperCase()}…
          </span>
        ) : null}
        <h3>
          <label>
            <span className="visually-hidden">Estimator type</span>
            <select
              value={column.estimator}
              aria-label={`Estimator ${p.index + 1} type`}
              onChange={(e) => {
                const est = estimators.find((x) => x.name === e.target.value);
                // another type starts afresh: its first preset, no baseline
                if (est) p.onChange({ ...column, estimator: est.name, config: configFor(est, model, p.presets), preset: firstPresetId(est, model, p.presets), baseline: undefined });
              }}
            >
              {estimators.map((e) => (
                <option key={e.name} value={e.name}>
                  {e.name.toUpperCase()}
                  {e.quick ? "" : " (quick if small, else a job)"}
                </option>
              ))}
            </select>
          </label>
        </h3>
        {p.canRemove ? (
          <button type="button" className="link small" onClick={() => p.onRemove(column.id)} aria-label={`Remove estimator ${p.index + 1}`}>
            Remove
          </button>
        ) : null}
      </header>
      {info?.doc ? <p className="quick-note">{info.doc.split("\n")[0]}</p> : null}
      {/* presets have long names (estimator — job (thesis sections)): the picker spans the card,
          the options wrap in their own line below it, and the box's tooltip names it in full */}
      <div className="numfield preset-field">
        <label htmlFor={`${column.id}-preset`}>Preset</label>
        <select
          id={`${column.id}-preset`}
          value={presetId}
          data-modified={modified ? "true" : "false"}
          title={`${preset?.title ?? (presetId === "__default" ? "neutral defaults" : "no preset")}${modified ? " — values of this preset were changed" : ""}`}
          onChange={(e) => {
            const id = e.target.value;
            if (id === "__default" && info) {
              p.onChange({ ...column, preset: id, config: defaultConfig(info.name, fields, model) });
            }
            const pr = presets.find((x) => x.id === id);
            if (pr && info) p.onChange({ ...column, preset: id, config: { ...defaultConfig(info.name, fields, model), ...pr.config } });
            if (!id) p.onChange({ ...column, preset: "" });
          }}
        >
          <option value="">choose a preset…</option>
          {presets.map((pr) => (
            <option key={pr.id} value={pr.id} title={pr.source}>
              {pr.title}
              {pr.id === presetId && modified ? " (modified)" : ""}
            </option>
          ))}
          <option value="__default">neutral defaults (from the model's nominal scales)</option>
        </select>
      </div>
      {preset ? <p className="small muted preset-name" data-testid={`preset-name-${p.index + 1}`}>{preset.title}</p> : null}
      {modified ? <p className="small muted" data-testid={`preset-modified-${p.index + 1}`}>modified from the preset</p> : null}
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
          <button type="button" className="secondary small" disabled={!result || p.state?.busy}
            onClick={() => p.onPin(column.id)} data-testid={`pin-${p.index + 1}`}
            title="Measure the metrics table's changes against this run">
            {column.baseline?.pinned ? "Re-pin baseline" : "Pin as baseline"}
          </button>
          {hasN && result && !jobOnly ? (
            <NSweep dataset={dataset} model={model.name} config={column.config} index={p.index} />
          ) : null}
        </div>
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
                metrics: !p.state?.busy && p.state?.result && !invalid ? p.state.result.metrics : null,
              },
            })}
          />
        </div>
      ) : null}
      {info && jobOnly ? <p className="quick-note" data-testid={`job-reason-${p.index + 1}`}>{jobOnly}</p> : null}
      {info && jobOnly ? (
        <SlowRun
          model={model.name}
          dataset={dataset}
          estimator={info.name}
          config={column.config}
          width={width}
          variables={model.states.map((v) => v.name)}
          onResult={(r) => p.onRunState(column.id, { result: r, busy: false, error: undefined })}
          onProgress={(text) => p.onProgress?.(column.id, text)}
        />
      ) : null}
      {p.state?.error && unplaced ? (
        <div className="field-error" role="alert" data-testid={`card-error-${p.index + 1}`}>
          {errorText(p.state.error)}
        </div>
      ) : null}
    </section>
  );
});
