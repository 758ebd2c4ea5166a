"""Jobs, their log lines, results documents and figures."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .common import ApiModel, Json, Timestamp


class JobProgress(ApiModel):
    pending: int
    running: int
    succeeded: int
    failed: int
    cancelled: int
    total: int


class JobRow(ApiModel):
    id: str
    name: str
    kind: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    progress: JobProgress
    error: str | None
    time_limit_s: float
    cancel_requested: bool
    software_version: str
    created_at: Timestamp
    started_at: Timestamp | None
    finished_at: Timestamp | None


class LogLine(ApiModel):
    id: int
    ts: Timestamp
    level: str
    message: str


class SummaryRow(ApiModel):
    """One row of an estimation job's summary (other job kinds may add fields)."""

    estimator: str | None = None
    label: str | None = None
    variable: str | None = None
    metric: str | None = None
    noise: float | None = None
    mean: float | None = None
    std: float | None = None
    n: int | None = None
    #: the job file's published value for this cell, its std and where it is from
    published: float | None = None
    published_std: float | None = None
    source: str | None = None
    #: mean / published
    ratio: float | None = None


class JobResults(ApiModel):
    """The results.json document of a job: the records so far, the summary once done."""

    schema_version: int = Field(default=2, description="metric names of results schema 2 "
                                "(rmse/armse conventional, rmse_thesis/armse_thesis the "
                                "thesis's); older stored runs are read under them")
    job: str
    kind: str
    id: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    estune_version: str
    spec: Json = Field(description="the validated job file")
    runs: list[Json] = Field(description="run records; their fields depend on the job kind")
    summary: list[SummaryRow]


class FigureOut(ApiModel):
    name: str
    url: str
