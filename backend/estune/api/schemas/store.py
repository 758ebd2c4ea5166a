"""Comparisons across stored runs, saved tunings, 3-D scenes."""

from __future__ import annotations

from pydantic import Field

from .common import ApiModel, Json, Timestamp


class ComparisonRow(ApiModel):
    dataset: str
    model: str
    estimator: str
    label: str
    config: Json | None
    noise: str
    variable: str
    metric: str
    mean: float | None = Field(description="null when no finite value")
    std: float | None
    n: int
    jobs: list[str]


class Comparison(ApiModel):
    rows: list[ComparisonRow]
    best: list[ComparisonRow] = Field(description="lowest mean of best_by per dataset, "
                                      "estimator, variable and noise")
    runs: int = Field(description="stored runs read")


class TuningOut(ApiModel):
    id: str
    name: str
    model: str
    estimator: str
    dataset: str | None
    config: Json
    model_params: Json | None
    metrics: Json | None
    notes: str
    created_at: Timestamp


class SceneOut(ApiModel):
    id: str
    url: str
    port: int
    title: str
