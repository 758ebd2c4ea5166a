"""Tuning studies on Optuna with RDB storage (a SQLite file under ``ESTUNE_DATA_DIR`` unless a
``storage`` URL is given), so an interrupted study resumes with its finished trials.

``n_trials`` is the study's total: resuming a study that has 120 of 200 finished trials runs
the missing 80. The reference scores (the base config's, which make multi-variable ARMSE
dimensionless) are stored in the study's user attributes, so a resumed study keeps comparing
on the same scale.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .objectives import (
    Evaluation,
    ObjectiveSpec,
    Problem,
    combine,
    evaluate,
    raw_scores,
    run_traces,
)
from .space import Override, SearchSpace, build_space


class TuneConfig(BaseModel):
    """What to tune, around which base config, against which objective, for how long."""

    model_config = ConfigDict(extra="forbid")
    estimator: str
    #: the config the search space is centred on (also trial 0 and the reference scale)
    base: dict[str, Any]
    #: default bounds: base / spread .. base · spread (log-uniform)
    spread: float = Field(default=100.0, gt=1.0)
    #: fix or narrow entries: {"Q[1]": {"fixed": 1e-12}, "R": {"low": 1e-7, "high": 1e-3}}
    overrides: dict[str, Override] = Field(default_factory=dict)
    objective: ObjectiveSpec = Field(default_factory=ObjectiveSpec)
    n_trials: int = Field(default=100, ge=1, le=100_000)
    sampler: Literal["tpe", "random"] = "tpe"
    seed: int = Field(default=0, ge=0)
    #: SQLAlchemy URL of Optuna's RDB storage; None = sqlite at ESTUNE_DATA_DIR/tuning.db
    storage: str | None = None
    study_name: str = Field(default="estune-tune", pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                            max_length=100)
    #: score the realisations in this many chunks and prune a trial after a hopeless chunk
    prune_chunks: int = Field(default=1, ge=1)

    @model_validator(mode="after")
    def _space_fits(self) -> TuneConfig:
        from estune.estimators import config_class

        try:
            config_class(self.estimator)
        except KeyError as exc:
            raise ValueError(f"estimator: {exc.args[0]}") from None
        self.space()  # ValueError naming the override that does not fit the schema
        if self.objective.time_per_sample and self.prune_chunks > 1:
            raise ValueError("prune_chunks: pruning needs a single objective "
                             "(objective.time_per_sample is on)")
        return self

    def space(self) -> SearchSpace:
        return build_space(self.estimator, self.base, self.spread, self.overrides)


def storage_url(storage: str | None) -> str:
    """The given URL, else SQLite at ``ESTUNE_DATA_DIR/tuning.db`` (folder created)."""
    if storage:
        return storage
    env = os.environ.get("ESTUNE_DATA_DIR")
    if env:
        base = Path(env)
    else:
        from estune.settings import default_data_dir

        base = default_data_dir()
    base.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(base / 'tuning.db').as_posix()}"


@dataclass
class StudyResult:
    study_name: str
    storage: str
    best_config: dict[str, Any]
    best_value: float
    best_details: dict[str, Any]
    reference: dict[str, float]
    trials: list[dict[str, Any]]
    pareto: list[dict[str, Any]] = field(default_factory=list)
    new_trials: int = 0
    wall_s: float = 0.0
    space: list[dict[str, Any]] = field(default_factory=list)


def _trial_record(t: Any) -> dict[str, Any]:
    vals = t.values if t.values is not None else None
    return {"number": t.number, "state": t.state.name,
            "value": vals[0] if vals else None,
            "time_per_sample_s": t.user_attrs.get("time_per_sample_s"),
            "params": dict(t.params), "raw": t.user_attrs.get("raw"),
            "duration_s": t.duration.total_seconds() if t.duration is not None else None}


def run_study(problem: Problem, tune: TuneConfig, n_trials: int | None = None,
              progress: Any = None) -> StudyResult:
    """Run (or resume) the study until it has ``n_trials`` finished trials."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = tune.space()
    spec = tune.objective
    total = n_trials if n_trials is not None else tune.n_trials
    url = storage_url(tune.storage)
    multi = spec.time_per_sample
    sampler = (optuna.samplers.TPESampler(seed=tune.seed, multivariate=True) if
               tune.sampler == "tpe" else optuna.samplers.RandomSampler(seed=tune.seed))
    pruner = optuna.pruners.MedianPruner(n_startup_trials=10) if tune.prune_chunks > 1 \
        else optuna.pruners.NopPruner()
    study = optuna.create_study(
        study_name=tune.study_name, storage=url, load_if_exists=True, sampler=sampler,
        pruner=pruner, directions=["minimize", "minimize"] if multi else ["minimize"])
    t0 = time.perf_counter()
    reference = study.user_attrs.get("reference")
    if reference is None:
        ref = evaluate(problem, spec, space.base)
        if "raw" not in ref.details:
            raise ValueError(f"base: the base config does not run on this problem "
                             f"({ref.details.get('error', 'no result')})")
        reference = ref.details["raw"]
        study.set_user_attr("reference", reference)
        study.set_user_attr("space", space.describe())
        study.enqueue_trial(space.values_of(space.base))  # trial 0 = the base config
    finished = [t for t in study.get_trials(deepcopy=False)
                if t.state.is_finished()]
    todo = max(0, total - len(finished))

    def objective(trial: Any) -> Any:
        config = space.suggest(trial)
        ev = _evaluate_pruned(problem, tune, config, reference, trial)
        trial.set_user_attr("raw", ev.details.get("raw"))
        trial.set_user_attr("time_per_sample_s", ev.time_per_sample_s)
        if "error" in ev.details:
            trial.set_user_attr("error", ev.details["error"])
        if progress is not None:
            progress(trial.number, ev)
        if multi:
            return ev.value, ev.time_per_sample_s
        return ev.value

    if todo:
        study.optimize(objective, n_trials=todo, catch=())
    wall = time.perf_counter() - t0
    trials = [_trial_record(t) for t in study.get_trials(deepcopy=False)]
    complete = [t for t in study.get_trials(deepcopy=False)
                if t.state == optuna.trial.TrialState.COMPLETE
                and t.values is not None and math.isfinite(t.values[0])]
    if not complete:
        raise RuntimeError(f"study {tune.study_name!r}: no trial finished with a finite score")
    best = min(complete, key=lambda t: t.values[0])
    pareto = [_trial_record(t) for t in study.best_trials] if multi else []
    return StudyResult(
        study_name=tune.study_name, storage=url, best_config=space.config_from(best.params),
        best_value=float(best.values[0]),
        best_details={"number": best.number, "raw": best.user_attrs.get("raw"),
                      "time_per_sample_s": best.user_attrs.get("time_per_sample_s")},
        reference=dict(reference), trials=trials, pareto=pareto, new_trials=todo,
        wall_s=wall, space=space.describe())


def _evaluate_pruned(problem: Problem, tune: TuneConfig, config: dict[str, Any],
                     reference: dict[str, float], trial: Any) -> Evaluation:
    """All realisations at once, or chunk by chunk with a pruning check after each chunk
    (each chunk is one batched call, so pruning costs only the call overhead)."""
    import optuna

    n = len(problem.datasets)
    if tune.prune_chunks <= 1 or n < 2:
        return evaluate(problem, tune.objective, config, reference)
    chunks = [list(c) for c in np.array_split(np.arange(n), min(tune.prune_chunks, n))]
    traces: list[Any] = []
    idx: list[int] = []
    tps: list[float] = []
    for step, chunk in enumerate(chunks):
        try:
            tr, t = run_traces(problem, config, [int(i) for i in chunk])
            traces += tr
            idx += [int(i) for i in chunk]
            tps.append(t)
            raw = raw_scores(problem, tune.objective, traces, idx)
        except Exception as exc:  # numerical trouble: a failed (NaN) trial, study goes on
            return Evaluation(math.nan, math.nan, {"error": f"{type(exc).__name__}: {exc}"})
        value = combine(tune.objective, raw, reference)
        if step < len(chunks) - 1 and math.isfinite(value):
            trial.report(value, step)
            if trial.should_prune():
                trial.set_user_attr("raw", raw)
                raise optuna.TrialPruned()
    return Evaluation(value, float(np.mean(tps)), {"raw": raw})


def delete_study(tune: TuneConfig) -> bool:
    """Delete the stored study of ``tune.study_name`` (for a fresh start); False if absent."""
    import optuna

    try:
        optuna.delete_study(study_name=tune.study_name, storage=storage_url(tune.storage))
    except KeyError:
        return False
    return True
