// Compare: the comparison store as a sortable, filterable table (mean ± std per estimator and
// tuning, time per sample), RMSE(t) overlays of selected tunings, the accuracy–speed scatter,
// CSV/PNG export, "Export C" of a row's tuning (through one of its stored runs) or of a saved
// tuning, and the whole view in the URL (copy it to share).
import { useMemo, useRef, useState } from "react";
import { api } from "../api/client";
import type { ModelInfo, Traces } from "../api/views";
import { ExportButton } from "../export/ExportButton";
import { DataTable } from "../components/DataTable";
import { Empty, ErrorBox, Loading } from "../components/status";
import { SORTABLE, applyView, joinRows, toCsv, type View } from "../compare/table";
import { Scatter, download, svgToPng, type Point } from "../compare/Scatter";
import { bestDefinition, bestKeys, datasetLabel, groupByVariable, unitOf, unitTable, withUnit } from "../compare/groups";
import { METRIC_DEFINITIONS, metricLabel as labelOf } from "../compare/metricNames";
import { fmt } from "../forms/logscale";
import { toDb } from "../plots/downsample";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { useQueryState } from "../router";
import { useAsync } from "../useAsync";

const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];
const MAX_OVERLAY_RUNS = 10;

/** RMSE(t) over a tuning's runs from their (bucket-mean) traces: sqrt(mean_j e_j(t)²). */
export function rmseCurve(traces: Traces[], variable: string): { t: number[]; y: (number | null)[] } | null {
  const errs: (number | null)[][] = [];
  let t: number[] | null = null;
  for (const tr of traces) {
    const est = tr.channels.find((c) => c.name === `estimate:${variable}`);
    const tru = tr.channels.find((c) => c.name === `truth:${variable}`);
    if (!est || !tru || !tr.t) continue;
    if (t && tr.t.length !== t.length) continue;
    t = t ?? tr.t;
    errs.push(est.y.map((x, i) => (x === null || tru.y[i] === null ? null : x - (tru.y[i] as number))));
  }
  if (!t || !errs.length) return null;
  const y = t.map((_, k) => {
    const v = errs.map((e) => e[k]).filter((x): x is number => x !== null);
    return v.length ? Math.sqrt(v.reduce((a, b) => a + b * b, 0) / v.length) : null;
  });
  return { t, y };
}

/** Why an estimator cannot be exported, from GET /api/estimators (null: it can, or unknown). */
export function exportBlocker(estimators: { name: string; exportable?: boolean | null; export_reason?: string | null }[] | undefined, name: string): string | null {
  const e = estimators?.find((x) => x.name === name);
  return e && e.exportable === false ? (e.export_reason ?? "no export path") : null;
}

/** Saved tunings ("Save tuning" on the Tune page), each exportable as C. */
function SavedTunings({ blocker }: { blocker: (estimator: string) => string | null }) {
  const tunings = useAsync((signal) => api.get("/api/tunings", { signal }), []);
  return (
    <section className="panel" aria-label="Saved tunings">
      <h2>Saved tunings</h2>
      {tunings.loading && !tunings.data ? (
        <Loading what="saved tunings" />
      ) : tunings.error ? (
        <ErrorBox error={tunings.error} retry={tunings.reload} />
      ) : !tunings.data?.length ? (
        <p className="muted">No saved tunings yet: “Save tuning…” on the <a href="#/tune">Tune</a> page stores one.</p>
      ) : (
        <DataTable testId="saved-tunings" className="saved-tunings" columns={["name", "model", "estimator", "dataset", "saved", "C export"]}>
          {tunings.data.map((t) => (
            <tr key={t.id}>
              <td>{t.name}</td>
              <td>{t.model}</td>
              <td>{t.estimator}</td>
              <td>{t.dataset ?? "—"}</td>
              <td className="muted small">{(t.created_at ?? "").replace("T", " ").slice(0, 19)}</td>
              <td>
                <ExportButton body={() => ({ source: t.id })} disabledReason={blocker(t.estimator)} testId={`export-tuning-${t.id}`} />
              </td>
            </tr>
          ))}
        </DataTable>
      )}
    </section>
  );
}

export default function ComparePage() {
  const [q, setQ] = useQueryState("compare");
  const view: View = {
    metric: q.get("metric") ?? "armse",
    variable: q.get("variable") ?? "",
    dataset: q.get("dataset") ?? "",
    estimator: q.get("estimator") ?? "",
    text: q.get("q") ?? "",
    sort: q.get("sort") ?? "mean",
    desc: q.get("desc") === "1",
  };
  const selected = useMemo(() => new Set((q.get("sel") ?? "").split(",").filter(Boolean)), [q]);

  const comparisons = useAsync(
    (signal) =>
      api.get("/api/comparisons", { query: { metrics: ["rmse", "armse", "rmse_thesis", "armse_thesis", "r2"], best_by: view.metric === "r2" ? "armse" : view.metric }, signal }),
    [view.metric],
  );
  const runs = useAsync((signal) => api.get("/api/runs", { query: { limit: 1000, status: "succeeded" }, signal }), []);
  const estimators = useAsync((signal) => api.get("/api/estimators", { signal }), []);
  // units of each row's variable come from its model's description
  const models = useAsync((signal) => api.get("/api/models", { signal }) as Promise<ModelInfo[]>, []);
  const units = useMemo(() => unitTable(models.data), [models.data]);
  const blocker = (name: string) => exportBlocker(estimators.data, name);

  const all = useMemo(
    () => (comparisons.data ? joinRows(comparisons.data.rows, runs.data ?? [], comparisons.data.best) : []),
    [comparisons.data, runs.data],
  );
  // "best" is defined on the rows shown, per variable (compare/groups.ts), not by the server
  const shown = useMemo(() => {
    const rows = applyView(all, view);
    const best = bestKeys(rows);
    return rows.map((r) => ({ ...r, best: best.has(r.key) }));
  }, [all, view.metric, view.variable, view.dataset, view.estimator, view.text, view.sort, view.desc]); // eslint-disable-line react-hooks/exhaustive-deps
  const groups = useMemo(() => groupByVariable(shown), [shown]);
  const unitOfRow = (r: { model: string; variable: string }) => unitOf(units, r.model, r.variable);
  const options = (k: "metric" | "variable" | "dataset" | "estimator") => [...new Set(all.map((r) => String(r[k])))].sort();

  // colour per tuning, stable across plots
  const colorOf = useMemo(() => {
    const keys = [...new Set(shown.map((r) => r.key.split("|").slice(0, 5).join("|")))];
    return (r: { key: string }) => PALETTE[keys.indexOf(r.key.split("|").slice(0, 5).join("|")) % PALETTE.length];
  }, [shown]);

  // one variable per scatter: accuracies of different variables are not comparable
  const scatterVar = view.variable || [...new Set(shown.map((r) => r.variable))].sort()[0] || "";
  const points: Point[] = shown
    .filter((r) => r.variable === scatterVar && r.mean !== null && r.time_per_sample_s !== null)
    .map((r) => ({ x: r.time_per_sample_s!, y: Math.abs(r.mean!), label: `${r.label}${view.dataset ? "" : ` · ${datasetLabel(r.dataset, r.noise)}`}`, color: colorOf(r), best: r.best }));
  const scatterUnit = shown.find((r) => r.variable === scatterVar);
  const scatterVarLabel = scatterUnit ? withUnit(scatterVar, unitOfRow(scatterUnit)) : scatterVar;

  const selRows = shown.filter((r) => selected.has(r.id)).slice(0, 6);
  const overlay = useAsync(
    async (signal) => {
      const curves = [];
      for (const r of selRows) {
        const ids = r.runIds.slice(0, MAX_OVERLAY_RUNS);
        const traces = await Promise.all(
          ids.map((id) => api.get("/api/runs/{run_id}/trace", { path: { run_id: id }, query: { width: 400, variables: [r.variable] }, signal })),
        );
        const c = rmseCurve(traces, r.variable);
        if (c) curves.push({ row: r, ...c, runs: ids.length });
      }
      return curves;
    },
    [selRows.map((r) => r.key).join(";")],
  );
  const overlayPlot = useMemo(() => {
    const cs = overlay.data ?? [];
    if (!cs.length) return null;
    const t = cs[0].t;
    const same = cs.filter((c) => c.t.length === t.length);
    return {
      series: same.map((c) => ({ label: `${c.row.label} ${c.row.variable} (${c.runs} runs)`, color: colorOf(c.row), width: 1.5 })),
      data: [t, ...same.map((c) => toDb(c.y))],
      dropped: cs.length - same.length,
    };
  }, [overlay.data, colorOf]);

  const svgRef = useRef<SVGSVGElement>(null);
  const overlayRef = useRef<HTMLDivElement>(null);
  const [copied, setCopied] = useState(false);

  const setSort = (k: string) => setQ({ sort: k, desc: view.sort === k && !view.desc ? "1" : null });
  const toggle = (key: string) => {
    const next = new Set(selected);
    if (next.has(key)) next.delete(key);
    else next.add(key);
    setQ({ sel: [...next].join(",") || null });
  };

  if (comparisons.loading && !comparisons.data) return <Loading what="the comparison store" />;
  if (comparisons.error) return <ErrorBox error={comparisons.error} retry={comparisons.reload} />;
  if (!all.length) {
    return (
      <div className="compare">
        <Empty title="Nothing to compare yet">
          The comparison store fills with the runs of finished jobs. Submit a job on the <a href="#/jobs">Jobs</a> page (or “Run Monte Carlo” on the Tune page), then come back.
        </Empty>
        <SavedTunings blocker={blocker} />
      </div>
    );
  }
  const metricLabel = view.metric ? labelOf(view.metric) : "value";
  return (
    <div className="compare">
      <section className="panel" aria-label="Filters">
        <div className="toolbar">
          {(["metric", "variable", "dataset", "estimator"] as const).map((k) => (
            <label key={k}>
              {k}{" "}
              <select value={view[k]} onChange={(e) => setQ({ [k]: e.target.value || null, sel: null })}>
                {k !== "metric" ? <option value="">all</option> : null}
                {options(k).map((o) => <option key={o} value={o}>{k === "metric" ? labelOf(o) : k === "dataset" ? datasetLabel(o) : o}</option>)}
              </select>
            </label>
          ))}
          <label>
            tuning contains <input type="search" value={view.text} onChange={(e) => setQ({ q: e.target.value || null })} />
          </label>
          <span className="muted small">{shown.length} of {all.length} rows · {comparisons.data?.runs ?? 0} runs</span>
          <span className="muted small">{METRIC_DEFINITIONS} Runs stored before these names have no ARMSE (last S+1).</span>
          <span className="muted small" data-testid="best-definition">Rows are grouped by variable; {bestDefinition(metricLabel, view.metric)}.</span>
          <button type="button" className="secondary" onClick={() => download("estune-comparison.csv", URL.createObjectURL(new Blob([toCsv(shown)], { type: "text/csv" })))}>
            Export CSV
          </button>
          <button
            type="button"
            className="secondary"
            onClick={async () => {
              await navigator.clipboard?.writeText(window.location.href).catch(() => undefined);
              setCopied(true);
              setTimeout(() => setCopied(false), 2000);
            }}
          >
            {copied ? "Link copied" : "Copy link to this view"}
          </button>
        </div>
      </section>
      <section className="panel" aria-label="Comparison table">
        <DataTable
          testId="compare-table"
          columns={[
            <th scope="col"><span className="visually-hidden">overlay</span></th>,
            ...SORTABLE.map((k) => (
              <th scope="col" aria-sort={view.sort === k ? (view.desc ? "descending" : "ascending") : "none"}>
                <button type="button" className="sort" onClick={() => setSort(k)}>
                  {k === "mean" ? `${metricLabel} mean` : k === "time_per_sample_s" ? "time per sample [s]" : k === "label" ? "tuning" : k}
                  {view.sort === k ? (view.desc ? " ▼" : " ▲") : ""}
                </button>
              </th>
            )),
            "C export",
          ]}
        >
          {groups.map((g) => [
            <tr key={`group-${g.variable}`} className="group-row" data-testid="compare-group" data-variable={g.variable}>
              <th scope="colgroup" colSpan={SORTABLE.length + 2}>
                {withUnit(g.variable, unitOfRow(g.rows[0]))} <span className="muted small">· {g.rows.length} row{g.rows.length === 1 ? "" : "s"}</span>
              </th>
            </tr>,
            ...g.rows.map((r) => (
            <tr key={r.key} className={r.best ? "best-row" : undefined} data-variable={r.variable}>
              <td>
                <input type="checkbox" aria-label={`overlay RMSE(t) of ${r.label} ${r.variable}`} checked={selected.has(r.id)} onChange={() => toggle(r.id)} />
              </td>
              <td title={r.dataset}>{datasetLabel(r.dataset, r.noise)}</td>
              <td>{r.estimator}</td>
              <td>
                <span className="swatch" style={{ background: colorOf(r) }} aria-hidden="true" /> {r.label}
                {r.best ? <span className="badge done" data-testid="best-badge" title={bestDefinition(metricLabel, view.metric)}>best {view.metric === "r2" ? "(highest)" : "(lowest)"} {r.variable}</span> : null}
              </td>
              <td>{fmt(r.noise as number | string | null)}</td>
              <td>{r.variable}</td>
              <td data-testid="compare-mean">{fmt(r.mean, 4)}{unitOfRow(r) && unitOfRow(r) !== "1" && view.metric !== "r2" ? <span className="muted small"> {unitOfRow(r)}</span> : null}</td>
              <td>{fmt(r.std, 2)}</td>
              <td>{r.n}</td>
              <td>{fmt(r.time_per_sample_s, 3)}</td>
              <td>
                <ExportButton
                  body={() => ({ source: r.runIds[0] })}
                  disabledReason={r.runIds.length ? blocker(r.estimator) : "no stored run of this tuning to export from"}
                  testId={`export-row-${r.id}`}
                />
              </td>
            </tr>
          )),
          ])}
        </DataTable>
      </section>
      <div className="grid2">
        <section className="panel" aria-label="Accuracy against speed">
          <div className="toolbar">
            <h2>Accuracy–speed</h2>
            <button type="button" className="secondary small" onClick={async () => svgRef.current && download("estune-accuracy-speed.png", await svgToPng(svgRef.current))}>
              Export PNG
            </button>
          </div>
          <Scatter ref={svgRef} points={points} title={`${metricLabel} of ${scatterVarLabel} against time per sample`} xLabel="time per sample [s] (log)" yLabel={`${metricLabel} mean of ${scatterVarLabel} (log)`} />
        </section>
        <section className="panel" aria-label="RMSE(t) overlays" ref={overlayRef}>
          <div className="toolbar">
            <h2>RMSE(t) of the selected tunings</h2>
            {overlayPlot ? (
              <button
                type="button"
                className="secondary small"
                onClick={() => {
                  const c = overlayRef.current?.querySelector("canvas");
                  if (c) download("estune-rmse-t.png", c.toDataURL("image/png"));
                }}
              >
                Export PNG
              </button>
            ) : null}
          </div>
          {!selRows.length ? (
            <p className="muted">Tick rows of the table to overlay their RMSE(t) (up to 6 tunings, {MAX_OVERLAY_RUNS} runs each).</p>
          ) : overlay.loading ? (
            <Loading what="the runs' traces" />
          ) : overlay.error ? (
            <ErrorBox error={overlay.error} />
          ) : overlayPlot ? (
            <>
              <TimeSeriesPlot title="RMSE(t) over each tuning's runs (from downsampled traces)" xLabel="time [s]" yLabel="RMSE [dB]" series={overlayPlot.series} data={overlayPlot.data} height={260} testId="compare-rmse" />
              {overlayPlot.dropped ? <p className="muted small">{overlayPlot.dropped} selection(s) on another time grid are not drawn.</p> : null}
            </>
          ) : (
            <p className="muted">The selected runs have no truth for this variable, so there is no RMSE(t).</p>
          )}
        </section>
      </div>
      <SavedTunings blocker={blocker} />
    </div>
  );
}
