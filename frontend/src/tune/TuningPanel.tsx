// "Auto-tune": start an Optuna study from one estimator card's current settings, follow its
// trials live (objective history with the running best, parameter importances, the Pareto
// front of accuracy against time per sample), cancel it, and put the best config into the card.
import { useEffect, useMemo, useRef, useState } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import "./tuning.css";
import type { ModelInfo } from "../api/views";
import { Scatter } from "../compare/Scatter";
import { errorText } from "../components/status";
import { fmt } from "../forms/logscale";
import { fmtTick } from "../plots/TimeSeriesPlot";
import type { Column } from "./EstimatorCard";
import {
  FINAL_STATES,
  applyBest,
  cancelJob,
  fetchStudy,
  historySeries,
  importanceBars,
  objectivesFor,
  pickObjective,
  progressText,
  scoreLabel,
  startBody,
  startStudy,
  tunableEntries,
  type ObjectiveKind,
  type StudyView,
} from "./tuning";

const POLL_MS = 1000;

interface Props {
  columns: Column[];
  model: ModelInfo;
  dataset: string;
  hasTruth: boolean;
  onApply: (column: Column) => void;
}

/** Polls the study every second while its job runs; one last read once it is final. */
function useStudy(study: string | null): { view: StudyView | null; error: unknown } {
  const [view, setView] = useState<StudyView | null>(null);
  const [error, setError] = useState<unknown>(null);
  useEffect(() => {
    setView(null);
    setError(null);
    if (!study) return;
    const ctl = new AbortController();
    let timer: ReturnType<typeof setTimeout> | undefined;
    const tick = async () => {
      try {
        const v = await fetchStudy(study, ctl.signal);
        setView(v);
        setError(null);
        if (v.job && FINAL_STATES.has(v.job.status)) return;
      } catch (e) {
        if (ctl.signal.aborted) return;
        setError(e); // keep polling: a transient failure should not end the view
      }
      timer = setTimeout(() => void tick(), POLL_MS);
    };
    void tick();
    return () => {
      ctl.abort();
      if (timer) clearTimeout(timer);
    };
  }, [study]);
  return { view, error };
}

function HistoryPlot({ view, yLabel }: { view: StudyView; yLabel: string }) {
  const el = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  const data = useMemo(() => historySeries(view.history), [view.history]);
  useEffect(() => {
    if (!el.current) return;
    const opts: uPlot.Options = {
      width: Math.max(240, el.current.clientWidth),
      height: 200,
      title: "Objective per trial",
      scales: { x: { time: false }, y: { distr: 3 } },
      series: [
        { label: "trial" },
        { label: "trial value", stroke: "#9aa5b5", width: 0, points: { show: true, size: 5, stroke: "#6b7a90", fill: "#9aa5b5" }, paths: () => null },
        { label: "best so far", stroke: "#d62728", width: 2 },
      ],
      axes: [
        // log axes hand over null splits for ticks they leave out
        { label: "trial number [–]", values: (_u, s) => s.map((v) => (v !== null && Number.isInteger(v) ? String(v) : "")) },
        { label: yLabel, size: 60, values: (_u, s) => s.map((v) => (v === null || v === undefined ? "" : fmtTick(v))) },
      ],
      legend: { live: false },
    };
    plot.current = new uPlot(opts, data as uPlot.AlignedData, el.current);
    return () => {
      plot.current?.destroy();
      plot.current = null;
    };
  }, [yLabel]); // eslint-disable-line react-hooks/exhaustive-deps
  useEffect(() => {
    plot.current?.setData(data as uPlot.AlignedData);
  }, [data]);
  return <div ref={el} data-testid="tuning-history" data-points={view.history.length} />;
}

export function TuningPanel({ columns, model, dataset, hasTruth, onApply }: Props) {
  const [columnId, setColumnId] = useState(columns[0]?.id ?? "");
  const column = columns.find((c) => c.id === columnId) ?? columns[0];
  // what the model declares (GET /api/models `objectives`), less those needing truth the data lacks
  const objectives = objectivesFor(hasTruth, model.objectives);
  const [objective, setObjective] = useState<ObjectiveKind>(hasTruth ? "armse" : "residual_rmse");
  const kind = pickObjective(objectives, objective);
  const [nTrials, setNTrials] = useState(30);
  const [spread, setSpread] = useState(100);
  const [pareto, setPareto] = useState(false);
  const [fixed, setFixed] = useState<string[]>([]);
  const [study, setStudy] = useState<string | null>(null);
  const [studyColumn, setStudyColumn] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  const [startError, setStartError] = useState<unknown>(null);
  const [applied, setApplied] = useState<number | null>(null);
  const { view, error } = useStudy(study);
  // a study belongs to the data and model it was started on
  useEffect(() => {
    setStudy(null);
    setApplied(null);
  }, [dataset, model.name]);

  const names = useMemo(() => ({ states: model.states.map((s) => s.name), outputs: model.outputs.map((o) => o.name) }), [model]);
  const entries = useMemo(() => (column ? tunableEntries(column.config, names) : []), [column, names]);
  const labels = useMemo(() => new Map(entries.map((e) => [e.key, e.label])), [entries]);
  if (!column) return null;

  const running = Boolean(view?.job && !FINAL_STATES.has(view.job.status)) || (study !== null && !view);
  const target = view?.n_trials_target ?? nTrials;
  const axis = scoreLabel(model.objectives, view?.objective?.kind ?? kind);
  const studyCard = columns.find((c) => c.id === studyColumn);

  const start = async () => {
    setBusy(true);
    setStartError(null);
    setApplied(null);
    try {
      if (!kind) return;
      const body = startBody({ columnId: column.id, objective: kind, nTrials, spread, pareto, fixed }, column, dataset, model.name, entries);
      const res = await startStudy(body);
      setStudyColumn(column.id);
      setStudy(res.study);
    } catch (e) {
      setStartError(e);
    } finally {
      setBusy(false);
    }
  };

  const apply = () => {
    if (!view?.best?.config || !studyCard) return;
    try {
      onApply(applyBest(studyCard, view.best.config));
      setApplied(view.best.number);
    } catch (e) {
      setStartError(e);
    }
  };

  return (
    <section className="panel tuning-panel" aria-label="Auto-tune" data-testid="tuning-panel">
      <h3>Auto-tune</h3>
      <p className="muted small">
        Searches the card's covariances log-uniformly around its current values (an Optuna study run as a job); trial 0 is the current setting.
      </p>
      <div className="picker">
        {columns.length > 1 ? (
          <>
            <label htmlFor="tune-auto-card">Card</label>
            <select id="tune-auto-card" value={column.id} onChange={(e) => { setColumnId(e.target.value); setFixed([]); }}>
              {columns.map((c, i) => (
                <option key={c.id} value={c.id}>{i + 1} {c.estimator.toUpperCase()}</option>
              ))}
            </select>
          </>
        ) : null}
        <label htmlFor="tune-auto-objective">Objective</label>
        <select id="tune-auto-objective" value={kind ?? ""} onChange={(e) => setObjective(e.target.value as ObjectiveKind)}>
          {objectives.map((o) => (
            <option key={o.kind} value={o.kind}>{o.title}</option>
          ))}
        </select>
        <label htmlFor="tune-auto-trials">Trials</label>
        <input id="tune-auto-trials" type="number" min={1} max={5000} step={1} value={nTrials}
          onChange={(e) => setNTrials(Math.max(1, Math.round(Number(e.target.value) || 1)))} />
        <label htmlFor="tune-auto-spread">Range</label>
        <select id="tune-auto-spread" value={spread} onChange={(e) => setSpread(Number(e.target.value))}>
          {[10, 100, 1000, 10000].map((s) => (
            <option key={s} value={s}>×÷ {s}</option>
          ))}
        </select>
      </div>
      <label className="small">
        <input type="checkbox" checked={pareto} onChange={(e) => setPareto(e.target.checked)} /> also minimise time per sample (Pareto front)
      </label>
      <details className="small">
        <summary>Keep entries fixed ({fixed.length} of {entries.length})</summary>
        <div className="tuning-fixed">
          {entries.map((e) => (
            <label key={e.key} title={`${e.key} = ${fmt(e.value)}`}>
              <input type="checkbox" checked={fixed.includes(e.key)}
                onChange={(ev) => setFixed((f) => (ev.target.checked ? [...f, e.key] : f.filter((k) => k !== e.key)))} />{" "}
              {e.label} <span className="muted">{fmt(e.value)}</span>
            </label>
          ))}
        </div>
      </details>
      <div className="tuning-actions">
        <button type="button" onClick={() => void start()} disabled={busy || running || !dataset || !kind}>
          {busy ? "Starting…" : `Auto-tune card ${columns.indexOf(column) + 1}`}
        </button>
        {running && view?.job ? (
          <button type="button" className="secondary" disabled={Boolean(view.job.cancel_requested)} onClick={() => void cancelJob(view.job!.id).catch(setStartError)}>
            {view.job.cancel_requested ? "Cancelling…" : "Cancel"}
          </button>
        ) : null}
      </div>
      {startError ? <div className="field-error" role="alert">{errorText(startError)}</div> : null}
      {study ? (
        <div className="tuning-study" aria-live="polite">
          {!view && !error ? <p className="muted small"><span className="spinner" aria-hidden="true" /> waiting for the study…</p> : null}
          {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
          {view ? (
            <>
              <div className="small">
                <span className={`badge ${view.job?.status ?? ""}`}>{view.job?.status ?? "no job"}</span>{" "}
                <span data-testid="tuning-progress">{progressText(view)}</span>
              </div>
              <div className="muted small" data-testid="tuning-study" data-study={view.study}>
                study {view.study}
                {view.job ? <> · <a href={`#/jobs?job=${view.job.id}`}>job and report</a></> : null}
              </div>
              <progress max={target} value={view.finished} aria-label="Trials finished" />
              {view.job?.error ? <div className="field-error" role="alert">{view.job.error}</div> : null}
              {view.history.length ? (
                <HistoryPlot view={view} yLabel={axis} />
              ) : (
                <p className="muted small">No complete trial yet{running ? " (the first one also builds the filter)" : ""}.</p>
              )}
              {view.best ? (
                <div className="tuning-best">
                  <span className="small">
                    best: trial {view.best.number}, <strong data-testid="tuning-best-value">{fmt(view.best.value)}</strong>
                    {view.best.time_per_sample_s ? <span className="muted"> ({fmt(view.best.time_per_sample_s * 1e6)} µs/sample)</span> : null}
                  </span>
                  <button type="button" onClick={apply} disabled={!view.best.config || !studyCard}
                    title={view.best.config ? "Put the best config into the card's sliders" : view.best.config_reason ?? ""}>
                    Apply best to card {studyCard ? columns.indexOf(studyCard) + 1 : "?"}
                  </button>
                  {applied !== null ? <span className="small" role="status">applied trial {applied}</span> : null}
                </div>
              ) : null}
              <h4>Parameter importance</h4>
              {view.importances.available ? (
                <ol className="tuning-importance" data-testid="tuning-importance">
                  {importanceBars(view.importances.values).map((r) => (
                    <li key={r.param}>
                      <span className="name" title={r.param}>{labels.get(r.param) ?? r.param}</span>
                      <span className="bar" style={{ width: `${r.width}%` }} aria-hidden="true" />
                      <span className="num">{(100 * r.importance).toFixed(0)} %</span>
                    </li>
                  ))}
                </ol>
              ) : (
                <p className="muted small">{view.importances.reason}</p>
              )}
              {view.pareto ? (
                <>
                  <h4>Pareto front</h4>
                  <Scatter
                    title="Accuracy against time per sample"
                    xLabel="time per sample [s]"
                    yLabel={axis}
                    points={view.pareto.map((t) => ({
                      x: t.time_per_sample_s ?? NaN,
                      y: t.value ?? NaN,
                      label: `trial ${t.number}`,
                      color: "#1f77b4",
                      best: t.number === view.best?.number,
                    }))}
                  />
                </>
              ) : null}
            </>
          ) : null}
        </div>
      ) : null}
    </section>
  );
}
