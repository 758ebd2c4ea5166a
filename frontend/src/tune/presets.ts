// Starting points for the forms: the thesis's published tunings (SPEC §5, quoted there from the
// thesis tables) and, when the model has no preset, a neutral default derived from the model's
// nominal scales. Best stored tunings come from the API and are merged in by the page.
import type { ModelInfo } from "../api/views";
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

// T9.2, battery simulation: x0 = [0, 0.9, 0.05, 0.05, 500]; EKF P0, Q, R as published.
const T92 = {
  x0: [0, 0.9, 0.05, 0.05, 500],
  P0: [0.1, 0.01, 1e-5, 1e-5, 1e4],
  Q: [1e-2, 1e-12, 1e-6, 1e-6, 1e-2],
  R: [1e-3],
};

export const THESIS_PRESETS: Preset[] = [
  {
    id: "thesis-t92-ekf",
    title: "Thesis T9.2 (battery) EKF",
    source: "SPEC §5 T9.2 (thesis ch. 9, battery simulation)",
    model: "battery",
    estimator: "ekf",
    config: { estimator: "ekf", ...T92 },
  },
  {
    id: "thesis-t92-ukf",
    title: "Thesis T9.2 (battery) tuning on the UKF",
    source: "SPEC §5 T9.2 EKF tuning, applied to the UKF for comparison",
    model: "battery",
    estimator: "ukf",
    config: { estimator: "ukf", ...T92 },
  },
];

export function presetsFor(model: string, estimator: string, extra: Preset[] = []): Preset[] {
  return [...THESIS_PRESETS, ...extra].filter((p) => p.model === model && p.estimator === estimator);
}

/**
 * A neutral starting configuration: P0 = (0.1·nominal)², Q = (1e-3·nominal)² per state,
 * R = (0.01·nominal)² per output; other fields take their schema defaults.
 */
export function defaultConfig(estimator: string, fields: FieldDescriptor[], model: ModelInfo): Record<string, unknown> {
  const cfg: Record<string, unknown> = { estimator };
  const nominal = (v: { nominal?: number }) => Math.abs(v.nominal ?? 1) || 1;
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
