// Simulate any model (built-in, plugin, saved or still in the editor) with the generic
// simulator: an input profile per input, duration, step, noise and seed; the simulated states,
// outputs and inputs are plotted; "Save as dataset" stores the same simulation and links the
// Tune page to it.
import { useEffect, useMemo, useRef, useState } from "react";
import { ApiError } from "../api/client";
import { errorText } from "../components/status";
import { fmt } from "../forms/logscale";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { formatHash } from "../router";
import { simulate, type ModelDesc, type Simulation } from "./modelsApi";
import {
  PROFILE_KINDS,
  defaultProfile,
  fieldOf,
  simulationBody,
  type ProfileForm,
  type ProfileKind,
  type SimulationForm,
} from "./profiles";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

const PROFILE_FIELDS: Record<ProfileKind, { key: keyof ProfileForm; label: string; hint?: string }[]> = {
  constant: [{ key: "value", label: "value" }],
  steps: [
    { key: "times", label: "times [s]", hint: "comma list" },
    { key: "values", label: "values", hint: "one per time" },
  ],
  random_walk: [
    { key: "std", label: "step std" },
    { key: "hold", label: "hold [s]" },
    { key: "start", label: "start" },
    { key: "lower", label: "lower", hint: "optional" },
    { key: "upper", label: "upper", hint: "optional" },
  ],
  chirp: [
    { key: "amplitude", label: "amplitude" },
    { key: "f0", label: "f0 [Hz]" },
    { key: "f1", label: "f1 [Hz]" },
    { key: "offset", label: "offset" },
  ],
};

function initialForm(model: ModelDesc): SimulationForm {
  const Ts = model.Ts || 0.01;
  const duration = Number((1000 * Ts).toPrecision(3));
  return {
    duration: String(duration),
    Ts: "",
    seed: "0",
    noise: "0.01",
    inputs: Object.fromEntries(model.inputs.map((u) => [u.name, defaultProfile(u.nominal, { duration, Ts })])),
  };
}

/** Keep what was typed for inputs that still exist; new inputs get a default profile. */
function reconcile(form: SimulationForm, model: ModelDesc): SimulationForm {
  const inputs: Record<string, ProfileForm> = {};
  const timing = { duration: Number(form.duration) || 10, Ts: Number(form.Ts) || model.Ts };
  for (const u of model.inputs) inputs[u.name] = form.inputs[u.name] ?? defaultProfile(u.nominal, timing);
  return { ...form, inputs };
}

function SimulationPlots({ detail }: { detail: Simulation }) {
  const p = detail.preview;
  const groups: { role: string; title: string }[] = [
    { role: "truth", title: "State" },
    { role: "output", title: "Output (measured)" },
    { role: "input", title: "Input" },
  ];
  return (
    <div className="sim-plots" data-testid="sim-plots">
      {groups.flatMap(({ role, title }) =>
        p.channels
          .filter((c) => c.role === role)
          .map((c, i) => {
            const color = COLORS[i % COLORS.length];
            const band = Boolean(c.lo && c.hi);
            return (
              <TimeSeriesPlot
                key={`${role}-${c.name}`}
                title={`${title}: ${c.name}${p.downsampled ? " (bucket mean, min–max band)" : ""}`}
                xLabel="time [s]"
                yLabel={`${c.name} [${c.unit || "–"}]`}
                series={[{ label: c.name, color, ...(role === "output" ? { width: 1 } : {}) }, ...(band ? [{ label: "max", color, helper: true }, { label: "min", color, helper: true }] : [])]}
                data={[p.t, c.y, ...(band ? [c.hi!, c.lo!] : [])]}
                bands={band ? [{ upper: 1, lower: 2, fill: "rgba(31, 119, 180, 0.18)" }] : []}
                height={170}
                testId={`sim-${role}-${c.name}`}
              />
            );
          }),
      )}
    </div>
  );
}

export interface SimulatePanelProps {
  model: ModelDesc;
  /** the declaration to simulate instead of the registered model (unsaved editor text) */
  modelText?: string;
  /** the registry has exactly this model (so the Tune page can use it) */
  registered: boolean;
}

export function SimulatePanel({ model, modelText, registered }: SimulatePanelProps) {
  const [form, setForm] = useState<SimulationForm>(() => initialForm(model));
  const [formError, setFormError] = useState<string | null>(null);
  const [serverError, setServerError] = useState<unknown>(null);
  const [busy, setBusy] = useState<"run" | "save" | null>(null);
  const [result, setResult] = useState<Simulation | null>(null);
  const [saveName, setSaveName] = useState(`${model.name.replace(/_/g, "-")}-sim`);
  const [saved, setSaved] = useState<{ name: string; model: string; registered: boolean } | null>(null);
  const [overwrite, setOverwrite] = useState(false);
  const ctl = useRef<AbortController | null>(null);

  const inputKey = model.inputs.map((u) => u.name).join(",");
  useEffect(() => {
    setForm((f) => reconcile(f, model));
  }, [inputKey]); // eslint-disable-line react-hooks/exhaustive-deps
  useEffect(() => {
    // another model: its own duration and file name
    setForm(initialForm(model));
    setResult(null);
    setSaved(null);
    setServerError(null);
    setFormError(null);
    setSaveName(`${model.name.replace(/_/g, "-")}-sim`);
  }, [model.name]); // eslint-disable-line react-hooks/exhaustive-deps

  const run = async (saveAs?: string) => {
    setFormError(null);
    setServerError(null);
    let body;
    try {
      body = simulationBody(model.name, model.inputs.map((u) => u.name), form, { modelText, saveAs, width: 800 });
      if (saveAs && overwrite) body.overwrite = true;
    } catch (e) {
      setFormError((e as Error).message);
      return;
    }
    ctl.current?.abort();
    const c = new AbortController();
    ctl.current = c;
    setBusy(saveAs ? "save" : "run");
    try {
      const out = await simulate(body, c.signal);
      if (c.signal.aborted) return;
      setResult(out);
      if (saveAs) setSaved({ name: out.saved_as ?? out.name ?? saveAs, model: model.name, registered });
    } catch (e) {
      if (!c.signal.aborted) setServerError(e);
    } finally {
      if (ctl.current === c) setBusy(null);
    }
  };

  const setInput = (u: string, patch: Partial<ProfileForm>) => setForm((f) => ({ ...f, inputs: { ...f.inputs, [u]: { ...f.inputs[u], ...patch } } }));
  const badField = formError ? fieldOf(formError) : null;
  const invalid = (field: string) => (badField === field ? "invalid" : undefined);
  const serverMsg = serverError ? errorText(serverError) : null;
  const saveConflict = serverError instanceof ApiError && serverError.status === 409;

  const summary = useMemo(() => {
    if (!result) return null;
    return `${result.samples} samples, Δt = ${fmt(result.dt ?? null)} s, ${fmt(result.duration_s ?? null)} s`;
  }, [result]);

  return (
    <section className="panel" aria-label="Simulate" data-testid="simulate-panel">
      <h2>
        Simulate {model.name} {modelText !== undefined ? <span className="muted small">(the editor's text, not saved)</span> : null}
      </h2>
      <div className="sim-form">
        <label>
          duration [s]
          <input type="text" className={`num ${invalid("duration") ?? ""}`} value={form.duration} onChange={(e) => setForm({ ...form, duration: e.target.value })} />
        </label>
        <label>
          Ts [s]
          <input type="text" className={`num ${invalid("Ts") ?? ""}`} value={form.Ts} placeholder={`model: ${fmt(model.Ts)}`} onChange={(e) => setForm({ ...form, Ts: e.target.value })} />
        </label>
        <label title="measurement noise std as a fraction of each output's rms (0 = none)">
          noise (× rms)
          <input type="text" className={`num ${invalid("noise") ?? ""}`} value={form.noise} onChange={(e) => setForm({ ...form, noise: e.target.value })} />
        </label>
        <label>
          seed
          <input type="text" className={`num ${invalid("seed") ?? ""}`} value={form.seed} onChange={(e) => setForm({ ...form, seed: e.target.value })} />
        </label>
      </div>
      {model.inputs.length === 0 ? <p className="muted small">This model has no inputs.</p> : null}
      {model.inputs.map((u) => {
        const f = form.inputs[u.name] ?? defaultProfile();
        const field = `inputs.${u.name}`;
        return (
          <fieldset key={u.name} className="profile" data-testid={`profile-${u.name}`}>
            <legend>
              input {u.name} <span className="unit">[{u.unit || "–"}]</span>
            </legend>
            <div className="profile-fields">
              <label>
                profile
                <select aria-label={`profile of ${u.name}`} value={f.kind} onChange={(e) => setInput(u.name, { kind: e.target.value as ProfileKind })}>
                  {PROFILE_KINDS.map((k) => <option key={k.kind} value={k.kind}>{k.title}</option>)}
                </select>
              </label>
              {PROFILE_FIELDS[f.kind].map(({ key, label, hint }) => (
                <label key={key}>
                  {label}
                  <input
                    type="text"
                    aria-label={`${u.name} ${label}`}
                    className={`num ${invalid(`${field}.${key}`) ?? ""}`}
                    value={f[key] as string}
                    placeholder={hint}
                    onChange={(e) => setInput(u.name, { [key]: e.target.value })}
                  />
                </label>
              ))}
            </div>
          </fieldset>
        );
      })}
      {formError ? <div className="field-error" role="alert" data-testid="sim-form-error">{formError}</div> : null}
      <div className="toolbar" style={{ marginTop: "0.5rem" }}>
        <button type="button" disabled={busy !== null} onClick={() => void run()}>
          {busy === "run" ? "Simulating…" : "Simulate"}
        </button>
        {summary ? <span className="muted small" data-testid="sim-summary">{summary}</span> : null}
      </div>
      {serverMsg && !saveConflict ? <div className="field-error" role="alert" data-testid="sim-error">{serverMsg}</div> : null}
      {result ? (
        <>
          <SimulationPlots detail={result} />
          <div className="toolbar" style={{ marginTop: "0.5rem" }}>
            <label>
              Save as dataset{" "}
              <input type="text" aria-label="dataset name" value={saveName} onChange={(e) => setSaveName(e.target.value)} placeholder="lower-case, e.g. my-sim" />
            </label>
            <label className="check">
              <input type="checkbox" checked={overwrite} onChange={(e) => setOverwrite(e.target.checked)} /> overwrite
            </label>
            <button type="button" className="secondary" disabled={!saveName || busy !== null} onClick={() => void run(saveName)}>
              {busy === "save" ? "Saving…" : "Save as dataset"}
            </button>
            {saved ? (
              <span data-testid="sim-saved">
                saved as <a href={formatHash("datasets", { name: saved.name })}>{saved.name}</a>
                {" · "}
                {saved.registered ? (
                  <a href={formatHash("tune", { dataset: saved.name, model: saved.model })}>Tune on it →</a>
                ) : (
                  <span className="muted small">save the model first to tune on it</span>
                )}
              </span>
            ) : null}
          </div>
          {saveConflict ? <div className="field-error" role="alert" data-testid="sim-error">{serverMsg} Choose another name, or tick “overwrite”.</div> : null}
        </>
      ) : null}
    </section>
  );
}
