// Models: every registered model (built-in, plugin, user) with its states, inputs, outputs and
// parameters; an editor for a model file (YAML/JSON) that is validated as you type (the server
// parses it: POST /api/models/validate), Save / Delete for user models, and a simulation of the
// model shown (registered or still in the editor) that can be saved as a dataset to tune on.
import { useEffect, useMemo, useRef, useState } from "react";
import { ApiError } from "../api/client";
import { DataTable } from "../components/DataTable";
import { Empty, ErrorBox, Loading, errorText } from "../components/status";
import { fmt } from "../forms/logscale";
import { CodeEditor, type CodeEditorHandle } from "../models/CodeEditor";
import { MASS_SPRING } from "../models/example";
import { deleteModel, listModels, saveModel, validateModel, type ModelDesc, type Validation } from "../models/modelsApi";
import { SimulatePanel } from "../models/SimulatePanel";
import "../models/models.css";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

const VALIDATE_DELAY_MS = 300;
const DRAFT_KEY = "estune.modelDraft";

function readDraft(): string {
  try {
    return globalThis.sessionStorage?.getItem(DRAFT_KEY) ?? "";
  } catch {
    return "";
  }
}

function writeDraft(text: string): void {
  try {
    if (text) globalThis.sessionStorage?.setItem(DRAFT_KEY, text);
    else globalThis.sessionStorage?.removeItem(DRAFT_KEY);
  } catch {
    /* storage unavailable: the draft lives as long as the page */
  }
}

function bound(v: number | null | undefined): string {
  return v === null || v === undefined ? "—" : fmt(v);
}

/** "kg", "nominal capacity [Ah]", "kg · mass of the cart" (a description that only repeats the unit is dropped). */
function unitAndDescription(unit?: string, description?: string): string {
  const d = description && description !== `[${unit}]` ? description : "";
  return [unit, d].filter(Boolean).join(" · ") || "–";
}

/** States, inputs, outputs and parameters of a model, with their units. */
export function ModelSummary({ model, testId }: { model: ModelDesc; testId: string }) {
  const params = Object.entries((model.params ?? {}) as Record<string, unknown>);
  const schemaProps = ((model.params_schema as { properties?: Record<string, { description?: string; unit?: string }> } | null)?.properties ?? {});
  const groups: { title: string; vars: ModelDesc["states"] }[] = [
    { title: "States", vars: model.states },
    { title: "Inputs", vars: model.inputs },
    { title: "Outputs", vars: model.outputs },
  ];
  return (
    <div data-testid={testId}>
      <p>
        <strong>{model.title || model.name}</strong>{" "}
        <span className="muted small">
          {model.continuous ? "continuous" : "discrete"}, Ts = {fmt(model.Ts)} s{model.continuous ? `, ${model.substeps} RK4 sub-steps` : ""}
        </span>
      </p>
      {model.description ? <p className="small">{model.description}</p> : null}
      {groups.map(({ title, vars }) => (
        <div key={title}>
          <h3>
            {title} <span className="muted small">({vars.length})</span>
          </h3>
          {vars.length ? (
            <DataTable testId={`${testId}-${title.toLowerCase()}`} className="vars" columns={["name", "unit", "lower", "upper", "nominal", "description"]}>
              {vars.map((v) => (
                <tr key={v.name}>
                  <td><code>{v.name}</code></td>
                  <td>{v.unit || "–"}</td>
                  <td className="num-cell">{bound(v.lower)}</td>
                  <td className="num-cell">{bound(v.upper)}</td>
                  <td className="num-cell">{bound(v.nominal)}</td>
                  <td className="small">{v.description}</td>
                </tr>
              ))}
            </DataTable>
          ) : (
            <p className="muted small">none</p>
          )}
        </div>
      ))}
      <h3>
        Parameters <span className="muted small">({params.length})</span>
      </h3>
      {params.length ? (
        <DataTable testId={`${testId}-params`} className="vars" columns={["name", "value", "unit / description"]}>
          {params.map(([k, v]) => (
            <tr key={k}>
              <td><code>{k}</code></td>
              <td style={{ whiteSpace: "normal", overflowWrap: "anywhere" }}>{Array.isArray(v) ? v.map((x) => (typeof x === "number" ? fmt(x) : String(x))).join(", ") : typeof v === "number" ? fmt(v) : typeof v === "object" ? JSON.stringify(v) : String(v)}</td>
              <td className="small">{unitAndDescription(schemaProps[k]?.unit, schemaProps[k]?.description)}</td>
            </tr>
          ))}
        </DataTable>
      ) : (
        <p className="muted small">none</p>
      )}
    </div>
  );
}

interface ValidationState {
  pending: boolean;
  result: Validation | null;
  /** the request itself failed (server unreachable, 5xx, endpoint missing) */
  error: unknown;
  /** the text the result is for */
  text: string;
}

/** Validate the text as it is typed: debounced, the previous request aborted. */
function useValidation(text: string): ValidationState {
  const [state, setState] = useState<ValidationState>({ pending: false, result: null, error: null, text: "" });
  useEffect(() => {
    if (!text.trim()) {
      setState({ pending: false, result: null, error: null, text });
      return;
    }
    setState((s) => ({ ...s, pending: true }));
    const ctl = new AbortController();
    const timer = setTimeout(() => {
      validateModel(text, ctl.signal).then(
        (result) => !ctl.signal.aborted && setState({ pending: false, result, error: null, text }),
        (error: unknown) => !ctl.signal.aborted && setState({ pending: false, result: null, error, text }),
      );
    }, VALIDATE_DELAY_MS);
    return () => {
      clearTimeout(timer);
      ctl.abort();
    };
  }, [text]);
  return state;
}

interface EditorProps {
  text: string;
  setText: (t: string) => void;
  /** the user model this text was loaded from (null for a new one) */
  origin: ModelDesc | null;
  onSaved: (m: ModelDesc) => void;
  onDeleted: () => void;
  validation: ValidationState;
}

function EditorPanel({ text, setText, origin, onSaved, onDeleted, validation }: EditorProps) {
  const editor = useRef<CodeEditorHandle>(null);
  const [overwrite, setOverwrite] = useState(Boolean(origin));
  const [saving, setSaving] = useState(false);
  const [saveError, setSaveError] = useState<unknown>(null);
  const [savedMsg, setSavedMsg] = useState<string | null>(null);
  const [confirm, setConfirm] = useState(false);
  const [deleteError, setDeleteError] = useState<unknown>(null);
  useEffect(() => {
    setOverwrite(Boolean(origin));
    setSaveError(null);
    setConfirm(false);
    setDeleteError(null);
  }, [origin?.name]); // eslint-disable-line react-hooks/exhaustive-deps
  useEffect(() => setSavedMsg(null), [text]);

  const result = validation.result;
  const errors = result && !result.ok ? result.errors : [];
  const errorLines = useMemo(() => new Set(errors.map((e) => e.line).filter((l): l is number => typeof l === "number")), [errors]);
  const current = validation.text === text;
  const dirty = !origin || origin.text !== text;

  const save = async () => {
    setSaving(true);
    setSaveError(null);
    setSavedMsg(null);
    try {
      const m = await saveModel(text, overwrite);
      setSavedMsg(`saved as ${m.name}`);
      onSaved(m);
    } catch (e) {
      setSaveError(e);
    } finally {
      setSaving(false);
    }
  };

  const saveApi = saveError instanceof ApiError ? saveError : null;
  const saveLines = saveApi ? saveApi.errors : [];

  return (
    <section className="panel" aria-label="Model file" data-testid="model-editor">
      <div className="toolbar">
        <h2 style={{ margin: 0, flex: 1 }}>
          {origin ? <>Model file of {origin.name}</> : "New model file"} {dirty && text.trim() ? <span className="badge">unsaved</span> : null}
        </h2>
        <button type="button" className="secondary small" onClick={() => setText(MASS_SPRING)}>
          New from example
        </button>
      </div>
      <p className="muted small" id="model-editor-help">
        YAML or JSON: <code>name</code>, <code>states</code>, <code>inputs</code>, <code>outputs</code> (name, unit, optional lower/upper/nominal/description),{" "}
        <code>params</code> (value, unit), <code>rhs</code> (continuous) or <code>step</code> (discrete) and <code>output</code> as expressions
        over those names (+ − * / ^, sin, cos, exp, log, sqrt, tanh, atan2, min, max, …). Checked by the server as you type.
      </p>
      <CodeEditor
        ref={editor}
        id="model-text"
        label="model file"
        value={text}
        onChange={setText}
        errorLines={current ? errorLines : new Set()}
        placeholder={"name: my_model\ntitle: …\nstates:\n  - {name: x, unit: m}\n…\n\n(or press “New from example”)"}
        describedBy="model-editor-help model-validation"
      />
      <div id="model-validation" className={`validation ${result?.ok && current ? "ok" : ""}`} aria-live="polite" data-testid="model-validation">
        {!text.trim() ? (
          <span className="muted">Paste or write a model file, or start from the example.</span>
        ) : validation.pending || !current ? (
          <span className="muted">checking…</span>
        ) : validation.error ? (
          <span className="field-error" role="alert">Cannot check the model: {errorText(validation.error)}</span>
        ) : result?.ok ? (
          <span data-testid="model-valid">✓ valid: {result.model?.name} — {result.model?.states.length} states, {result.model?.inputs.length} inputs, {result.model?.outputs.length} outputs</span>
        ) : result ? (
          <>
            <span className="field-error">{errors.length === 1 ? "1 error" : `${errors.length} errors`}:</span>
            <ul className="model-errors" data-testid="model-errors">
              {errors.map((e, i) => (
                <li key={i} data-line={e.line ?? undefined}>
                  {e.line ? (
                    <button type="button" className="link" onClick={() => editor.current?.goToLine(e.line!)} title="go to the line">
                      line {e.line}
                    </button>
                  ) : null}
                  {e.line ? " · " : null}
                  {e.field ? <code>{e.field}</code> : null}
                  {e.field ? ": " : null}
                  {e.message}
                </li>
              ))}
            </ul>
          </>
        ) : null}
      </div>
      <div className="toolbar">
        <button type="button" disabled={!text.trim() || saving || !(result?.ok && current)} onClick={() => void save()} title={result?.ok ? "store the model (it survives a restart)" : "fix the errors first"}>
          {saving ? "Saving…" : "Save"}
        </button>
        <label className="check">
          <input type="checkbox" checked={overwrite} onChange={(e) => setOverwrite(e.target.checked)} /> overwrite a user model of that name
        </label>
        {savedMsg ? <span className="better small" data-testid="model-saved">{savedMsg}</span> : null}
        {origin ? (
          confirm ? (
            <>
              <span>Delete {origin.name} for good?</span>
              <button
                type="button"
                className="danger"
                onClick={async () => {
                  try {
                    await deleteModel(origin.name);
                    onDeleted();
                  } catch (e) {
                    setDeleteError(e);
                  }
                }}
              >
                Delete
              </button>
              <button type="button" className="secondary" onClick={() => setConfirm(false)}>Keep</button>
            </>
          ) : (
            <button type="button" className="danger" onClick={() => setConfirm(true)}>Delete…</button>
          )
        ) : null}
      </div>
      {saveError ? (
        <div className="field-error" role="alert" data-testid="model-save-error">
          {saveApi?.status === 409 ? `${saveApi.detail} — tick “overwrite” to replace a user model, or change its name.` : errorText(saveError)}
          {saveLines.length > 1 ? (
            <ul className="model-errors">
              {saveLines.map((e, i) => <li key={i}>{e.field}: {e.message}</li>)}
            </ul>
          ) : null}
        </div>
      ) : null}
      {deleteError ? <div className="field-error" role="alert">{errorText(deleteError)}</div> : null}
    </section>
  );
}

export default function ModelsPage() {
  const [q, setQ] = useQueryState("models");
  const selected = q.get("name");
  const models = useAsync((signal) => listModels(signal), []);
  const model = models.data?.find((m) => m.name === selected);
  const isUser = model?.source === "user";
  // the editor's text; it is replaced when a user model is opened
  const [text, setTextState] = useState(() => (selected ? "" : readDraft()));
  const [origin, setOrigin] = useState<string | null>(null);
  const setText = (t: string) => {
    setTextState(t);
    if (!origin) writeDraft(t); // a new model's text survives leaving the page (this tab)
  };
  const newDraft = (t: string) => {
    setTextState(t);
    writeDraft(t);
  };
  useEffect(() => {
    if (model && isUser && origin !== model.name) {
      setTextState(model.text ?? "");
      setOrigin(model.name);
    }
    if (!selected && origin) setOrigin(null);
  }, [model?.name, isUser, selected]); // eslint-disable-line react-hooks/exhaustive-deps
  const originModel = origin ? models.data?.find((m) => m.name === origin && m.source === "user") ?? null : null;
  // (a model just saved is edited on while the list reloads with it)
  const editing = !selected || isUser || (selected === origin && !model);
  const validation = useValidation(editing ? text : "");

  // what the Simulate panel runs: the registered model shown, or the editor's valid text
  const editorModel = validation.result?.ok && validation.text === text ? validation.result.model : null;
  const unchanged = Boolean(originModel && originModel.text === text && editorModel?.name === originModel.name);

  return (
    <div className="models-page">
      <div className="models-side">
        <section className="panel" aria-label="Models">
          <div className="toolbar">
            <h2 style={{ margin: 0, flex: 1 }}>Models</h2>
            <button type="button" className="secondary small" onClick={() => { setQ({ name: null }); setOrigin(null); newDraft(""); }}>
              New model
            </button>
          </div>
          {models.loading && !models.data ? <Loading what="models" /> : null}
          {models.error ? <ErrorBox error={models.error} retry={models.reload} /> : null}
          {models.data ? (
            <DataTable testId="model-list" className="vars" columns={["name", "source", "title"]}>
              {models.data.map((m) => (
                <tr key={m.name} aria-selected={m.name === selected}>
                  <td>
                    <a href={`#/models?name=${encodeURIComponent(m.name)}`} onClick={(e) => { e.preventDefault(); setQ({ name: m.name }); }}>
                      {m.name}
                    </a>
                  </td>
                  <td><span className="badge">{m.source ?? "builtin"}</span></td>
                  <td className="small">{m.title}</td>
                </tr>
              ))}
            </DataTable>
          ) : null}
          <p className="muted small">
            Built-in models are part of estune; plugins come from Python packages or <code>ESTUNE_MODEL_PATH</code>; user models are model files saved here (or with{" "}
            <code>estune models add FILE</code>).
          </p>
        </section>
        {selected && models.data && !model ? <ErrorBox error={`model '${selected}' is not registered`} /> : null}
        {editing ? (
          editorModel ? (
            <section className="panel" aria-label="Parsed model">
              <h2>{unchanged ? "Saved model" : "Parsed model (from the editor)"}</h2>
              <ModelSummary model={editorModel} testId="editor-summary" />
            </section>
          ) : null
        ) : model ? (
          <section className="panel" aria-label={`Model ${model.name}`}>
            <h2>
              {model.name} <span className="badge">{model.source ?? "builtin"}</span>
            </h2>
            <ModelSummary model={model} testId="model-summary" />
          </section>
        ) : null}
      </div>
      <div className="models-main">
        {editing ? (
          <EditorPanel
            text={text}
            setText={setText}
            origin={originModel}
            validation={validation}
            onSaved={(m) => {
              setOrigin(m.name);
              models.reload();
              setQ({ name: m.name });
            }}
            onDeleted={() => {
              setOrigin(null);
              models.reload();
              setQ({ name: null });
            }}
          />
        ) : model ? (
          <section className="panel">
            <p className="muted small">
              {model.name} is a {model.source === "plugin" ? "plugin" : "built-in"} model written in Python; it cannot be edited here.{" "}
              <button type="button" className="link" onClick={() => { setQ({ name: null }); setOrigin(null); newDraft(MASS_SPRING); }}>
                Write your own model file
              </button>
            </p>
          </section>
        ) : null}
        {editing ? (
          editorModel ? (
            <SimulatePanel model={editorModel} modelText={unchanged ? undefined : text} registered={unchanged} />
          ) : text.trim() ? (
            <Empty title="Simulate">Fix the model file's errors to simulate it.</Empty>
          ) : null
        ) : model ? (
          <SimulatePanel model={model} registered />
        ) : null}
      </div>
    </div>
  );
}
