// The Tune page: a dataset, a model and one to four estimators side by side; every settings
// change re-runs the quick estimators and updates the plots and the metrics table in place.
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { api } from "../api/client";
import type { DatasetRow, EstimatorInfo, ExampleJob, ModelInfo, Tuning } from "../api/views";
import { Empty, ErrorBox, Loading } from "../components/status";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { useQueryState } from "../router";
import { EstimatorCard, configFor, type Column, type RunState } from "../tune/EstimatorCard";
import { MetricsTable } from "../tune/MetricsTable";
import { MonteCarloButton } from "../tune/MonteCarlo";
import { TuningPanel } from "../tune/TuningPanel";
import { presetsFromJobs, presetsFromTunings } from "../tune/presets";
import {
  isParameterState,
  nisData,
  outputData,
  residualData,
  rmseDbData,
  stateData,
  type PlotData,
  type RunView,
} from "../tune/traceData";
import { useAsync } from "../useAsync";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
const MAX_COLUMNS = 4;

/** The model a dataset was made for: its provenance says so, else the channel names match. */
export function guessModel(ds: DatasetRow | undefined, models: ModelInfo[]): string | undefined {
  if (!ds) return undefined;
  const named = ds.provenance?.model;
  if (typeof named === "string" && models.some((m) => m.name === named)) return named;
  const outs = new Set((ds.outputs ?? []).map((v) => v.name));
  const ins = new Set((ds.inputs ?? []).map((v) => v.name));
  const fit = models.find(
    (m) => m.outputs.every((v) => outs.has(v.name)) && m.inputs.every((v) => ins.has(v.name)),
  );
  return fit?.name;
}

/** The previous array when every element is the same object: keeps memoised plot data stable. */
function useStableArray<T>(arr: T[]): T[] {
  const ref = useRef(arr);
  if (ref.current.length !== arr.length || ref.current.some((x, i) => x !== arr[i])) ref.current = arr;
  return ref.current;
}

function Plot({ title, yLabel, views, compute, testId, height }: {
  title: string;
  yLabel: string;
  views: RunView[];
  compute: (views: RunView[]) => PlotData | null;
  testId: string;
  height?: number;
}) {
  // recompute only when the runs change, so a re-render never pushes the same data again
  const pd = useMemo(() => {
    const out = compute(views);
    // records longer than three hours read better in hours
    const t = out?.data[0] ?? [];
    const last = t[t.length - 1];
    if (!out || last === null || last === undefined || last <= 3 * 3600) return out ? { ...out, xLabel: "time [s]" } : null;
    return { ...out, xLabel: "time [h]", data: [t.map((x) => (x === null ? null : x / 3600)), ...out.data.slice(1)] };
  }, [views]); // eslint-disable-line react-hooks/exhaustive-deps
  if (!pd) return null;
  return (
    <div>
      <TimeSeriesPlot
        title={title}
        xLabel={pd.xLabel}
        yLabel={yLabel}
        series={pd.series}
        data={pd.data}
        bands={pd.bands}
        height={height ?? 210}
        testId={testId}
      />
      {pd.note ? <p className="muted small plot-note">{pd.note}</p> : null}
    </div>
  );
}

let nextId = 1;

export function TunePage() {
  const [q, setQ] = useQueryState("tune");
  const datasets = useAsync((signal) => api.get("/api/datasets", { signal }) as unknown as Promise<DatasetRow[]>, []);
  const models = useAsync((signal) => api.get("/api/models", { signal }) as unknown as Promise<ModelInfo[]>, []);
  const estimators = useAsync((signal) => api.get("/api/estimators", { signal }) as unknown as Promise<EstimatorInfo[]>, []);

  const examples = useAsync((signal) => api.get("/api/examples/jobs", { signal }) as unknown as Promise<ExampleJob[]>, []);
  const dsList = datasets.data ?? [];
  const datasetName = q.get("dataset") ?? dsList.find((d) => !d.error)?.name ?? "";
  const ds = dsList.find((d) => d.name === datasetName);
  const modelName = q.get("model") ?? guessModel(ds, models.data ?? []) ?? "";
  const model = models.data?.find((m) => m.name === modelName);
  // only the estimators the server says this model supports (e.g. LS/RLS need a regressor)
  const supported = (model as { estimators?: string[] } | undefined)?.estimators;
  const ests = (estimators.data ?? []).filter((e) => !supported || supported.includes(e.name));
  const tunings = useAsync(
    (signal) => (modelName ? (api.get("/api/tunings", { query: { model: modelName }, signal }) as unknown as Promise<Tuning[]>) : Promise.resolve([])),
    [modelName],
  );
  const presets = useMemo(
    () => [...presetsFromJobs(examples.data ?? []), ...presetsFromTunings(tunings.data ?? [])],
    [examples.data, tunings.data],
  );

  const [columns, setColumns] = useState<Column[]>([]);
  const [runs, setRuns] = useState<Record<string, RunState>>({});

  // start with one EKF (or the first quick estimator) whenever the model changes, on the first
  // preset for it (the job files' tunings come first)
  const presetsReady = !examples.loading;
  useEffect(() => {
    if (!model || !ests.length || !presetsReady) return;
    const first = ests.find((e) => e.name === "ekf") ?? ests.find((e) => e.quick) ?? ests[0];
    setColumns([{ id: `c${nextId++}`, estimator: first.name, config: configFor(first, model, presets), color: COLORS[0] }]);
    setRuns({});
  }, [model?.name, ests.length, presetsReady]); // eslint-disable-line react-hooks/exhaustive-deps

  // the plots' width decides how many points the API sends back
  const [mainEl, setMainEl] = useState<HTMLDivElement | null>(null);
  const [width, setWidth] = useState(0);
  useEffect(() => {
    const el = mainEl;
    if (!el) return;
    const measure = () => setWidth(Math.min(2000, Math.max(200, Math.round(el.clientWidth / 50) * 50)));
    measure();
    const ro = new ResizeObserver(measure);
    ro.observe(el);
    return () => ro.disconnect();
  }, [mainEl]);

  const onRunState = useCallback((id: string, s: Partial<RunState>) => {
    setRuns((prev) => {
      const old = prev[id] ?? { busy: false };
      const next: RunState = { ...old, ...s };
      if (s.result) next.previous = old.result;
      return { ...prev, [id]: next };
    });
  }, []);

  const shownResults = useStableArray(
    columns.map((c) => {
      const r = runs[c.id]?.result;
      // an answer for another dataset, model or estimator type is not this column's any more
      return r && r.model === modelName && r.dataset === datasetName && r.estimator === c.estimator ? r : undefined;
    }),
  );
  const colorKey = columns.map((c) => `${c.id}:${c.color}:${c.estimator}`).join(",");
  const views: RunView[] = useMemo(
    () =>
      columns
        .map((c, i) => ({ c, i, r: shownResults[i] }))
        .filter((x) => x.r)
        .map(({ c, i, r }) => ({ id: c.id, label: `${i + 1} ${c.estimator.toUpperCase()}`, color: c.color, result: r! })),
    [shownResults, colorKey], // eslint-disable-line react-hooks/exhaustive-deps
  );

  const busy = columns.some((c) => runs[c.id]?.busy);
  const lastMs = Math.max(0, ...columns.map((c) => runs[c.id]?.elapsedMs ?? 0));
  const units = useMemo(() => {
    const u: Record<string, string> = {};
    for (const v of [...(model?.states ?? []), ...(model?.outputs ?? [])]) u[v.name] = v.unit;
    return u;
  }, [model]);

  const withTruth = Boolean(views[0]?.result.traces.channels.some((c) => c.role === "truth"));
  const hasRole = (role: string) => views.some((v) => v.result.traces.channels.some((c) => c.role === role));
  const anyElapsed = columns.some((c) => runs[c.id]?.elapsedMs !== undefined);
  const plain = (model?.states ?? []).filter((s) => !isParameterState(s.name, s.description));
  const params = (model?.states ?? []).filter((s) => isParameterState(s.name, s.description));
  const [rmseVar, setRmseVar] = useState("");
  const rmseVariable = rmseVar || plain.find((s) => s.name.toLowerCase() === "soc")?.name || plain[0]?.name || "";

  if (datasets.error || models.error || estimators.error) {
    return <ErrorBox error={datasets.error ?? models.error ?? estimators.error} retry={() => { datasets.reload(); models.reload(); estimators.reload(); }} />;
  }
  if (datasets.loading || models.loading || estimators.loading) return <Loading what="datasets, models and estimators" />;
  if (!dsList.length) {
    return (
      <Empty title="No datasets yet">
        Generate the bundled samples with <code>make datasets</code> or import one on the <a href="#/datasets">Datasets</a> page.
      </Empty>
    );
  }

  return (
    <div className="tune">
      <aside className="tune-sidebar" aria-label="Settings">
        <section className="panel picker">
          <label htmlFor="tune-dataset">Dataset</label>
          <select id="tune-dataset" value={datasetName} onChange={(e) => setQ({ dataset: e.target.value, model: null })}>
            {dsList.map((d) => (
              <option key={d.name} value={d.name} disabled={Boolean(d.error)}>
                {d.name} ({d.source}{d.samples ? `, ${d.samples} samples` : ""})
              </option>
            ))}
          </select>
          <label htmlFor="tune-model">Model</label>
          <select id="tune-model" value={modelName} onChange={(e) => setQ({ model: e.target.value })}>
            {!modelName ? <option value="">choose a model…</option> : null}
            {(models.data ?? []).map((m) => (
              <option key={m.name} value={m.name}>
                {m.title || m.name}
              </option>
            ))}
          </select>
        </section>
        {!model ? (
          <Empty title="Choose the model this dataset belongs to">Its inputs and outputs must match the dataset's channels.</Empty>
        ) : (
          <>
            {columns.map((c, i) => (
              <EstimatorCard
                key={c.id}
                column={c}
                index={i}
                estimators={ests}
                model={model}
                dataset={datasetName}
                width={width}
                presets={presets}
                onSaved={tunings.reload}
                canRemove={columns.length > 1}
                state={runs[c.id]}
                onRunState={onRunState}
                onChange={(nc) => {
                  // another estimator type starts afresh: no stale result, no "change" against it
                  if (nc.estimator !== c.estimator) setRuns((r) => ({ ...r, [nc.id]: { busy: false } }));
                  setColumns((cs) => cs.map((x) => (x.id === nc.id ? nc : x)));
                }}
                onRemove={() => setColumns((cs) => cs.filter((x) => x.id !== c.id))}
              />
            ))}
            <button
              type="button"
              className="secondary"
              disabled={columns.length >= MAX_COLUMNS}
              onClick={() => {
                const used = new Set(columns.map((c) => c.color));
                const est = ests.find((e) => e.quick && !columns.some((c) => c.estimator === e.name)) ?? ests.find((e) => e.quick) ?? ests[0];
                setColumns((cs) => [
                  ...cs,
                  { id: `c${nextId++}`, estimator: est.name, config: configFor(est, model, presets), color: COLORS.find((x) => !used.has(x)) ?? COLORS[0] },
                ]);
              }}
            >
              Add estimator ({columns.length}/{MAX_COLUMNS})
            </button>
            <MonteCarloButton model={model.name} columns={columns} examples={examples.data ?? []} dataset={ds} />
            <TuningPanel columns={columns} model={model} dataset={datasetName} hasTruth={Boolean(ds?.has_truth)}
              onApply={(nc) => setColumns((cs) => cs.map((x) => (x.id === nc.id ? nc : x)))} />
          </>
        )}
      </aside>
      <div className="tune-main" ref={setMainEl}>
        <div className="run-status" aria-live="polite" data-testid="run-status">
          {busy ? <span className="busy"><span className="spinner" aria-hidden="true" /> running…</span> : null}
          {!busy && views.length && anyElapsed ? <span>last run {lastMs.toFixed(0)} ms (request to answer)</span> : null}
          {ds ? <span>{ds.samples} samples{ds.dt ? ` at ${ds.dt} s` : ""}{ds.has_truth ? ", with ground truth" : ", no ground truth"}</span> : null}
        </div>
        {model && !views.length ? (
          busy ? <Loading what="the first run" /> : columns.some((c) => ests.find((e) => e.name === c.estimator)?.quick) ? (
            <Empty title="No result yet">Change a setting on the left to run the estimators.</Empty>
          ) : (
            <Empty title="Slow estimators run as jobs">Press “Run as a job” on a card on the left: its progress and the estimate, growing while the job runs, show in that card; the plots here fill when it finishes.</Empty>
          )
        ) : null}
        {model && views.length ? (
          <>
            <MetricsTable columns={columns} runs={runs} views={views} units={units} />
            <h2>States</h2>
            <div className="plots two">
              {plain.map((s) => (
                <Plot key={s.name} title={`${s.name}: estimate ±2σ${withTruth ? " vs truth" : ""}`} yLabel={`${s.name} [${s.unit || "–"}]`} views={views} compute={(v) => stateData(v, s.name)} testId={`plot-state-${s.name}`} />
              ))}
            </div>
            {hasRole("measurement") || hasRole("residual") ? <h2>Outputs and residuals</h2> : null}
            <div className="plots two">
              {/* an output that is a state is already drawn, with its measurements, above */}
              {model.outputs.filter((o) => !model.states.some((s) => s.name === o.name)).map((o) => (
                <Plot key={`o-${o.name}`} title={`${o.name}: measured and h(x̂)`} yLabel={`${o.name} [${o.unit || "–"}]`} views={views} compute={(v) => outputData(v, o.name)} testId={`plot-output-${o.name}`} />
              ))}
              {model.outputs.map((o) => (
                <Plot key={`r-${o.name}`} title={`${o.name} residual z − h(x̂)`} yLabel={`residual [${o.unit || "–"}]`} views={views} compute={(v) => residualData(v, o.name)} testId={`plot-residual-${o.name}`} />
              ))}
            </div>
            {withTruth ? (
              <>
                <h2>
                  RMSE(t) in dB of{" "}
                  <select aria-label="State for RMSE(t)" value={rmseVariable} onChange={(e) => setRmseVar(e.target.value)}>
                    {model.states.map((s) => (
                      <option key={s.name} value={s.name}>{s.name}</option>
                    ))}
                  </select>
                </h2>
                <Plot
                  key={rmseVariable}
                  title={`RMSE(t) of ${rmseVariable} (one realisation: |x̂ − x|, 20·log10)`}
                  yLabel={`dB re 1 ${units[rmseVariable] || "unit"}`}
                  views={views} compute={(v) => rmseDbData(v, rmseVariable)}
                  testId="plot-rmse-db"
                />
              </>
            ) : null}
            {params.length ? (
              <>
                <h2>Parameter estimates</h2>
                <div className="plots two">
                  {params.map((s) => (
                    <Plot key={s.name} title={`${s.name}: estimate ±2σ${withTruth ? " vs truth" : ""}`} yLabel={`${s.name} [${s.unit || "–"}]`} views={views} compute={(v) => stateData(v, s.name)} testId={`plot-param-${s.name}`} />
                  ))}
                </div>
              </>
            ) : null}
            {hasRole("nis") ? <h2>Consistency: NIS</h2> : null}
            <Plot title="Normalised innovation squared with the 95 % χ² band" yLabel="NIS [–]" views={views} compute={(v) => nisData(v, model.outputs.length)} testId="plot-nis" />
          </>
        ) : null}
      </div>
    </div>
  );
}
