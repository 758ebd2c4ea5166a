// The JSON shapes the dashboard reads. The API's routes return free-form dicts (the OpenAPI
// document types them as `{[key: string]: unknown}`), so these interfaces name the fields the
// pages use; they mirror backend/estune/api (quickrun.py, routes/*.py). Requests are typed by
// the generated schema itself (see client.ts).
import type { JsonSchema } from "../forms/schema";

export interface VarInfo {
  name: string;
  unit: string;
  lower?: number | null;
  upper?: number | null;
  nominal?: number;
  description?: string;
}

export interface ModelInfo {
  name: string;
  title: string;
  description: string;
  continuous: boolean;
  Ts: number;
  substeps: number;
  states: VarInfo[];
  inputs: VarInfo[];
  outputs: VarInfo[];
  derived: string[];
  params: Record<string, unknown>;
}

export interface EstimatorInfo {
  name: string;
  quick: boolean;
  doc: string;
  schema: JsonSchema;
}

export interface DatasetRow {
  name: string;
  source: "bundled" | "imported" | string;
  samples?: number;
  dt?: number;
  duration_s?: number;
  inputs?: VarInfo[];
  outputs?: VarInfo[];
  states?: VarInfo[];
  has_truth?: boolean;
  provenance?: Record<string, unknown>;
  licence?: string;
  description?: string;
  checksum?: string;
  error?: string;
}

export interface PreviewChannel {
  name: string;
  role: "input" | "output" | "truth" | string;
  unit: string;
  y: (number | null)[];
  lo?: (number | null)[];
  hi?: (number | null)[];
}

export interface DatasetDetail extends DatasetRow {
  units?: Record<string, string>;
  preview: { t: number[]; downsampled: boolean; channels: PreviewChannel[] };
  [extra: string]: unknown;
}

export interface TraceChannel {
  name: string;
  role: "estimate" | "truth" | "measurement" | "residual" | "innovation" | "nis" | string;
  variable: string;
  unit: string;
  y: (number | null)[];
  /** per-bucket extremes when the trace was merged (minmax) */
  lo?: (number | null)[];
  hi?: (number | null)[];
  /** ±2σ edges for estimates with a covariance */
  band_lo?: (number | null)[];
  band_hi?: (number | null)[];
  /** own time axis (lttb only) */
  t?: number[];
}

export interface Traces {
  method: "minmax" | "lttb";
  samples: number;
  t: number[] | null;
  channels: TraceChannel[];
  status?: number[];
}

export interface RunMetrics {
  rmse: Record<string, number | null>;
  armse: Record<string, number | null>;
  r2: Record<string, number | null>;
  residual_rmse: Record<string, number | null>;
  time_per_sample_s: number | null;
  setup_s: number | null;
  failed_samples: number;
}

export interface QuickRunResult {
  model: string;
  dataset: string;
  estimator: string;
  config: Record<string, unknown>;
  samples: number;
  dataset_checksum: string;
  metrics: RunMetrics;
  status_counts: Record<string, number>;
  traces: Traces;
  elapsed_s: number;
  id?: string;
}

export interface ExampleJob {
  name: string;
  file: string;
  job?: string;
  title?: string;
  reproduces?: string[];
  model?: string;
  estimators?: { estimator: string; label: string; config: Record<string, unknown> }[];
  realisations?: number | null;
  text?: string;
  spec?: Record<string, unknown>;
  error?: string;
}

export interface Tuning {
  id: string;
  name: string;
  model: string;
  estimator: string;
  dataset: string | null;
  config: Record<string, unknown>;
  metrics: Partial<RunMetrics> | null;
  notes: string;
  created_at: string;
}
