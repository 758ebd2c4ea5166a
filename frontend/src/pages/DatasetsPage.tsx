// Datasets: every bundled and imported dataset with its provenance and licence, a preview plot,
// delete (imported ones), and an upload with a column-mapping step whose validation errors are
// shown beside the offending column.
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
import { fmt } from "../forms/logscale";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
const ROLES: Role[] = ["time", "input", "output", "truth", "ignore"];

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
        <a href={`#/tune?dataset=${encodeURIComponent(ds.name)}`}>tune on it</a>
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
      <h3>Preview</h3>
      <Preview detail={ds} />
    </section>
  );
}

function UploadPanel({ onImported }: { onImported: (name: string) => void }) {
  const [file, setFile] = useState<File | null>(null);
  const [preview, setPreview] = useState<CsvPreview | null>(null);
  const [cols, setCols] = useState<ColumnSetting[]>([]);
  const [name, setName] = useState("");
  const [nonfinite, setNonfinite] = useState<"reject" | "interpolate">("reject");
  const [timeScale, setTimeScale] = useState("1");
  const [error, setError] = useState<unknown>(null);
  const [parseError, setParseError] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  const isCsv = Boolean(file && /\.(csv|tsv|txt)$/i.test(file.name));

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
      const roles = guessRoles(p);
      setPreview(p);
      setCols(p.columns.map((c, j) => ({ column: c, role: roles[j], channel: c, unit: "" })));
    } catch (e) {
      setParseError(errorText(e));
    }
  };

  const serverError = error instanceof ApiError ? error : null;
  const badColumn = serverError ? columnOfError(serverError.detail) : null;
  const fileError = error && !badColumn ? errorText(error) : null;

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
    setBusy(true);
    setError(null);
    try {
      const form = new FormData();
      form.append("file", file);
      form.append("name", name);
      if (isCsv && cols.length) {
        form.append("mapping", JSON.stringify(buildMapping(cols, { nonfinite, timeScale: Number(timeScale) || 1 })));
      }
      const out = await api.post("/api/datasets", { form });
      onImported(out.name);
      setFile(null);
      setPreview(null);
      setCols([]);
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
        <label htmlFor="ds-file">File</label>
        <input id="ds-file" type="file" accept=".csv,.tsv,.txt,.parquet,.mat" onChange={(e) => void onFile(e.target.files?.[0])} />
      </div>
      <div className="numfield">
        <label htmlFor="ds-name">Name</label>
        <input id="ds-name" type="text" value={name} onChange={(e) => setName(e.target.value)} placeholder="lower-case, e.g. my-cell-run" />
      </div>
      {serverError?.forField("name") ? <div className="field-error" role="alert">{serverError.forField("name")}</div> : null}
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
          {plot && plot.series.length ? (
            <TimeSeriesPlot title={`Preview of the first ${preview.rows.length} rows`} xLabel="time column (as in the file)" yLabel="value [file units]" series={plot.series} data={plot.data} height={180} testId="upload-preview" />
          ) : null}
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
