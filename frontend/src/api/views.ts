// Names for the JSON answers the dashboard reads. Every one is the GENERATED type of the API's
// response model (schema.d.ts from backend/estune/api/schemas via `make frontend-openapi`),
// so a changed route shows up as a type error here or in the pages; only fields whose content
// the schema cannot express (a JSON schema, metrics saved by this dashboard) are refined.
import type { Resp, Schema } from "./client";
import type { JsonSchema } from "../forms/schema";

export type VarInfo = Schema<"VarInfo">;
export type ModelInfo = Schema<"ModelInfo">;

/** `schema` is the JSON schema of the estimator's config (the settings form is built from it). */
export type EstimatorInfo = Omit<Schema<"EstimatorInfo">, "schema"> & { schema: JsonSchema };

export type DatasetRow = Schema<"DatasetRow">;
export type DatasetSummary = Schema<"DatasetSummary">;
export type PreviewChannel = Schema<"PreviewChannel">;
export type DatasetDetail = Schema<"DatasetDetail">;

export type TraceChannel = Schema<"TraceChannel">;
export type Traces = Schema<"Traces">;
export type RunMetrics = Schema<"QuickRunMetrics">;
export type QuickRunResult = Resp<"/api/runs", "post">;
export type StoredRun = Schema<"StoredRun">;

export type JobRow = Schema<"JobRow">;
export type JobProgress = Schema<"JobProgress">;
export type LogLine = Schema<"LogLine">;
export type JobResults = Schema<"JobResults">;
export type SummaryRow = Schema<"SummaryRow">;
export type Figure = Schema<"FigureOut">;

export type Comparison = Schema<"Comparison">;
export type ComparisonRow = Schema<"ComparisonRow">;
export type ExampleJob = Schema<"ExampleJob">;
export type Scene = Schema<"SceneOut">;
export type ErrorBody = Schema<"ErrorBody">;

/** A saved tuning; the dashboard stores quick-run metrics in `metrics`. */
export type Tuning = Omit<Schema<"TuningOut">, "metrics"> & { metrics: Partial<RunMetrics> | null };
