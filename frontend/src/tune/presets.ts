// Starting points for the forms: the tunings in the repository's job files (the thesis's
// published ones among them), the best stored tunings, and a neutral default derived from the
// model's nominal scales.
import type { ExampleJob, Tuning, VarInfo } from "../api/views";
import type { FieldDescriptor } from "../forms/schema";
import { initialValue } from "../forms/schema";

export interface Preset {
  id: string;
  title: string;
  /** where the numbers come from */
  source: string;
  model: string;
  estimator: string;
  config: Record<string, unknown>;
}

/**
 * Presets from the repository's job files: every estimator entry of a job on this model (the
 * thesis tunings live there). Entries with `match_noise` are skipped: their R is set by the job
 * runner from each simulated dataset's noise, so the file's R is only a placeholder.
 * Reproductions of published tables come first, so a new column starts from a thesis tuning.
 */
export function presetsFromJobs(jobs: ExampleJob[]): Preset[] {
  const out: Preset[] = [];
  const reproducing = (j: ExampleJob) => (j.reproduces?.length ? 0 : 1);
  for (const j of [...jobs].sort((a, b) => reproducing(a) - reproducing(b))) {
    if (j.error || !j.model) continue;
    const rawEntries = ((j.spec?.estimators as Record<string, unknown>[] | undefined) ?? []);
    const x0 = (j.spec?.x0 as { fixed?: number[] } | undefined)?.fixed;
    (j.estimators ?? []).forEach((e, i) => {
      if (rawEntries[i]?.match_noise) return;
      out.push({
        id: `job:${j.name}:${i}`,
        title: `${e.label} — ${j.name}${j.reproduces?.length ? ` (${j.reproduces.join(", ")})` : ""}`,
        source: `${j.file}: ${j.title ?? ""}`,
        model: j.model!,
        estimator: e.estimator,
        config: { ...(x0 && !("x0" in e.config) ? { x0 } : {}), ...e.config, estimator: e.estimator },
      });
    });
  }
  return out;
}

/** Mean of a tuning's stored ARMSE values (lower is better), or +∞ when it has none. */
export function tuningScore(t: Tuning): number {
  const vals = Object.values(t.metrics?.armse ?? {}).filter((v): v is number => typeof v === "number" && Number.isFinite(v));
  return vals.length ? vals.reduce((a, b) => a + b, 0) / vals.length : Number.POSITIVE_INFINITY;
}

/** Stored tunings as presets, best (lowest mean ARMSE) first. */
export function presetsFromTunings(tunings: Tuning[]): Preset[] {
  return [...tunings]
    .sort((a, b) => tuningScore(a) - tuningScore(b) || a.name.localeCompare(b.name))
    .map((t) => ({
      id: `tuning:${t.id}`,
      title: `saved: ${t.name}`,
      source: `stored tuning${t.dataset ? ` on ${t.dataset}` : ""}, ${t.created_at}`,
      model: t.model,
      estimator: t.estimator,
      config: { ...t.config },
    }));
}

export function presetsFor(model: string, estimator: string, all: Preset[]): Preset[] {
  return all.filter((p) => p.model === model && p.estimator === estimator);
}

/** What the neutral defaults read of a model: its states' and outputs' nominal scales. */
export type ModelNominals = { states: Pick<VarInfo, "nominal">[]; outputs: Pick<VarInfo, "nominal">[] };

/**
 * A neutral starting configuration: P0 = (0.1·nominal)², Q = (1e-3·nominal)² per state,
 * R = (0.01·nominal)² per output; other fields take their schema defaults.
 */
export function defaultConfig(estimator: string, fields: FieldDescriptor[], model: ModelNominals): Record<string, unknown> {
  const cfg: Record<string, unknown> = { estimator };
  const nominal = (v: Pick<VarInfo, "nominal">) => Math.abs(v.nominal ?? 1) || 1;
  const sq = (x: number) => Number((x * x).toPrecision(3));
  for (const f of fields) {
    if (f.kind === "matrix" && f.default === undefined) {
      if (f.dim === "outputs") cfg[f.name] = model.outputs.map((v) => sq(0.01 * nominal(v)));
      else if (f.name.toUpperCase().startsWith("Q") && f.dim === "states") cfg[f.name] = model.states.map((v) => sq(1e-3 * nominal(v)));
      else if (f.dim === "states") cfg[f.name] = model.states.map((v) => sq(0.1 * nominal(v)));
      else cfg[f.name] = initialValue(f, undefined);
    } else if (f.default !== undefined) {
      cfg[f.name] = f.default;
    } else if (f.required) {
      const n = f.dim === "states" ? model.states.length : f.dim === "outputs" ? model.outputs.length : undefined;
      cfg[f.name] = initialValue(f, n);
    }
  }
  return cfg;
}
