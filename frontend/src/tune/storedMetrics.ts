// A stored run's metrics read as a quick run's. StoredRun.metrics depends on the job kind (the
// API declares it a JSON object), so each field handed on to the Tune page is checked here:
// per-variable maps keep their number/null entries, scalars must be numbers.
import type { RunMetrics } from "../api/views";

type PerVariable = Record<string, number | null>;

function perVariable(v: unknown): PerVariable {
  if (!v || typeof v !== "object" || Array.isArray(v)) return {};
  const entries: [string, unknown][] = Object.entries(v);
  const out: PerVariable = {};
  for (const [k, x] of entries) if (x === null || typeof x === "number") out[k] = x;
  return out;
}

const num = (v: unknown): number | null => (typeof v === "number" ? v : null);

/** An estimation run's stored metrics as a quick run's (missing ones empty, 0 failed samples). */
export function storedRunMetrics(m: Record<string, unknown> | null): RunMetrics {
  const s = m ?? {};
  return {
    rmse: perVariable(s.rmse),
    armse: perVariable(s.armse),
    rmse_thesis: perVariable(s.rmse_thesis),
    armse_thesis: perVariable(s.armse_thesis),
    r2: perVariable(s.r2),
    r2_raw: perVariable(s.r2_raw),
    residual_rmse: perVariable(s.residual_rmse),
    time_per_sample_s: num(s.time_per_sample_s),
    setup_s: num(s.setup_s),
    failed_samples: num(s.failed_samples) ?? 0,
  };
}
