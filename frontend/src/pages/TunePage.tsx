// The Tune page: a dataset, a model and one to four estimators side by side; every settings
// change re-runs the quick estimators and updates the plots and the metrics table in place.
// The whole page is a session (tune/session.ts) kept in the URL hash and in local storage.
import { memo, useCallback, useEffect, useMemo, useRef, useState } from "react";
import { api } from "../api/client";
import type { DatasetRow, ModelInfo } from "../api/views";
import { Empty, ErrorBox, Loading, errorText } from "../components/status";
import { TimeSeriesPlot } from "../plots/TimeSeriesPlot";
import { downloadText, fileName } from "../plots/download";
import { parseHash, useRoute } from "../router";
import { pushTiming } from "../tune/changes";
import { EstimatorCard, configFor, firstPresetId, type Column, type RunState } from "../tune/EstimatorCard";
import { MetricsTable } from "../tune/MetricsTable";
import { MonteCarloButton } from "../tune/MonteCarlo";
import { TuningPanel } from "../tune/TuningPanel";
import { presetsFromJobs, presetsFromTunings } from "../tune/presets";
import {
  STORAGE_KEY,
  TRANSIENT_FRACTION,
  decodeSession,
  encodeSession,
  loadStored,
  sessionHash,
  shouldPush,
  type PlotPrefs,
  type Session,
} from "../tune/session";
import {
  hasTruth,
  isParameterState,
  nisData,
  withoutBands,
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
/** a replaced history entry (a slider moving) is written this long after the last move */
const HASH_REST_MS = 200;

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

interface PlotProps {
  title: string;
  yLabel: string;
  views: RunView[];
  /** a fresh closure on every render: what it computes is named by testId (its variable) */
  compute: (views: RunView[]) => PlotData | null;
  testId: string;
  height?: number;
  prefs: PlotPrefs;
}

/** Props equal but for the compute closure, which is a function of testId and views only. */
function samePlot(a: PlotProps, b: PlotProps): boolean {
  return a.title === b.title && a.yLabel === b.yLabel && a.views === b.views && a.testId === b.testId &&
    a.height === b.height && a.prefs === b.prefs;
}

/** One Tune plot; memoised, so a render that changes no run (a busy flag, a slider of a card
 * whose answer is pending) leaves the plots alone. */
const Plot = memo(function Plot({ title, yLabel, views, compute, testId, height, prefs }: PlotProps) {
  const bands = prefs.bands !== false;
  // recompute only when the runs or the plot choices change, so a re-render never pushes the
  // same data again
  const pd = useMemo(() => {
    const raw = compute(views);
    const out = bands ? raw : withoutBands(raw);
    // records longer than three hours read better in hours
    const t = out?.data[0] ?? [];
    const last = t[t.length - 1];
    if (!out || last === null || last === undefined || last <= 3 * 3600) return out ? { ...out, xLabel: "time [s]" } : null;
    return { ...out, xLabel: "time [h]", data: [t.map((x) => (x === null ? null : x / 3600)), ...out.data.slice(1)] };
  }, [views, bands]); // eslint-disable-line react-hooks/exhaustive-deps
  // y from the data after the start-up transient (the first few % of the record)
  const yFrom = useMemo(() => {
    if (!prefs.skipTransient || !pd) return undefined;
    const t = pd.data[0].filter((x): x is number => x !== null);
    return t.length ? t[0] + TRANSIENT_FRACTION * (t[t.length - 1] - t[0]) : undefined;
  }, [pd, prefs.skipTransient]);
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
        syncKey="tune-time"
        yFrom={yFrom}
        downloads
      />
      {pd.note ? <p className="muted small plot-note">{pd.note}</p> : null}
    </div>
  );
}, samePlot);

let nextId = 1;

/** The session of the page's current state (card ids are the page's own, not the session's). */
function sessionOf(dataset: string, model: string, columns: Column[], plots: PlotPrefs): Session {
  return { v: 1, dataset, model, cards: columns.map(({ id: _id, ...c }) => c), plots };
}

/**
 * Write the hash. A new entry tells the router (Back then finds the route changed); a replaced
 * entry does not: a slider step then re-renders nothing beyond the card (the route's stale `s`
 * is never an entry Back returns to, since every push updates it).
 */
function writeHash(hash: string, push: boolean, tellRouter = push): boolean {
  if (hash === window.location.hash) return true;
  // the user went to another page: a write from this page's last render (or its pending
  // slider write) must not take them back
  if (parseHash(window.location.hash).page !== "tune") return false;
  if (push) window.history.pushState(null, "", hash);
  else window.history.replaceState(null, "", hash);
  if (tellRouter) window.dispatchEvent(new HashChangeEvent("hashchange"));
  return true;
}

/** A session write armed for when the slider rests (`write` runs it early). */
type ArmedWrite = { id: ReturnType<typeof setTimeout>; write: () => void };

function cancelWrite(timer: { current: ArmedWrite | null }) {
  if (timer.current) clearTimeout(timer.current.id);
  timer.current = null;
}

/** The `s` (session) parameter of a hash, null when it has none. */
const sessionParam = (hash: string) => parseHash(hash).params.get("s");

export function TunePage() {
  const q = useRoute().params;
  const datasets = useAsync((signal) => api.get("/api/datasets", { signal }), []);
  const models = useAsync((signal) => api.get("/api/models", { signal }), []);
  const estimators = useAsync((signal) => api.get("/api/estimators", { signal }), []);

  const examples = useAsync((signal) => api.get("/api/examples/jobs", { signal }), []);
  const dsList = datasets.data ?? [];
  const datasetName = q.get("dataset") ?? dsList.find((d) => !d.error)?.name ?? "";
  const ds = dsList.find((d) => d.name === datasetName);
  const modelName = q.get("model") ?? guessModel(ds, models.data ?? []) ?? "";
  const model = models.data?.find((m) => m.name === modelName);
  // only the estimators the server says this model supports (e.g. LS/RLS need a regressor)
  const supported = model?.estimators;
  const supportedKey = supported?.join(",");
  const ests = useMemo(
    () => (estimators.data ?? []).filter((e) => !supported || supported.includes(e.name)),
    [estimators.data, supportedKey], // eslint-disable-line react-hooks/exhaustive-deps
  );
  const tunings = useAsync(
    (signal) => (modelName ? api.get("/api/tunings", { query: { model: modelName }, signal }) : Promise.resolve([])),
    [modelName],
  );
  const presets = useMemo(
    () => [...presetsFromJobs(examples.data ?? []), ...presetsFromTunings(tunings.data ?? [])],
    [examples.data, tunings.data],
  );

  const [columns, setColumns] = useState<Column[]>([]);
  const [runs, setRuns] = useState<Record<string, RunState>>({});
  const [prefs, setPrefs] = useState<PlotPrefs>({});
  const [progress, setProgress] = useState<Record<string, string>>({});

  // ---- the session: URL hash and local storage --------------------------------------------
  const [pending, setPending] = useState<Session | null>(null);
  const [sessionError, setSessionError] = useState<string | null>(null);
  const builtFor = useRef<string>("");
  const lastWritten = useRef<string>("");
  const lastSession = useRef<Session | null>(null);
  const lastWriteAt = useRef(0);
  const replaceNext = useRef(false);
  const writeTimer = useRef<ArmedWrite | null>(null);
  const restored = useRef(false);
  // The `s` of the history entry the page's state belongs to (written by the page, or restored
  // from it). Back/Forward moves the browser to another entry before the page has restored it:
  // until then the state is the old entry's, and writing it (a pending slider write, a run's
  // answer re-rendering) would overwrite the entry just arrived at.
  const entryS = useRef<string | null>(null);
  const pendingS = useRef<string | null>(null);
  /** the browser is on another Tune entry than the page's state is of */
  const movedAway = () => parseHash(window.location.hash).page === "tune" && sessionParam(window.location.hash) !== entryS.current;
  // every route change (a history step fires hashchange even when `s` is the route's old one);
  // the URL is read live: a replacement written since the event is the page's own
  useEffect(() => {
    const sNow = sessionParam(window.location.hash);
    if (sNow) {
      restored.current = true;
      if (sNow === entryS.current) return; // the entry the page's state is of
      if (sNow === lastWritten.current) {
        entryS.current = sNow; // our own write
        return;
      }
      const d = decodeSession(sNow);
      if (d.session) {
        pendingS.current = sNow;
        setPending(d.session);
        setSessionError(null);
      } else {
        entryS.current = sNow; // unreadable: the page starts afresh on this entry
        setSessionError(d.error);
      }
      return;
    }
    entryS.current = null; // an entry without a session: the writer fills it in
    // no session in the URL: the last one of this browser, unless the link names a dataset
    if (!restored.current && !q.get("dataset")) {
      restored.current = true;
      const stored = loadStored(globalThis.localStorage);
      if (stored) writeHash(sessionHash(stored), false, true);
    }
    restored.current = true;
  }, [q]); // eslint-disable-line react-hooks/exhaustive-deps

  // cards from a session (a link, Back/Forward, a reload), else one EKF (or the first quick
  // estimator) whenever the model changes, on the first preset for it (job files' tunings first)
  const presetsReady = !examples.loading;
  useEffect(() => {
    if (!model || !ests.length || !presetsReady) return;
    if (pending) {
      if (pending.model === model.name && pending.dataset === datasetName) {
        setColumns((old) =>
          pending.cards.map((c, i) => ({ ...c, id: old[i] && old[i].estimator === c.estimator ? old[i].id : `c${nextId++}` })),
        );
        setPrefs(pending.plots);
        builtFor.current = model.name;
        lastSession.current = pending;
        lastWritten.current = encodeSession(pending);
        lastWriteAt.current = performance.now();
      }
      entryS.current = pendingS.current;
      cancelWrite(writeTimer); // a replacement armed for the entry left behind is not this one's
      setPending(null);
      return;
    }
    if (builtFor.current === model.name) return;
    builtFor.current = model.name;
    const first = ests.find((e) => e.name === "ekf") ?? ests.find((e) => e.quick) ?? ests[0];
    setColumns([{ id: `c${nextId++}`, estimator: first.name, config: configFor(first, model, presets), color: COLORS[0], preset: firstPresetId(first, model, presets) }]);
    setRuns({});
  }, [model?.name, ests.length, presetsReady, pending]); // eslint-disable-line react-hooks/exhaustive-deps

  // every state change is written to the hash (a new history entry for a step of the user's,
  // the same entry while a slider moves) and to local storage
  useEffect(() => {
    if (pending || !columns.length || !modelName || builtFor.current !== modelName) return;
    if (movedAway()) {
      // the restore of the entry arrived at is on its way; a write armed for the old one is void
      cancelWrite(writeTimer);
      return;
    }
    const sess = sessionOf(datasetName, modelName, columns, prefs);
    const enc = encodeSession(sess);
    if (enc === lastWritten.current && window.location.hash.includes(enc)) return;
    const now = performance.now();
    const first = lastSession.current === null;
    const push = !first && !replaceNext.current && shouldPush(lastSession.current!, sess, now - lastWriteAt.current);
    replaceNext.current = false;
    lastWritten.current = enc;
    lastSession.current = sess;
    lastWriteAt.current = now;
    const armedOn = entryS.current;
    const write = () => {
      writeTimer.current = null;
      // armed for an entry the browser has since left (Back/Forward; the page may have restored
      // the new one already): that write would put the old state on it
      const url = window.location.hash;
      if (parseHash(url).page === "tune" && (sessionParam(url) !== armedOn || entryS.current !== armedOn)) return;
      const hash = sessionHash(sess);
      if (writeHash(hash, push)) entryS.current = sessionParam(hash);
      try {
        globalThis.localStorage?.setItem(STORAGE_KEY, enc);
      } catch (e) {
        setSessionError(`session: not kept in this browser's storage (${e instanceof Error ? e.message : String(e)}); the link still holds it`);
      }
    };
    cancelWrite(writeTimer);
    // the first and every new entry are written at once; a replaced one (a slider moving) once
    // the slider rests: replaceState of the long session URL and the storage write cost ≈ 15 ms
    // a step
    if (push || first) write();
    else writeTimer.current = { id: setTimeout(write, HASH_REST_MS), write };
  }, [datasetName, modelName, columns, prefs, pending]);
  // leaving the page writes a pending replacement at once
  useEffect(() => () => writeTimer.current?.write(), []);

  /** Another dataset or model: a history step; a model change starts its cards afresh. */
  const navigate = (dataset: string, nextModel: string | null) => {
    const guessed = nextModel ?? guessModel(dsList.find((d) => d.name === dataset), models.data ?? []) ?? "";
    if (guessed && guessed === modelName && columns.length) {
      replaceNext.current = true; // this push is the step; the writer's echo replaces it
      const hash = sessionHash(sessionOf(dataset, guessed, columns, prefs));
      if (writeHash(hash, true)) entryS.current = sessionParam(hash);
      return;
    }
    replaceNext.current = true;
    const qs = new URLSearchParams({ dataset, ...(guessed ? { model: guessed } : {}) });
    entryS.current = null;
    window.history.pushState(null, "", `#/tune?${qs.toString()}`);
    window.dispatchEvent(new HashChangeEvent("hashchange"));
  };

  // a new card scrolls into view
  const scrollTo = useRef<string | null>(null);
  useEffect(() => {
    const id = scrollTo.current;
    if (!id) return;
    scrollTo.current = null;
    document.querySelector(`[data-card-id="${id}"]`)?.scrollIntoView({ block: "nearest", behavior: "smooth" });
  }, [columns]);

  // the plots' pixel width decides how many points the API sends back: one per pixel of the
  // two-column plots (the `.plots.two` grid of styles.css from 1300 px on), so a slider step
  // parses and draws half the points it did with the whole column's width
  const [mainEl, setMainEl] = useState<HTMLDivElement | null>(null);
  const [width, setWidth] = useState(0);
  useEffect(() => {
    const el = mainEl;
    if (!el) return;
    const measure = () => {
      const cols = globalThis.matchMedia?.("(min-width: 1300px)").matches ? 2 : 1;
      setWidth(Math.min(2000, Math.max(200, Math.round(el.clientWidth / cols / 50) * 50)));
    };
    measure();
    const ro = new ResizeObserver(measure);
    ro.observe(el);
    return () => ro.disconnect();
  }, [mainEl]);

  const onRunState = useCallback((id: string, s: Partial<RunState>) => {
    setRuns((prev) => {
      const old = prev[id] ?? { busy: false };
      const next: RunState = { ...old, ...s };
      if (s.result) {
        next.previous = old.result;
        next.timings = pushTiming(old.timings, s.result.metrics.time_per_sample_s);
      }
      return { ...prev, [id]: next };
    });
    // a card's first result is its baseline until one is pinned
    if (s.result) {
      const r = s.result;
      // the same array when no card takes it: a run's answer alone is no session change
      const takes = (c: Column) => c.id === id && !c.baseline && r.estimator === c.estimator;
      setColumns((cs) => (cs.some(takes)
        ? cs.map((c) => (takes(c) ? { ...c, baseline: { metrics: r.metrics, pinned: false, at: new Date().toISOString() } } : c))
        : cs));
    }
  }, []);
  const onProgress = useCallback((id: string, text: string | null) => {
    setProgress((p) => {
      if ((p[id] ?? null) === text) return p;
      const next = { ...p };
      if (text === null) delete next[id];
      else next[id] = text;
      return next;
    });
  }, []);

  // the cards' callbacks are stable (the cards are memoised): they read the latest state here
  const runsRef = useRef(runs);
  runsRef.current = runs;
  const columnsRef = useRef(columns);
  columnsRef.current = columns;
  const onCardChange = useCallback((nc: Column) => {
    const old = columnsRef.current.find((x) => x.id === nc.id);
    // another estimator type starts afresh: no stale result, no "change" against it
    if (old && nc.estimator !== old.estimator) setRuns((r) => ({ ...r, [nc.id]: { busy: false } }));
    setColumns((cs) => cs.map((x) => (x.id === nc.id ? nc : x)));
  }, []);
  const onCardPin = useCallback((id: string) => {
    const r = runsRef.current[id]?.result;
    if (!r) return;
    setColumns((cs) => cs.map((c) => (c.id === id
      ? { ...c, baseline: { metrics: r.metrics, pinned: true, at: new Date().toISOString() } }
      : c)));
  }, []);
  const onCardRemove = useCallback((id: string) => setColumns((cs) => cs.filter((x) => x.id !== id)), []);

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
  // the plots leave out the cards switched off there (the table keeps every card)
  const hiddenKey = columns.map((c) => (c.hidden ? "1" : "0")).join("");
  const plotViews = useMemo(() => views.filter((v) => !columns.find((c) => c.id === v.id)?.hidden), [views, hiddenKey]); // eslint-disable-line react-hooks/exhaustive-deps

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
  const rmseVariable = prefs.rmseVar || plain.find((s) => s.name.toLowerCase() === "soc")?.name || plain[0]?.name || "";
  const setCol = (nc: Column) => setColumns((cs) => cs.map((x) => (x.id === nc.id ? nc : x)));
  const failed = columns.map((c, i) => ({ c, i, e: runs[c.id]?.error })).filter((x) => x.e);
  const progressLines = Object.entries(progress).map(([id, text]) => `card ${columns.findIndex((c) => c.id === id) + 1}: ${text}`);

  const addCard = () => {
    if (!model) return;
    const used = new Set(columns.map((c) => c.color));
    const est = ests.find((e) => e.quick && !columns.some((c) => c.estimator === e.name)) ?? ests.find((e) => e.quick) ?? ests[0];
    const id = `c${nextId++}`;
    scrollTo.current = id;
    setColumns((cs) => [
      ...cs,
      { id, estimator: est.name, config: configFor(est, model, presets), color: COLORS.find((x) => !used.has(x)) ?? COLORS[0], preset: firstPresetId(est, model, presets) },
    ]);
  };
  const jobCard = columns.findIndex((c) => runs[c.id]?.jobOnly);
  const runAsJob = () => {
    const card = document.querySelector(`[data-card-id="${columns[jobCard]?.id}"]`);
    card?.scrollIntoView({ block: "nearest", behavior: "smooth" });
    card?.querySelector<HTMLButtonElement>(".slow-run button")?.click();
  };
  const autoTune = () => {
    const panel = document.querySelector('[data-testid="tuning-panel"]');
    panel?.scrollIntoView({ block: "start", behavior: "smooth" });
    panel?.querySelector<HTMLElement>("select, button")?.focus({ preventScroll: true });
  };
  const downloadSession = () => {
    const doc = {
      format: "estune-tune-session",
      saved_at: new Date().toISOString(),
      url: window.location.href,
      session: sessionOf(datasetName, modelName, columns, prefs),
      cards: columns.map((c, i) => {
        const st = runs[c.id];
        const r = st?.result;
        return { card: i + 1, estimator: c.estimator, config: c.config, error: st?.error ? errorText(st.error) : null,
          result: r ? { metrics: r.metrics, samples: r.samples, dataset_checksum: r.dataset_checksum, config: r.config, traces: r.traces } : null };
      }),
    };
    downloadText(fileName(`tune-session-${datasetName}-${modelName}`, "json"), JSON.stringify(doc, null, 1), "application/json");
  };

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
        {model ? (
          <div className="tune-actions panel" role="toolbar" aria-label="Main actions">
            <button type="button" className="secondary" disabled={columns.length >= MAX_COLUMNS} onClick={addCard}>
              Add estimator ({columns.length}/{MAX_COLUMNS})
            </button>
            <MonteCarloButton model={model.name} columns={columns} examples={examples.data ?? []} dataset={ds} />
            <button type="button" className="secondary" onClick={autoTune}>Auto-tune…</button>
            <button type="button" className="secondary" disabled={jobCard < 0} onClick={runAsJob}
              title={jobCard < 0 ? "every card runs live (quick runs); settings too slow for that run as a job" : `run card ${jobCard + 1} as a job`}>
              {jobCard < 0 ? "Run as job" : `Run card ${jobCard + 1} as job`}
            </button>
          </div>
        ) : null}
        <section className="panel picker">
          <label htmlFor="tune-dataset">Dataset</label>
          <select id="tune-dataset" value={datasetName} onChange={(e) => navigate(e.target.value, null)}
            title={ds ? `${ds.name} (${ds.source}${ds.samples ? `, ${ds.samples} samples` : ""})` : undefined}>
            {dsList.map((d) => (
              <option key={d.name} value={d.name} disabled={Boolean(d.error)}>
                {d.name} ({d.source}{d.samples ? `, ${d.samples} samples` : ""})
              </option>
            ))}
          </select>
          <label htmlFor="tune-model">Model</label>
          <select id="tune-model" value={modelName} onChange={(e) => navigate(datasetName, e.target.value)} title={model ? model.title || model.name : undefined}>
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
                onProgress={onProgress}
                onPin={onCardPin}
                onChange={onCardChange}
                onRemove={onCardRemove}
              />
            ))}
            <TuningPanel columns={columns} model={model} dataset={datasetName} hasTruth={Boolean(ds?.has_truth)} onApply={setCol} />
          </>
        )}
      </aside>
      <div className="tune-main" ref={setMainEl}>
        <div className="run-status" aria-live="polite" data-testid="run-status">
          {busy ? <span className="busy"><span className="spinner" aria-hidden="true" /> running…</span> : null}
          {!busy && views.length && anyElapsed ? <span>last run {lastMs.toFixed(0)} ms (request to answer)</span> : null}
          {ds ? <span>{ds.samples} samples{ds.dt ? ` at ${ds.dt} s` : ""}{ds.has_truth ? ", with ground truth" : ", no ground truth"}</span> : null}
          {progressLines.map((l) => (
            <span key={l} className="busy" data-testid="slow-progress"><span className="spinner" aria-hidden="true" /> {l}</span>
          ))}
          <span className="run-status-actions">
            <button type="button" className="link small" onClick={downloadSession} disabled={!columns.length} data-testid="download-session">Download this session</button>
          </span>
        </div>
        {sessionError ? <div className="field-error" role="alert" data-testid="session-error">{sessionError}</div> : null}
        {failed.length ? (
          <div className="panel run-errors" role="alert" data-testid="run-errors">
            {failed.map(({ c, i, e }) => (
              <p key={c.id} className="field-error">Card {i + 1} ({c.estimator.toUpperCase()}) failed: {errorText(e)}</p>
            ))}
          </div>
        ) : null}
        {model && views.length ? (
          <div className="plot-choices small" role="group" aria-label="Plot choices">
            {columns.map((c, i) => (
              <label key={c.id} className="check">
                <input type="checkbox" checked={!c.hidden} onChange={(e) => setCol({ ...c, hidden: !e.target.checked })} />{" "}
                <span className="swatch" style={{ background: c.color }} aria-hidden="true" />{i + 1} {c.estimator.toUpperCase()}
              </label>
            ))}
            <label className="check">
              <input type="checkbox" checked={prefs.bands !== false} onChange={(e) => setPrefs((p) => ({ ...p, bands: e.target.checked }))} /> ±2σ bands
            </label>
            <label className="check" title={`y ranges from the data after the first ${100 * TRANSIENT_FRACTION} % of the record`}>
              <input type="checkbox" checked={Boolean(prefs.skipTransient)} onChange={(e) => setPrefs((p) => ({ ...p, skipTransient: e.target.checked }))} /> autoscale past the start-up transient
            </label>
            <span className="muted">drag on a plot to zoom all of them, double-click to reset</span>
          </div>
        ) : null}
        {model && !views.length ? (
          busy ? <Loading what="the first run" /> : columns.some((c) => runs[c.id]?.jobOnly) ? (
            <Empty title="These settings run as jobs">Press “Run as a job” on a card on the left (or in the bar above it): its progress and the estimate, growing while the job runs, show in that card; the plots here fill when it finishes.</Empty>
          ) : failed.length ? null : (
            <Empty title="No result yet">Change a setting on the left to run the estimators.</Empty>
          )
        ) : null}
        {model && views.length ? (
          <>
            <MetricsTable columns={columns} runs={runs} views={views} units={units} />
            <h2>States</h2>
            <div className="plots two">
              {plain.map((s) => (
                <Plot key={s.name} title={`${s.name}: estimate${prefs.bands !== false ? " ±2σ" : ""}${hasTruth(plotViews, s.name) ? " vs truth" : ""}`} yLabel={`${s.name} [${s.unit || "–"}]`} views={plotViews} prefs={prefs} compute={(v) => stateData(v, s.name)} testId={`plot-state-${s.name}`} />
              ))}
            </div>
            {hasRole("measurement") || hasRole("residual") ? <h2>Outputs and residuals</h2> : null}
            <div className="plots two">
              {/* an output that is a state is already drawn, with its measurements, above */}
              {model.outputs.filter((o) => !model.states.some((s) => s.name === o.name)).map((o) => (
                <Plot key={`o-${o.name}`} title={`${o.name}: measured and h(x̂)`} yLabel={`${o.name} [${o.unit || "–"}]`} views={plotViews} prefs={prefs} compute={(v) => outputData(v, o.name)} testId={`plot-output-${o.name}`} />
              ))}
              {model.outputs.map((o) => (
                <Plot key={`r-${o.name}`} title={`${o.name} residual z − h(x̂)`} yLabel={`residual [${o.unit || "–"}]`} views={plotViews} prefs={prefs} compute={(v) => residualData(v, o.name)} testId={`plot-residual-${o.name}`} />
              ))}
            </div>
            {withTruth ? (
              <>
                <h2>
                  RMSE(t) in dB of{" "}
                  <select aria-label="State for RMSE(t)" value={rmseVariable} onChange={(e) => setPrefs((p) => ({ ...p, rmseVar: e.target.value }))}>
                    {model.states.map((s) => (
                      <option key={s.name} value={s.name}>{s.name}</option>
                    ))}
                  </select>
                </h2>
                <Plot
                  key={rmseVariable}
                  title={`RMSE(t) of ${rmseVariable} (one realisation: |x̂ − x|, 20·log10)`}
                  yLabel={`dB re 1 ${units[rmseVariable] || "unit"}`}
                  views={plotViews} prefs={prefs} compute={(v) => rmseDbData(v, rmseVariable)}
                  testId="plot-rmse-db"
                />
              </>
            ) : null}
            {params.length ? (
              <>
                <h2>Parameter estimates</h2>
                <div className="plots two">
                  {params.map((s) => (
                    <Plot key={s.name} title={`${s.name}: estimate${prefs.bands !== false ? " ±2σ" : ""}${hasTruth(plotViews, s.name) ? " vs truth" : ""}`} yLabel={`${s.name} [${s.unit || "–"}]`} views={plotViews} prefs={prefs} compute={(v) => stateData(v, s.name)} testId={`plot-param-${s.name}`} />
                  ))}
                </div>
              </>
            ) : null}
            {hasRole("nis") ? <h2>Consistency: NIS</h2> : null}
            <Plot title="Normalised innovation squared with the 95 % χ² band" yLabel="NIS [–]" views={plotViews} prefs={prefs} compute={(v) => nisData(v, model.outputs.length)} testId="plot-nis" />
          </>
        ) : null}
      </div>
    </div>
  );
}
