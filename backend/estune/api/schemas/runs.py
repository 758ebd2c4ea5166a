"""Quick runs, downsampled traces and stored runs."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .common import ApiModel, Json, Series, TimeAxis, Timestamp


class TraceChannel(ApiModel):
    name: str = Field(description="'<role>:<variable>', or 'nis'")
    role: Literal["estimate", "truth", "measurement", "residual", "innovation", "nis"]
    variable: str
    unit: str
    y: Series
    #: per-bucket extremes when minmax merged samples and the spread is visible
    lo: Series | None = None
    hi: Series | None = None
    #: ±2σ edges of an estimate with a covariance
    band_lo: Series | None = None
    band_hi: Series | None = None
    #: the channel's own time axis (lttb only)
    t: TimeAxis | None = None


class Traces(ApiModel):
    method: Literal["minmax", "lttb"]
    samples: int = Field(description="samples before downsampling")
    t: TimeAxis | None = Field(description="shared time axis (minmax); null for lttb")
    channels: list[TraceChannel]
    #: per-bucket OR of the Status flags, only when some sample was flagged
    status: list[int] | None = None


class QuickRunMetrics(ApiModel):
    rmse: dict[str, float | None] = Field(description="per state with truth: sqrt(mean e²)")
    armse: dict[str, float | None] = Field(
        description="sqrt(mean e²) over the last armse_last + 1 samples")
    rmse_thesis: dict[str, float | None] = Field(
        default_factory=dict, description="the thesis's time mean of RMSE(t) (mean |e|)")
    armse_thesis: dict[str, float | None] = Field(
        default_factory=dict, description="the thesis's ARMSE: mean RMSE(t) over the last "
        "armse_last + 1 samples")
    r2: dict[str, float | None] = Field(
        description="per state with truth: R² floored at 0 (as the job records' r2)")
    r2_raw: dict[str, float | None] = Field(
        default_factory=dict, description="R² not floored (negative: worse than the mean)")
    residual_rmse: dict[str, float | None] = Field(description="per output")
    time_per_sample_s: float | None
    setup_s: float | None
    failed_samples: int


class QuickRunResult(ApiModel):
    model: str
    dataset: str
    estimator: str
    config: Json = Field(description="the validated estimator config")
    samples: int
    dataset_checksum: str
    metrics: QuickRunMetrics
    status_counts: dict[str, int] = Field(description="flagged samples per Status flag")
    traces: Traces
    warnings: list[str] = Field(
        default_factory=list,
        description="doubtful model settings that still ran, one line each (a battery OCV "
                    "that is not monotonic on [0, 1])")
    elapsed_s: float
    #: the stored run's id (only with ``save: true``)
    id: str | None = None


class StoredRun(ApiModel):
    """A run of a job (``job_id`` set) or a saved quick run."""

    id: str
    job_id: str | None
    run_id: str
    status: Literal["pending", "running", "succeeded", "failed", "cancelled"]
    attempts: int
    estimator: str
    label: str
    model: str
    dataset: str
    dataset_checksum: str | None
    seed: int | None
    noise: str = Field(description="noise level as text ('' for a quick run)")
    config: Json | None
    metrics: Json | None = Field(description="the record's metrics (per job kind)")
    record: Json | None = Field(description="the results.json entry of this run")
    software_version: str | None
    error: str | None
    has_trace: bool
    created_at: Timestamp
    started_at: Timestamp | None
    finished_at: Timestamp | None
