// Datasets: every bundled and imported dataset with its provenance and licence, a preview plot,
// delete (imported ones), and an upload with a column-mapping step whose validation errors are
// shown beside the offending column. Model first (optional): the roles are guessed from the
// model's channel names and a parameters panel carries edited model parameters with the data.
import { useMemo, useState } from "react";
import { ApiError, api } from "../api/client";
import type { DatasetDetail } from "../api/views";
import { Empty, ErrorBox, Loading, errorText } from "../components/status";
import {
  buildMapping,
  columnOfError,
  guessRoles,
  numbers,
  parseCsvPreview,
  type ColumnSetting,
  type CsvPreview,
  type Role,
} from "../datasets/csv";
import {
  editedParams,
  guessRolesFromModel,
  missingChannels,
  modelKeys,
  paramFields,
  paramOfError,
  type ParamField,
} from "../datasets/modelMapping";
import { fmt } from "../forms/logscale";
import { listModels, type ModelDesc } from "../models/modelsApi";
import "../models/models.css";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { formatHash, useQueryState } from "../router";
import { useAsync } from "../useAsync";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
const ROLES: Role[] = ["time", "input", "output", "truth", "output+truth", "ignore"];

function Preview({ detail }: { detail: DatasetDetail }) {
  const p = detail.preview;
  const groups: { role: string; title: string }[] = [
    { role: "input", title: "Inputs" },
    { role: "output", title: "Measured outputs" },
    { role: "truth", title: "Ground truth" },
  ];
  return (
    <div className="plots">
      {groups.map(({ role, title }) => {
        const chans = p.channels.filter((c) => c.role === role);
        if (!chans.length) return null;
        // one plot per channel: channels of a role rarely share a unit
        return chans.map((c, i) => (
          <TimeSeriesPlot
            key={`${role}-${c.name}`}
            title={`${title}: ${c.name}${p.downsampled ? " (bucket mean, min–max band)" : ""}`}
            xLabel="time [s]"
            yLabel={`${c.name} [${c.unit || "–"}]`}
            series={[
              { label: c.name, color: COLORS[i % COLORS.length] },
              ...(c.lo && c.hi ? [{ label: "max", color: COLORS[i % COLORS.length], helper: true }, { label: "min", color: COLORS[i % COLORS.length], helper: true }] : []),
            ]}
            data={[p.t, c.y, ...(c.lo && c.hi ? [c.hi, c.lo] : [])]}
            bands={c.lo && c.hi ? [{ upper: 1, lower: 2, fill: "rgba(31, 119, 180, 0.18)" }] : []}
            height={160}
            testId={`preview-${role}-${c.name}`}
          />
        ));
      })}
    </div>
  );
}

function Provenance({ value }: { value: Record<string, unknown> | undefined }) {
  const entries = Object.entries(value ?? {}).filter(([, v]) => v !== null && v !== undefined && v !== "");
  if (!entries.length) return <p className="muted">No provenance recorded.</p>;
  return (
    <dl className="provenance">
      {entries.map(([k, v]) => (
        <div key={k}>
          <dt>{k}</dt>
          <dd>{typeof v === "object" ? <code>{JSON.stringify(v)}</code> : String(v)}</dd>
        </div>
      ))}
    </dl>
  );
}

/** The model a dataset names: its provenance, else the one model whose parameters it carries. */
function carriedModel(ds: DatasetDetail): string | undefined {
  const named = ds.provenance?.model;
  if (typeof named === "string") return named;
  const carried = Object.keys(ds.model_params ?? {});
  return carried.length === 1 ? carried[0] : undefined;
}

function DatasetDetailPanel({ name, onDeleted }: { name: string; onDeleted: () => void }) {
  const d = useAsync((signal) => api.get("/api/datasets/{name}", { path: { name }, query: { width: 800 }, signal }), [name]);
  const [confirm, setConfirm] = useState(false);
  const [error, setError] = useState<unknown>(null);
  if (d.loading) return <Loading what={`dataset ${name}`} />;
  if (d.error) return <ErrorBox error={d.error} retry={d.reload} />;
  const ds = d.data!;
  const licence = ds.licence ?? (ds.provenance?.licence as string | undefined);
  return (
    <section className="panel" aria-label={`Dataset ${name}`} data-testid="dataset-detail">
      <div className="toolbar">
        <h2>{ds.name}</h2>
        <span className="badge">{ds.source}</span>
        <a href={formatHash("tune", { dataset: ds.name, model: carriedModel(ds) })}>tune on it</a>
        {ds.source === "imported" ? (
          confirm ? (
            <>
              <span>Delete {ds.name} for good?</span>
              <button
                type="button"
                className="danger"
                onClick={async () => {
                  try {
                    await api.del("/api/datasets/{name}", { path: { name } });
                    onDeleted();
                  } catch (e) {
                    setError(e);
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
        ) : (
          <span className="muted small">bundled datasets are part of the repository and cannot be deleted</span>
        )}
      </div>
      {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
      <p>
        {ds.samples} samples, Δt = {fmt(ds.dt ?? null)} s, {fmt(ds.duration_s ?? null)} s long;{" "}
        <strong>licence:</strong> {licence ?? "not recorded"}
        {ds.checksum ? <span className="muted small"> · checksum {String(ds.checksum).slice(0, 12)}…</span> : null}
      </p>
      {ds.description ? <p>{ds.description}</p> : null}
      <h3>Provenance</h3>
      <Provenance value={ds.provenance} />
      {ds.model_params && Object.keys(ds.model_params).length ? (
        <>
          <h3>Model parameters carried by this dataset</h3>
          <dl className="provenance" data-testid="dataset-model-params">
            {Object.entries(ds.model_params).map(([m, v]) => (
              <div key={m}>
                <dt>{m}</dt>
                <dd><code>{JSON.stringify(v)}</code></dd>
              </div>
            ))}
          </dl>
        </>
      ) : null}
      <h3>Preview</h3>
      <Preview detail={ds} />
    </section>
  );
}

/** The model's parameters as a form; changed fields are highlighted and only they are carried. */
function ParamsPanel({ model, fields, edits, setEdits, errors }: { model: string; fields: ParamField[]; edits: Record<string, string>; setEdits: (e: Record<string, string>) => void; errors: Record<string, string> }) {
  if (!fields.length) return <p className="muted small">{model} has no parameters.</p>;
  return (
    <div className="params-panel" data-testid="params-panel">
      {fields.map((f) => {
        const value = edits[f.name] ?? f.initial;
        const changed = value.trim() !== f.initial.trim();
        const id = `param-${f.name}`;
        const set = (v: string) => setEdits({ ...edits, [f.name]: v });
        return (
          <div key={f.name} style={{ display: "contents" }}>
            <label htmlFor={id} title={f.description}>
              {f.name}
              {f.description ? <div className="muted small" style={{ fontWeight: "normal", maxWidth: "14rem" }}>{f.description}</div> : null}
            </label>
            <div>
              {f.kind === "choice" ? (
                <select id={id} className={changed ? "changed" : undefined} value={value} onChange={(e) => set(e.target.value)}>
                  {!f.choices?.includes(value) ? <option value={value}>{value || "—"}</option> : null}
                  {f.choices?.map((c) => <option key={c} value={c}>{c}</option>)}
                </select>
              ) : f.kind === "boolean" ? (
                <select id={id} className={changed ? "changed" : undefined} value={value} onChange={(e) => set(e.target.value)}>
                  <option value="true">true</option>
                  <option value="false">false</option>
                </select>
              ) : (
                <input
                  id={id}
                  type="text"
                  className={changed ? "changed" : undefined}
                  value={value}
                  placeholder={f.kind === "numbers" ? "comma list, e.g. 3.2, 0.8, -0.1" : undefined}
                  onChange={(e) => set(e.target.value)}
                />
              )}
              {errors[f.name] ? (
                <div className="field-error" role="alert" data-testid={`param-error-${f.name}`}>
                  {/* beside its field the message needs no "mapping.model_params.M.P:" prefix */}
                  {errors[f.name].replace(/^mapping\.model_params\.[^:]*:\s*/, "")}
                </div>
              ) : null}
            </div>
          </div>
        );
      })}
    </div>
  );
}

function UploadPanel({ onImported }: { onImported: (name: string) => void }) {
  const models = useAsync((signal) => listModels(signal), []);
  const [modelName, setModelName] = useState("");
  const [paramEdits, setParamEdits] = useState<Record<string, string>>({});
  const [formKey, setFormKey] = useState(0);
  const [file, setFile] = useState<File | null>(null);
  const [preview, setPreview] = useState<CsvPreview | null>(null);
  const [cols, setCols] = useState<ColumnSetting[]>([]);
  const [name, setName] = useState("");
  const [nonfinite, setNonfinite] = useState<"reject" | "interpolate">("reject");
  const [timeScale, setTimeScale] = useState("1");
  const [overwrite, setOverwrite] = useState(false);
  const [licence, setLicence] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [parseError, setParseError] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  const isCsv = Boolean(file && /\.(csv|tsv|txt)$/i.test(file.name));
  const model: ModelDesc | undefined = models.data?.find((m) => m.name === modelName);
  const fields = useMemo(() => (model ? paramFields(model) : []), [model]);
  const params = useMemo(() => (model ? editedParams(fields, paramEdits, model.name) : { values: {}, errors: {} }), [model, fields, paramEdits]);

  /** Roles and channel names of the columns: from the model's channel names when one is chosen. */
  const settingsFor = (p: CsvPreview, m: ModelDesc | undefined): ColumnSetting[] => {
    if (m) return guessRolesFromModel(p, m).map((g, j) => ({ column: p.columns[j], role: g.role, channel: g.channel, unit: g.unit }));
    const roles = guessRoles(p);
    return p.columns.map((c, j) => ({ column: c, role: roles[j], channel: c, unit: "" }));
  };

  const chooseModel = (name: string) => {
    setModelName(name);
    setParamEdits({});
    setError(null);
    const m = models.data?.find((x) => x.name === name);
    if (preview) setCols(settingsFor(preview, m));
  };

  const onFile = async (f: File | undefined) => {
    setError(null);
    setParseError(null);
    setPreview(null);
    setCols([]);
    setFile(f ?? null);
    if (!f) return;
    setName(f.name.replace(/\.[^.]+$/, "").toLowerCase().replace(/[^a-z0-9._-]+/g, "-").replace(/^[^a-z0-9]+/, "").slice(0, 64));
    if (!/\.(csv|tsv|txt)$/i.test(f.name)) return;
    try {
      const p = parseCsvPreview(await f.slice(0, 2 << 20).text(), 2000, f.name.toLowerCase().endsWith(".tsv") ? "\t" : ",");
      setPreview(p);
      setCols(settingsFor(p, model));
    } catch (e) {
      setParseError(errorText(e));
    }
  };

  const serverError = error instanceof ApiError ? error : null;
  const badParam = serverError && model ? paramOfError(serverError.detail, model.name) : null;
  const badColumn = serverError && !badParam ? columnOfError(serverError.detail) : null;
  const fileError = error && !badColumn && !badParam && !serverError?.forField("name") ? errorText(error) : null;
  const paramErrors = badParam && serverError ? { ...params.errors, [badParam]: serverError.detail } : params.errors;
  const missing = model && preview ? missingChannels(cols, model) : null;

  const plot = useMemo(() => {
    if (!preview) return null;
    const ti = cols.findIndex((c) => c.role === "time");
    if (ti < 0) return null;
    const shown = cols.map((c, j) => ({ c, j })).filter(({ c }) => c.role !== "time" && c.role !== "ignore").slice(0, 6);
    return {
      series: shown.map(({ c }, i) => ({ label: `${c.channel || c.column} (${c.role})`, color: COLORS[i % COLORS.length] })),
      data: [numbers(preview, ti), ...shown.map(({ j }) => numbers(preview, j))],
    };
  }, [preview, cols]);

  const submit = async () => {
    if (!file) return;
    const firstBad = Object.values(params.errors)[0];
    if (firstBad) {
      setError(new Error(firstBad));
      return;
    }
    setBusy(true);
    setError(null);
    try {
      const form = new FormData();
      form.append("file", file);
      form.append("name", name);
      if (overwrite) form.append("overwrite", "true");
      if (licence.trim()) form.append("licence", licence.trim());
      const keys = modelKeys(model?.name, params.values);
      if (isCsv && cols.length) {
        form.append("mapping", JSON.stringify({ ...buildMapping(cols, { nonfinite, timeScale: Number(timeScale) || 1 }), ...keys }));
      } else if (keys.model) {
        // Parquet/MAT keep their own columns; the model checks them and its channel names are the roles
        form.append("mapping", JSON.stringify(keys));
      }
      const out = await api.post("/api/datasets", { form });
      onImported(out.name);
      // a fresh form for the next file
      setFile(null);
      setPreview(null);
      setCols([]);
      setName("");
      setModelName("");
      setParamEdits({});
      setNonfinite("reject");
      setTimeScale("1");
      setOverwrite(false);
      setLicence("");
      setParseError(null);
      setFormKey((k) => k + 1);
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };

  return (
    <section className="panel" aria-label="Import a dataset">
      <h2>Import a dataset</h2>
      <div className="numfield">
        <label htmlFor="ds-model">Model</label>
        <select id="ds-model" value={modelName} onChange={(e) => chooseModel(e.target.value)} disabled={models.loading && !models.data}>
          <option value="">none (roles guessed from the column names)</option>
          {(models.data ?? []).map((m) => (
            <option key={m.name} value={m.name}>
              {m.name} — {m.title}
            </option>
          ))}
        </select>
      </div>
      {models.error ? <div className="field-error" role="alert">Cannot list the models: {errorText(models.error)}</div> : null}
      {model ? (
        <p className="muted small">
          Columns named like {model.name}'s channels get their roles: inputs {model.inputs.map((v) => v.name).join(", ") || "—"}; outputs{" "}
          {model.outputs.map((v) => v.name).join(", ") || "—"}; truth of states {model.states.map((v) => v.name).join(", ")}. The import is checked against the model.
        </p>
      ) : null}
      <div className="numfield">
        <label htmlFor="ds-file">File</label>
        <input key={formKey} id="ds-file" type="file" accept=".csv,.tsv,.txt,.parquet,.mat" onChange={(e) => void onFile(e.target.files?.[0])} />
      </div>
      <div className="numfield">
        <label htmlFor="ds-name">Name</label>
        <input id="ds-name" type="text" value={name} onChange={(e) => { setError(null); setName(e.target.value); }} placeholder="lower-case, e.g. my-cell-run" />
      </div>
      <div className="numfield">
        <label htmlFor="ds-licence">Licence</label>
        <input id="ds-licence" type="text" value={licence} onChange={(e) => setLicence(e.target.value)} placeholder="e.g. CC-BY-4.0, or the data's terms of use" maxLength={200} />
      </div>
      <label className="check small">
        <input type="checkbox" checked={overwrite} onChange={(e) => { setError(null); setOverwrite(e.target.checked); }} data-testid="ds-overwrite" /> overwrite an existing imported dataset of this name
      </label>
      {serverError?.forField("name") ? (
        <div className="field-error" role="alert" data-testid="name-error">
          {serverError.status === 409 ? `A dataset called “${name}” exists already: tick “overwrite” above to replace it, or choose another name.` : serverError.forField("name")}
        </div>
      ) : null}
      {parseError ? <div className="field-error" role="alert">{parseError}</div> : null}
      {file && !isCsv ? <p className="muted small">Parquet, MAT and known logs are imported with their own column names; the server validates them.</p> : null}
      {preview ? (
        <>
          <h3>Columns</h3>
          <p className="muted small">Mark the time column and which columns are inputs, measured outputs or ground truth.</p>
          <table className="data mapping" data-testid="column-mapping">
            <thead>
              <tr>
                <th scope="col">column</th>
                <th scope="col">role</th>
                <th scope="col">channel name</th>
                <th scope="col">unit</th>
              </tr>
            </thead>
            <tbody>
              {cols.map((c, j) => {
                const err = badColumn === c.column ? serverError?.detail : null;
                return (
                  <tr key={c.column} className={err ? "has-error" : undefined} data-column={c.column}>
                    <td>
                      {c.column}
                      {!preview.numeric[j] ? <span className="muted small"> (text)</span> : null}
                    </td>
                    <td>
                      <select aria-label={`role of ${c.column}`} value={c.role} onChange={(e) => setCols(cols.map((x, k) => (k === j ? { ...x, role: e.target.value as Role } : x)))}>
                        {ROLES.map((r) => <option key={r} value={r}>{r}</option>)}
                      </select>
                    </td>
                    <td>
                      <input type="text" aria-label={`channel name of ${c.column}`} value={c.channel} disabled={c.role === "ignore" || c.role === "time"} onChange={(e) => setCols(cols.map((x, k) => (k === j ? { ...x, channel: e.target.value } : x)))} />
                    </td>
                    <td>
                      <input type="text" aria-label={`unit of ${c.column}`} value={c.unit} disabled={c.role === "ignore"} onChange={(e) => setCols(cols.map((x, k) => (k === j ? { ...x, unit: e.target.value } : x)))} />
                      {err ? <div className="field-error" role="alert" data-testid="column-error">{err}</div> : null}
                    </td>
                  </tr>
                );
              })}
            </tbody>
          </table>
          <div className="toolbar">
            <label>
              NaN/Inf cells{" "}
              <select value={nonfinite} onChange={(e) => setNonfinite(e.target.value as "reject" | "interpolate")}>
                <option value="reject">reject the file</option>
                <option value="interpolate">interpolate in time</option>
              </select>
            </label>
            <label>
              time column × <input type="text" className="num short" value={timeScale} onChange={(e) => setTimeScale(e.target.value)} aria-label="time scale to seconds" /> = seconds
            </label>
          </div>
          {missing && (missing.inputs.length || missing.outputs.length) ? (
            <div className="field-error" data-testid="missing-channels">
              {model?.name} also needs {[...missing.inputs.map((n) => `input ${n}`), ...missing.outputs.map((n) => `output ${n}`)].join(", ")}: give a column that role and that channel name.
            </div>
          ) : null}
          {plot && plot.series.length ? (
            <TimeSeriesPlot title={`Preview of the first ${preview.rows.length} rows`} xLabel="time column (as in the file)" yLabel="value [file units]" series={plot.series} data={plot.data} height={180} testId="upload-preview" />
          ) : null}
        </>
      ) : null}
      {model ? (
        <>
          <h3>Parameters of {model.name}</h3>
          <p className="muted small">Values you change are stored with the dataset (<code>model_params</code>) and used whenever it is run with {model.name}.</p>
          <ParamsPanel model={model.name} fields={fields} edits={paramEdits} setEdits={setParamEdits} errors={paramErrors} />
        </>
      ) : null}
      {fileError ? <div className="field-error" role="alert" data-testid="upload-error">{fileError}</div> : null}
      {badColumn && !cols.some((c) => c.column === badColumn) ? <div className="field-error" role="alert">{serverError?.detail}</div> : null}
      <div className="toolbar">
        <button type="button" disabled={!file || !name || busy} onClick={() => void submit()}>
          {busy ? "Importing…" : "Import"}
        </button>
      </div>
    </section>
  );
}

export default function DatasetsPage() {
  const [q, setQ] = useQueryState("datasets");
  const selected = q.get("name");
  const list = useAsync((signal) => api.get("/api/datasets", { signal }), []);
  return (
    <div className="jobs-page">
      <div className="jobs-side">
        <UploadPanel onImported={(n) => { list.reload(); setQ({ name: n }); }} />
        <section className="panel" aria-label="Datasets">
          <h2>Datasets</h2>
          {list.loading && !list.data ? <Loading what="datasets" /> : null}
          {list.error ? <ErrorBox error={list.error} retry={list.reload} /> : null}
          {list.data && !list.data.length ? <Empty title="No datasets">Run <code>make datasets</code> for the bundled samples or import a file above.</Empty> : null}
          {list.data?.length ? (
            <table className="data" data-testid="dataset-list">
              <thead>
                <tr>
                  <th scope="col">name</th>
                  <th scope="col">source</th>
                  <th scope="col">samples</th>
                  <th scope="col">Δt [s]</th>
                  <th scope="col">licence</th>
                </tr>
              </thead>
              <tbody>
                {list.data.map((d) => (
                  <tr key={d.name} aria-selected={d.name === selected}>
                    <td>
                      <a href={`#/datasets?name=${encodeURIComponent(d.name)}`} onClick={(e) => { e.preventDefault(); setQ({ name: d.name }); }}>
                        {d.name}
                      </a>
                      {d.error ? <div className="field-error">{d.error}</div> : null}
                    </td>
                    <td>{d.source}</td>
                    <td>{d.samples ?? "—"}</td>
                    <td>{fmt(d.dt ?? null)}</td>
                    <td className="small">{d.licence ?? String(d.provenance?.licence ?? "—")}</td>
                  </tr>
                ))}
              </tbody>
            </table>
          ) : null}
        </section>
      </div>
      <div className="jobs-main">
        {selected ? (
          <DatasetDetailPanel key={selected} name={selected} onDeleted={() => { setQ({ name: null }); list.reload(); }} />
        ) : (
          <Empty title="No dataset selected">Pick a dataset on the left to see its channels, provenance, licence and a preview.</Empty>
        )}
      </div>
    </div>
  );
}
