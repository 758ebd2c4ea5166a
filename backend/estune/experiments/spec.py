"""The job-file schema (``jobs/*.yaml``): what to run, on which data, and what to compare with.

A job is a grid: dataset × noise levels × seeds (realisations) × estimators. The schema is
pydantic, so the same class validates YAML files, the REST payload and stored job records.
Errors name the field as a dotted path, e.g. ``estimators[1].config.R: matrix must be positive
definite`` (see :func:`format_validation_error`).
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

#: hard limits that keep a job file from asking for an unbounded amount of work
DEFAULT_MAX_RUNS = 5000
DEFAULT_MAX_SAMPLES = 2_000_000


class JobError(ValueError):
    """A job file that cannot be used; the message is one line that names the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ModelSpec(_Strict):
    name: str
    #: overrides of the model's Params (merged over the dataset's fitted params)
    params: dict[str, Any] = Field(default_factory=dict)
    Ts: float | None = Field(default=None, gt=0)
    substeps: int | None = Field(default=None, ge=1)


class SliceSpec(_Strict):
    start: int = Field(default=0, ge=0)
    stop: int | None = None

    @model_validator(mode="after")
    def _order(self) -> SliceSpec:
        if self.stop is not None and self.stop <= self.start:
            raise ValueError("stop: must be greater than start")
        return self


class DatasetSpec(_Strict):
    """Either a simulator (``simulate`` + ``options``) or a registered dataset (``name``)."""

    simulate: str | None = None
    options: dict[str, Any] = Field(default_factory=dict)
    name: str | None = None
    slice: SliceSpec | None = None

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v: str | None) -> str | None:
        from estune.data.registry import NAME_RE

        if v is not None and not NAME_RE.match(v):
            raise ValueError(f"name: {v!r} is not a dataset name (lower-case letters, digits, "
                             "'.', '_' and '-', at most 64; never a path)")
        return v

    @model_validator(mode="after")
    def _one_source(self) -> DatasetSpec:
        if (self.simulate is None) == (self.name is None):
            raise ValueError("give exactly one of 'simulate' (a simulator) or 'name' "
                             "(a registered dataset)")
        if self.name is not None and self.options:
            raise ValueError("options: only for simulated datasets")
        if self.simulate is not None:
            from estune.data.simulate import SIMULATORS

            if self.simulate not in SIMULATORS:
                raise ValueError(f"simulate: unknown simulator {self.simulate!r}; "
                                 f"known: {sorted(SIMULATORS)}")
        return self


class UniformSpec(_Strict):
    low: float | list[float]
    high: float | list[float]


class X0Spec(_Strict):
    """Initial estimate: the dataset's true first state, a fixed vector, or drawn uniformly
    (per seed) between ``low`` and ``high`` (scalars apply to every state)."""

    truth: bool = False
    fixed: list[float] | None = None
    uniform: UniformSpec | None = None

    @model_validator(mode="after")
    def _one(self) -> X0Spec:
        given = sum([self.truth, self.fixed is not None, self.uniform is not None])
        if given != 1:
            raise ValueError("give exactly one of 'truth: true', 'fixed' or 'uniform'")
        return self


class EstimatorEntry(_Strict):
    estimator: str
    #: a name for this tuning in tables and plots (unique within the job)
    label: str = ""
    config: dict[str, Any] = Field(default_factory=dict)
    #: replace R by diag(measurement noise std²) of each simulated dataset ("noise-matched")
    match_noise: bool = False
    #: smallest variance used by match_noise (keeps R positive definite at zero noise)
    noise_floor: float = Field(default=1e-10, gt=0)

    @model_validator(mode="after")
    def _label(self) -> EstimatorEntry:
        if not self.label:
            self.label = self.estimator.upper()
        return self


class MetricsSpec(_Strict):
    #: states, derived variables (e.g. ``slip``) or outputs (compared noise-free) to score
    variables: list[str] = Field(default_factory=list)
    #: ARMSE uses the last S + 1 samples
    armse_last: int = Field(default=100, ge=0)
    #: also report output residual RMSE, NIS consistency and innovation whiteness
    consistency: bool = True
    #: metrics whose per-realisation extremes and median are stored as extra summary rows
    #: ``<metric>_min`` / ``<metric>_median`` / ``<metric>_max`` (per-seed ranges and the
    #: typical realisation beside a mean that one diverging realisation dominates)
    ranges: list[str] = Field(default_factory=list)
    #: variables whose truth changes in steps or ramps (e.g. a friction change): per run
    #: ``step_lag_s`` (time from the truth reaching 90 % of its largest change until the
    #: estimate does), ``converge_90_s`` (first time |e| ≤ 10 % of the first |e|, before any
    #: change) and ``post_step_abs_e`` (mean |e| over ``post_step_s`` after the truth settles)
    steps: list[str] = Field(default_factory=list)
    post_step_s: float = Field(default=1.0, gt=0)
    #: per state, how far the transition is from its linearisation at the actual estimation
    #: error (``linearisation_error``, ``_tail``; analysis/scoring.linearisation_error)
    linearisation: bool = False
    #: time one realisation alone once per tuning (``time_per_sample_single_s``) beside the
    #: batched Monte Carlo call's share
    single_timing: bool = True


class PublishedValue(_Strict):
    estimator: str
    label: str | None = None  # None = every label of that estimator
    variable: str = ""
    metric: str
    noise: float | None = None
    value: float
    #: where the number comes from, e.g. "Table 7.2"
    source: str = ""
    stat: Literal["mean", "std"] = "mean"

    @field_validator("metric")
    @classmethod
    def _thesis_names(cls, v: str) -> str:
        # published RMSE/ARMSE are the thesis's definitions: the v1 names keep that meaning
        return {"rmse": "rmse_thesis", "armse": "armse_thesis"}.get(v, v)


class LimitsSpec(_Strict):
    max_runs: int = Field(default=DEFAULT_MAX_RUNS, ge=1)
    max_samples: int = Field(default=DEFAULT_MAX_SAMPLES, ge=2)


class QuickSpec(_Strict):
    """What ``--quick`` changes: fewer realisations, fewer noise levels, shorter data."""

    realisations: int = Field(default=2, ge=1)
    noise: list[float] | None = None
    options: dict[str, Any] = Field(default_factory=dict)


class JobSpec(_Strict):
    job: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=100)
    title: str = ""
    description: str = ""
    kind: str = "estimation"
    #: published tables this job reproduces (a reproduction is run by ``make reproduce``)
    reproduces: list[str] = Field(default_factory=list)
    model: ModelSpec
    dataset: DatasetSpec
    noise: list[float] = Field(default_factory=lambda: [0.0])
    realisations: int | None = Field(default=None, ge=1)
    seeds: list[int] | None = None
    #: first seed when ``realisations`` is given (seeds = base_seed .. base_seed + n - 1)
    base_seed: int = Field(default=0, ge=0)
    x0: X0Spec = Field(default_factory=lambda: X0Spec(truth=True))
    estimators: list[EstimatorEntry] = Field(default_factory=list)
    metrics: MetricsSpec = Field(default_factory=MetricsSpec)
    published: list[PublishedValue] = Field(default_factory=list)
    limits: LimitsSpec = Field(default_factory=LimitsSpec)
    quick: QuickSpec = Field(default_factory=QuickSpec)
    #: free settings for other job kinds (observability, window_sweep, tuning, ...)
    options: dict[str, Any] = Field(default_factory=dict)

    @field_validator("noise")
    @classmethod
    def _noise(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("give at least one noise level")
        if any(x < 0 for x in v):
            raise ValueError("noise levels must be >= 0")
        return v

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int] | None) -> list[int] | None:
        if v is not None:
            if not v:
                raise ValueError("give at least one seed")
            if len(set(v)) != len(v):
                raise ValueError("seeds must be distinct")
            if any(s < 0 for s in v):
                raise ValueError("seeds must be >= 0")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> JobSpec:
        if self.realisations is not None and self.seeds is not None:
            raise ValueError("give either 'realisations' or 'seeds', not both")
        labels = [e.label for e in self.estimators]
        dup = sorted({x for x in labels if labels.count(x) > 1})
        if dup:
            raise ValueError(f"estimators: labels must be unique, repeated: {dup}")
        if self.dataset.simulate == "model":
            self._simulate_own_model()
        return self

    def _simulate_own_model(self) -> None:
        """``simulate: model`` simulates the job's model unless ``options.model`` names another;
        then its ``params``, ``Ts`` and ``substeps`` also default to the job's, so the truth
        comes from the model the estimators use (give ``options.params`` for a mismatch)."""
        opts = self.dataset.options
        opts.setdefault("model", self.model.name)
        if opts["model"] == self.model.name:
            if "params" not in opts and self.model.params:
                opts["params"] = dict(self.model.params)
            for key in ("Ts", "substeps"):
                if opts.get(key) is None and getattr(self.model, key) is not None:
                    opts[key] = getattr(self.model, key)

    @property
    def n_seeds(self) -> int:
        """How many realisations, counted without building the seed list (limits are checked
        on counts before anything is expanded)."""
        return len(self.seeds) if self.seeds is not None else (self.realisations or 1)

    @property
    def seed_list(self) -> list[int]:
        if self.seeds is not None:
            return list(self.seeds)
        n = self.realisations or 1
        return list(range(self.base_seed, self.base_seed + n))

    def quick_version(self) -> JobSpec:
        """The same job, reduced as its ``quick`` section says (for tests and smoke runs)."""
        data = self.model_dump()
        data["seeds"] = None
        data["realisations"] = min(self.quick.realisations, self.n_seeds)
        data["base_seed"] = self.seeds[0] if self.seeds is not None else self.base_seed
        if self.quick.noise is not None:
            data["noise"] = list(self.quick.noise)
        if self.quick.options and self.dataset.simulate is not None:
            data["dataset"]["options"] = {**self.dataset.options, **self.quick.options}
        return JobSpec.model_validate(data)


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """One line: ``estimators[1].config.R: matrix must be positive definite``."""
    err = exc.errors()[0]
    loc = _loc_to_path(err.get("loc", ()))
    msg = str(err.get("msg", "invalid"))
    for pre in ("Value error, ", "Assertion failed, "):
        if msg.startswith(pre):
            msg = msg[len(pre):]
    path = ".".join(p for p in (prefix, loc) if p)
    # messages of our own validators already start with a field name ("stop: must be ...",
    # "objective.kind: ...")
    named = re.match(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*): ", msg)
    if named and path:
        last = str(err.get("loc", ("",))[-1]) if loc else ""
        if named.group(1) == last:
            parent = path.rsplit(".", 1)[0] if "." in path else ""
            return f"{parent + '.' if parent else ''}{msg}"
        return f"{path}.{msg}"
    more = f" (and {len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
    return f"{path}: {msg}{more}" if path else f"{msg}{more}"


def _loc_to_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out
