// "Run Monte Carlo": submit the model's ARMSE experiment (a job file with several realisations)
// with the estimators and settings of the Tune page, then follow it on the Jobs page.
import { useState } from "react";
import { api } from "../api/client";
import type { DatasetRow, ExampleJob } from "../api/views";
import { errorText } from "../components/status";
import type { Column } from "./EstimatorCard";

/** The ARMSE experiment of a model: its job file with the most realisations (> 1). */
export function armseJob(examples: ExampleJob[], model: string): ExampleJob | undefined {
  return examples
    .filter((j) => !j.error && j.model === model && (j.realisations ?? 0) > 1 && j.spec)
    .sort((a, b) => (b.realisations ?? 0) - (a.realisations ?? 0))[0];
}

/** The job spec for the current settings: the experiment's data, noise, seeds and x0 draws. */
export function monteCarloSpec(base: ExampleJob, columns: Column[], stamp: string): Record<string, unknown> {
  const spec = structuredClone(base.spec ?? {}) as Record<string, unknown>;
  spec.job = `${base.job ?? base.name}-dashboard-${stamp}`;
  spec.title = `${base.title ?? base.name} — settings from the Tune page`;
  spec.reproduces = [];
  spec.estimators = columns.map((c, i) => {
    // the experiment draws x0 per realisation; a fixed x0 from the form would defeat it
    const { x0: _x0, ...config } = c.config;
    void _x0;
    return { estimator: c.estimator, label: `${i + 1} ${c.estimator.toUpperCase()} (dashboard)`, config };
  });
  // published values belong to the thesis tunings, not to these settings
  spec.published = [];
  return spec;
}

/** Realisations of a Monte Carlo run on a dataset made by the generic simulator. */
export const SIMULATED_REALISATIONS = 20;

/** A dataset made by the generic simulator (`simulate: model`) can be simulated again with
 * other noise seeds: its provenance keeps the whole spec. The experiment then is that spec,
 * its noise level, `SIMULATED_REALISATIONS` seeds and the estimators' own x0 (else the truth). */
export function simulatedExperiment(ds: DatasetRow | undefined, model: string): ExampleJob | undefined {
  const prov = (ds?.provenance ?? {}) as Record<string, unknown>;
  const options = prov.options as Record<string, unknown> | undefined;
  if (!ds || prov.generator !== "model" || !options || options.model !== model) return undefined;
  const spec = {
    job: `${ds.name}-mc`, title: `Monte Carlo on ${ds.name} (simulated ${model})`, model: { name: model },
    dataset: { simulate: "model", options }, noise: [Number(prov.noise ?? 0)],
    realisations: SIMULATED_REALISATIONS, base_seed: Number(prov.seed ?? 0), x0: { truth: true },
  };
  const job: ExampleJob = { name: ds.name, file: `dataset ${ds.name}`, job: spec.job, title: spec.title, model,
                            realisations: SIMULATED_REALISATIONS, spec };
  return job;
}

export function MonteCarloButton({ model, columns, examples, dataset }: { model: string; columns: Column[]; examples: ExampleJob[]; dataset?: DatasetRow }) {
  const base = armseJob(examples, model) ?? simulatedExperiment(dataset, model);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<unknown>(null);
  if (!base) {
    return <p className="muted small">Monte Carlo: no ARMSE experiment for this model (a job file with realisations &gt; 1 in jobs/, or a dataset made by the simulator, e.g. "Save as dataset" on the Models page).</p>;
  }
  const submit = async () => {
    setBusy(true);
    setError(null);
    try {
      const stamp = new Date().toISOString().replace(/[-:T]/g, "").slice(0, 14);
      const job = (await api.post("/api/jobs", { body: { spec: monteCarloSpec(base, columns, stamp) } }));
      window.location.hash = `#/jobs?job=${job.id}`;
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <div>
      <button type="button" className="secondary" disabled={busy} onClick={() => void submit()} title={`${base.file}, ${base.realisations} realisations`}>
        {busy ? "Submitting…" : `Run Monte Carlo (${base.realisations} realisations, ${base.name})`}
      </button>
      {error ? <div className="field-error" role="alert">{errorText(error)}</div> : null}
    </div>
  );
}
