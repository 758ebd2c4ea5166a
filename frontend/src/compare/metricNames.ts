// How metric keys of results schema 2 read in tables (ARCHITECTURE "Metrics names"): the
// conventional RMSE/ARMSE under their plain names, the thesis's definitions named as such.

export const METRIC_LABELS: Record<string, string> = {
  rmse: "RMSE",
  armse: "ARMSE (last S+1)",
  rmse_thesis: "thesis mean RMSE(t)",
  armse_thesis: "thesis ARMSE",
  rmse_mc: "thesis Monte Carlo RMSE (eq. 4-46)",
  armse_mc: "thesis Monte Carlo ARMSE (eq. 4-47)",
  r2: "R²",
  r2_raw: "R² (raw)",
  residual_rmse: "residual RMSE",
  time_per_sample_s: "time per sample [s]",
};

/** One line saying which definition is which, for captions under metric tables. */
export const METRIC_DEFINITIONS =
  "RMSE = sqrt(mean e²) over the record; ARMSE (last S+1) = the same over the last S+1 samples; " +
  "thesis mean RMSE(t) = the time mean of RMSE(t) (mean |e| for one run, eq. 4-46); " +
  "thesis ARMSE = its mean over the last S+1 samples (eq. 4-47).";

/** The label of a metric key; unknown keys read as they are. */
export function metricLabel(key: string): string {
  return METRIC_LABELS[key] ?? key;
}
