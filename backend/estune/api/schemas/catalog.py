"""What the server offers: health, models, estimators, datasets, example job files."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from estune.models.base import Scene
from estune.models.tuning_decl import TuningDecl
from estune.tuning.catalogue import ObjectiveName

from .common import ApiModel, Json, Series, TimeAxis


class Health(ApiModel):
    status: Literal["ok"]
    version: str


class VarInfo(ApiModel):
    """A state, input or output of a model."""

    name: str
    unit: str
    lower: float | None = Field(description="lower bound; null = unbounded")
    upper: float | None = Field(description="upper bound; null = unbounded")
    nominal: float
    description: str


class ObjectiveInfo(ApiModel):
    """A tuning objective kind a model is offered (``tuning/catalogue.py``)."""

    kind: ObjectiveName = Field(description="the value of a study's objective.kind")
    title: str
    truth: bool = Field(description="needs ground truth in the dataset")
    score: str = Field(description="what the objective's value is (an axis label)")
    channels: dict[str, str] = Field(description=(
        "the model's channels a model-specific kind uses (e.g. state, current, capacity); "
        "empty for the generic kinds"))


class ModelInfo(ApiModel):
    name: str
    title: str
    description: str
    continuous: bool
    Ts: float
    substeps: int
    states: list[VarInfo]
    inputs: list[VarInfo]
    outputs: list[VarInfo]
    #: quantities such as wheel slip that metrics treat like states
    derived: list[str]
    scene: Scene | None = Field(default=None, description=(
        "how the 3-D view draws a run of this model (signal names); null: no 3-D view"))
    params: Json = Field(description="current physical constants (model-specific)")
    params_schema: Json = Field(description="JSON schema of params")
    source: Literal["builtin", "plugin", "user"] = Field(
        description="built into estune, a Python plugin, or a user model file")
    text: str | None = Field(default=None, description="the declaration (user models only)")
    estimators: list[str] = Field(default_factory=list, description=(
        "registered estimators this model supports (their Capabilities.requires, e.g. LS/RLS "
        "a regressor, against the model's features)"))
    tuning: TuningDecl = Field(default_factory=TuningDecl, description=(
        "the model's tuning declaration: default ARMSE variables, model-specific objectives"))
    objectives: list[ObjectiveInfo] = Field(default_factory=list, description=(
        "the tuning objective kinds this model is offered (generic ones and those its "
        "tuning declaration adds)"))


class ModelFileProblem(ApiModel):
    """One problem of a model file."""

    line: int | None = Field(description="1-based line of the file; null when unknown")
    field: str = Field(description="dotted path such as 'rhs.v' or 'states.2.lower'")
    message: str


class ModelValidation(ApiModel):
    """POST /api/models/validate: the file's problems, or the model it declares."""

    ok: bool
    errors: list[ModelFileProblem]
    model: ModelInfo | None = Field(description="the declared model (null when not ok)")


class EstimatorCapabilities(ApiModel):
    quick: bool = Field(description="answers quick runs")
    cost_per_sample_s: float | None = Field(description="rough wall time per sample [s]; "
                                            "null when unknown or config-dependent")
    streams_live: bool = Field(description="a job run streams its trace (default config)")
    export_targets: list[str] = Field(description="export targets with a path for it")
    uses_seed: bool = Field(description="a run is passed the run's seed")
    requires: list[str] = Field(description="model features it needs (e.g. regressor)")
    bounded_fields: dict[str, str] = Field(description="config field -> server limit setting")


class EstimatorInfo(ApiModel):
    name: str
    quick: bool = Field(description="answers POST /api/runs (quick synchronous run)")
    doc: str
    config_schema: Json = Field(alias="schema", description="JSON schema of its config")
    exportable: bool = Field(description="POST /api/exports has an export path for it (for "
                             "some config)")
    export_reason: str | None = Field(description="why not, or why not with the default "
                                      "config")
    capabilities: EstimatorCapabilities = Field(
        description="what the estimator declares (estimators/capabilities.py)")


class ChannelInfo(ApiModel):
    name: str
    unit: str


class DatasetRow(ApiModel):
    """A listing row; an unreadable file has only name, source, error."""

    name: str
    source: Literal["bundled", "imported"]
    samples: int | None = None
    dt: float | None = None
    duration_s: float | None = None
    inputs: list[ChannelInfo] | None = None
    outputs: list[ChannelInfo] | None = None
    states: list[ChannelInfo] | None = None
    has_truth: bool | None = None
    provenance: Json | None = None
    licence: str | None = None
    description: str | None = None
    checksum: str | None = None
    error: str | None = None


class DatasetSummary(ApiModel):
    """A stored dataset (answer of an upload)."""

    name: str
    samples: int
    dt: float
    duration_s: float
    inputs: list[ChannelInfo]
    outputs: list[ChannelInfo]
    states: list[ChannelInfo]
    has_truth: bool
    provenance: Json
    checksum: str


class PreviewChannel(ApiModel):
    name: str
    role: Literal["input", "output", "truth"]
    unit: str
    y: Series
    #: per-bucket extremes, only when the preview is downsampled
    lo: Series | None = None
    hi: Series | None = None


class DatasetPreview(ApiModel):
    t: TimeAxis
    downsampled: bool
    channels: list[PreviewChannel]


class DatasetDetail(DatasetSummary):
    source: Literal["bundled", "imported"]
    units: dict[str, str]
    licence: str | None = None
    description: str | None = None
    #: NASA cells: reference-discharge capacities in order [Ah]
    capacity_ah: list[float] | None = None
    ocv: Json | None = None
    selection: Json | None = None
    model_params: dict[str, Json] | None = Field(
        default=None, description="model parameters fitted to this dataset, per model name")
    truth: dict[str, str] | None = Field(default=None,
                                         description="how each truth channel was obtained")
    notes: Any = None
    preview: DatasetPreview


class ExampleEstimator(ApiModel):
    estimator: str
    label: str
    config: Json


class ExampleJob(ApiModel):
    """A jobs/*.yaml file; an unreadable one has only name, file, error."""

    name: str
    file: str
    job: str | None = None
    title: str | None = None
    reproduces: list[str] | None = None
    model: str | None = None
    estimators: list[ExampleEstimator] | None = None
    realisations: int | None = None
    text: str | None = None
    spec: Json | None = None
    error: str | None = None
