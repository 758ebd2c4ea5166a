// Auto-tune on the Tune page: the request that starts a study from an estimator card, the
// study view the panel polls (GET /api/tuning/{study}), and the pure steps between them.
import { api, type Schema } from "../api/client";
import type { ConfigValue } from "../forms/SchemaForm";
import type { Column } from "./EstimatorCard";

// the answers' shapes come from the API's OpenAPI document (api/routes/tuning.py)
export type TrialRow = Schema<"TrialOut">;
export type HistoryPoint = Schema<"HistoryPoint">;
export type ImportanceRow = Schema<"Importance">;
export type StudyView = Schema<"StudyView">;
export type StudyJob = Schema<"JobRow">;
export type StartRequest = Schema<"TuningStart">;
/** An objective a model offers: GET /api/models `objectives` (the backend reads the model's tuning declaration). */
export type ObjectiveOption = Schema<"ObjectiveInfo">;
export type ObjectiveKind = ObjectiveOption["kind"];

export interface StartForm {
  columnId: string;
  objective: ObjectiveKind;
  nTrials: number;
  spread: number;
  pareto: boolean;
  /** entries kept at the card's current value, e.g. "Q[1]" */
  fixed: string[];
}

/** The model's objectives the dataset allows (a truth-based one needs truth), in the server's order. */
export function objectivesFor(hasTruth: boolean, offered: readonly ObjectiveOption[] | undefined): ObjectiveOption[] {
  return (offered ?? []).filter((o) => hasTruth || !o.truth);
}

/** `wanted` when it is offered, else the first offered kind; null when none is. */
export function pickObjective(options: readonly ObjectiveOption[], wanted: ObjectiveKind): ObjectiveKind | null {
  return options.some((o) => o.kind === wanted) ? wanted : (options[0]?.kind ?? null);
}

/** The axis label of an objective's value (the server's `score`). */
export function scoreLabel(offered: readonly ObjectiveOption[] | undefined, kind: unknown): string {
  return offered?.find((o) => o.kind === kind)?.score ?? "objective [–]";
}

export const FINAL_STATES = new Set(["succeeded", "failed", "cancelled"]);

export interface Entry {
  /** the key the API's overrides use: "Q[1]" or "N" */
  key: string;
  label: string;
  value: number;
}

/**
 * The entries of a config that the study can search (what the server's space is made of):
 * positive numbers of diagonal covariances/weights and positive numeric fields; never x0.
 */
export function tunableEntries(config: ConfigValue, names: { states: string[]; outputs: string[] }): Entry[] {
  const out: Entry[] = [];
  for (const [field, v] of Object.entries(config)) {
    if (field === "estimator" || field === "x0") continue;
    if (typeof v === "number" && Number.isFinite(v) && v > 0) out.push({ key: field, label: field, value: v });
    if (!Array.isArray(v) || !v.every((x) => typeof x === "number")) continue;
    const vars = field === "R" ? names.outputs : v.length === names.states.length ? names.states : v.length === names.outputs.length ? names.outputs : [];
    (v as number[]).forEach((x, i) => {
      if (Number.isFinite(x) && x > 0) out.push({ key: `${field}[${i}]`, label: `${field} ${vars[i] ?? `#${i + 1}`}`, value: x });
    });
  }
  return out;
}

/** The POST /api/tuning body for a card and the panel's choices. */
export function startBody(
  form: StartForm,
  column: Column,
  dataset: string,
  model: string,
  entries: Entry[],
): StartRequest {
  const overrides: Record<string, { fixed: number }> = {};
  for (const e of entries) if (form.fixed.includes(e.key)) overrides[e.key] = { fixed: e.value };
  return {
    dataset,
    model,
    estimator: column.estimator,
    base: column.config,
    overrides,
    spread: form.spread,
    objective: { kind: form.objective, time_per_sample: form.pareto },
    n_trials: form.nTrials,
  };
}

/** x, trial values and running best for a log-y plot: non-positive values cannot be drawn. */
export function historySeries(history: HistoryPoint[]): [number[], (number | null)[], (number | null)[]] {
  const pos = (v: number) => (Number.isFinite(v) && v > 0 ? v : null);
  return [history.map((h) => h.number), history.map((h) => pos(h.value)), history.map((h) => pos(h.best))];
}

/** The running best of complete trials in trial order (what the history's `best` is). */
export function runningBest(trials: TrialRow[]): HistoryPoint[] {
  let best = Infinity;
  return trials
    .filter((t) => t.state === "COMPLETE" && t.value !== null && Number.isFinite(t.value))
    .sort((a, b) => a.number - b.number)
    .map((t) => {
      best = Math.min(best, t.value as number);
      return { number: t.number, value: t.value as number, best };
    });
}

/** Importances largest first (ties by name) with each bar's width in % of the largest. */
export function importanceBars(rows: ImportanceRow[]): (ImportanceRow & { width: number })[] {
  const sorted = [...rows].sort((a, b) => b.importance - a.importance || a.param.localeCompare(b.param));
  const top = sorted[0]?.importance ?? 0;
  return sorted.map((r) => ({ ...r, width: top > 0 ? (100 * r.importance) / top : 0 }));
}

/**
 * The card with the best config put into its settings: every key of the study's config
 * replaces the card's, keys the study does not know stay; another estimator type is refused.
 */
export function applyBest(column: Column, config: ConfigValue): Column {
  const est = config.estimator;
  if (typeof est === "string" && est !== column.estimator) {
    throw new Error(`estimator: the best config is for ${est}, the card runs ${column.estimator}`);
  }
  const next: ConfigValue = { ...column.config };
  for (const [k, v] of Object.entries(config)) next[k] = Array.isArray(v) ? [...v] : v;
  return { ...column, config: next };
}

/** "12 / 30 trials" with the state breakdown the count hides. */
export function progressText(view: StudyView): string {
  const target = view.n_trials_target ?? view.trials.length;
  const extra = (["PRUNED", "FAIL"] as const).filter((s) => view.counts[s]).map((s) => `${view.counts[s]} ${s === "FAIL" ? "failed" : "pruned"}`);
  return `${view.finished} / ${target} trials${extra.length ? ` (${extra.join(", ")})` : ""}`;
}

// ---- API calls (typed by the generated schema; answers read through the views above) ------

export async function startStudy(body: StartRequest): Promise<Schema<"TuningStarted">> {
  return api.post("/api/tuning", { body });
}

export async function fetchStudy(study: string, signal?: AbortSignal): Promise<StudyView> {
  return api.get("/api/tuning/{study}", { path: { study }, signal });
}

export async function cancelJob(jobId: string): Promise<void> {
  await api.post("/api/jobs/{job_id}/cancel", { path: { job_id: jobId } });
}
