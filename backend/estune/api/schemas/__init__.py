"""Pydantic models of the API's JSON answers: they document every response in the OpenAPI
document (and so the dashboard's generated types) and check what routes return."""

from .catalog import (
    ChannelInfo,
    DatasetDetail,
    DatasetPreview,
    DatasetRow,
    DatasetSummary,
    EstimatorInfo,
    ExampleEstimator,
    ExampleJob,
    Health,
    ModelFileProblem,
    ModelInfo,
    ModelValidation,
    PreviewChannel,
    VarInfo,
)
from .common import (
    ApiModel,
    ErrorBody,
    FieldError,
    Json,
    Series,
    TimeAxis,
    Timestamp,
    as_utc,
    errors,
)
from .jobs import FigureOut, JobProgress, JobResults, JobRow, LogLine, SummaryRow
from .runs import QuickRunMetrics, QuickRunResult, StoredRun, TraceChannel, Traces
from .store import Comparison, ComparisonRow, SceneOut, TuningOut

__all__ = [
    "ApiModel", "ChannelInfo", "Comparison", "ComparisonRow", "DatasetDetail",
    "DatasetPreview", "DatasetRow", "DatasetSummary", "ErrorBody", "EstimatorInfo",
    "ExampleEstimator", "ExampleJob", "FieldError", "FigureOut", "Health", "JobProgress",
    "JobResults", "JobRow", "Json", "LogLine", "ModelFileProblem", "ModelInfo",
    "ModelValidation", "PreviewChannel",
    "QuickRunMetrics", "QuickRunResult", "SceneOut", "Series", "StoredRun", "SummaryRow",
    "TimeAxis", "Timestamp", "TraceChannel", "Traces", "TuningOut", "VarInfo", "as_utc", "errors",
]
