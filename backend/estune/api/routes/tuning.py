"""/api/tuning: automatic tuning studies (Optuna) started from the dashboard's settings.

``POST /api/tuning`` turns the Tune page's state (dataset, model, one estimator's current
config, what to fix or narrow, the objective, the number of trials) into a job file of kind
``tuning`` and submits it like ``POST /api/jobs``: it is stored before it runs, runs on the
local pool or Dask, and is cancelled with ``POST /api/jobs/{id}/cancel``. The study is named
after the job. ``GET /api/tuning/{study}`` reads the study live from its Optuna storage while
the job runs. (Saved hand tunings are a different resource: ``/api/tunings``.)
"""

from __future__ import annotations

import re
import uuid
from datetime import UTC, datetime
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from sqlalchemy import select

from estune.experiments.spec import DatasetSpec, ModelSpec, X0Spec
from estune.tuning.objectives import ObjectiveSpec
from estune.tuning.space import Override

from ..deps import Service, require_token, service
from ..errors import ApiError, invalid
from ..schemas import ApiModel, JobRow, Json, errors

router = APIRouter(prefix="/tuning", tags=["tuning"])

STUDY_NAME = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$"
STUDY = Path(pattern=STUDY_NAME, description="study name (the job's name)")


class TuningStart(BaseModel):
    """A study from the Tune page's settings. ``base`` is the estimator card's config (its
    sliders); every numeric entry of it is searched log-uniformly within ``base / spread ..
    base · spread`` unless ``overrides`` fixes or narrows it. Values are taken as typed
    (strict): ``false`` is not a count, ``"100"`` not a number."""

    model_config = ConfigDict(extra="forbid", strict=True)

    #: a registered dataset's name, or a simulated dataset as job files give it
    dataset: str | DatasetSpec = Field(examples=["battery-soc-sim"])
    #: a model name, or ``{name, params, Ts, substeps}``
    model: str | ModelSpec = Field(examples=["battery"])
    estimator: str = Field(max_length=40, examples=["ekf"])
    base: dict[str, Any] = Field(examples=[{"P0": [0.1, 0.01, 1e-5, 1e-5, 1e4],
                                            "Q": [1e-2, 1e-12, 1e-6, 1e-6, 1e-2],
                                            "R": [1e-3]}])
    #: per field (``"R"``) or entry (``"Q[1]"``): ``{fixed}``, ``{low, high}``, ``{choices}``
    overrides: dict[str, Override] = Field(default_factory=dict,
                                           examples=[{"Q[1]": {"fixed": 1e-12}}])
    spread: float = Field(default=100.0, gt=1.0, le=1e12)
    #: armse (needs truth), residual_rmse, nis, whiteness, smoothness or a kind the model
    #: declares (``GET /api/models``: ``objectives``); ``time_per_sample: true`` adds time per
    #: sample as a second objective (a Pareto front)
    objective: ObjectiveSpec = Field(default_factory=ObjectiveSpec)
    #: the study's total number of trials (at most the server's ESTUNE_MAX_RUNS_PER_JOB)
    n_trials: int = Field(default=50, ge=1)
    sampler: str = Field(default="tpe", pattern=r"^(tpe|random)$")
    seed: int = Field(default=0, ge=0)
    #: Monte Carlo (simulated datasets only): realisations per trial, first seed, noise level
    realisations: int = Field(default=1, ge=1)
    base_seed: int = Field(default=0, ge=0)
    noise: float = Field(default=0.0, ge=0)
    #: held-out realisations for the final comparison (simulated datasets only)
    eval_realisations: int = Field(default=0, ge=0, le=1000)
    #: initial estimate; default: ``base.x0`` if set, else the dataset's truth / nominal
    x0: X0Spec | None = None
    #: the study's (and job's) name; default ``tune-<dataset>-<estimator>-<time>``
    name: str | None = Field(default=None, pattern=STUDY_NAME)
    #: continue a stored study of that name instead of answering 409
    resume: bool = False
    #: wall-clock limit of the job [s] (capped by the server's ESTUNE_JOB_TIME_LIMIT_S)
    time_limit_s: float | None = Field(default=None, gt=0)


class TuningStarted(ApiModel):
    job: JobRow
    study: str = Field(description="the study's name (GET /api/tuning/{study})")


class StudyRow(ApiModel):
    study: str
    directions: list[str] = Field(description="'minimize' per objective")
    n_trials: int = Field(description="trials stored so far (queued slots included)")
    started_at: str | None
    job_id: str | None = None
    status: str | None = None
    estimator: str | None = None
    n_trials_target: int | None = None


class TrialOut(ApiModel):
    number: int
    state: str = Field(description="WAITING, RUNNING, COMPLETE, PRUNED or FAIL")
    value: float | None = Field(description="the objective (lower is better); null if none")
    time_per_sample_s: float | None
    params: dict[str, Any] = Field(description="sampled entries, e.g. {'Q[2]': 1e-6}")
    raw: Json | None = Field(description="per-variable scores behind the value")
    error: str | None
    base: bool = Field(description="the base config's trial (the scale of the scores)")
    duration_s: float | None


class HistoryPoint(ApiModel):
    number: int
    value: float
    best: float = Field(description="lowest value up to and including this trial")


class Importance(ApiModel):
    param: str
    importance: float


class Importances(ApiModel):
    available: bool
    values: list[Importance] = Field(description="largest first, summing to 1")
    reason: str | None = Field(description="why there are none (yet)")
    target: str | None = None


class BestTrial(ApiModel):
    number: int
    value: float
    time_per_sample_s: float | None
    params: dict[str, Any]
    raw: Json | None
    config: Json | None = Field(description="full estimator config for the settings form")
    config_reason: str | None


class StudyView(ApiModel):
    study: str
    directions: list[str]
    counts: dict[str, int] = Field(description="trials per state")
    finished: int = Field(description="trials complete, pruned or failed")
    trials: list[TrialOut]
    history: list[HistoryPoint]
    best: BestTrial | None
    pareto: list[TrialOut] | None = Field(description="objective vs time per sample front")
    importances: Importances
    reference: Json | None = Field(description="the base config's raw scores")
    space: list[Json] | None = Field(description="the search space's parameters")
    job: JobRow | None
    estimator: str | None
    n_trials_target: int | None
    objective: Json | None


def service_storage(svc: Service, storage: str | None = None) -> str:
    """The Optuna storage of a study: ``storage`` as its job gave it, else the service's
    default beside its database, resolved as the workers resolve it."""
    from estune.tuning.study import storage_url

    return storage_url(storage, database_url=svc.settings.db_url,
                       data_dir=svc.settings.data_dir)


def _dataset_spec(body: TuningStart) -> DatasetSpec:
    if isinstance(body.dataset, DatasetSpec):
        return body.dataset
    if not re.match(r"^[a-z0-9][a-z0-9._-]{0,63}$", body.dataset):
        raise ApiError(422, f"dataset: {body.dataset!r} is not a dataset name", field="dataset")
    return DatasetSpec(name=body.dataset)


def _check_dataset(body: TuningStart, ds_spec: DatasetSpec, model: ModelSpec) -> list[str]:
    """A registered dataset: it exists, has the model's channels, truth for ``armse``, and is
    one recording (no Monte Carlo over it). Returns the default ``armse`` variables: the
    model's declared ones with truth (real data may have truth for some states only)."""
    from estune.models import get_model
    from estune.tuning.catalogue import default_variables

    m = get_model(model.name)
    if ds_spec.name is None:
        return default_variables(m)
    from estune.data.binding import bind
    from estune.data.registry import load_dataset

    ds = load_dataset(ds_spec.name)  # DatasetNotFoundError -> 404 naming the dataset
    try:
        b = bind(m, ds)  # channels by name, units where both declare them
    except ValueError as exc:
        raise ApiError(422, f"dataset: {exc}", field="dataset") from None
    if body.objective.kind == "armse" and b.X is None:
        raise ApiError(422, f"objective.kind: 'armse' needs ground truth and {ds_spec.name!r} "
                       "has none; use residual_rmse, nis or whiteness", field="objective.kind")
    if body.realisations > 1 or body.noise > 0 or body.eval_realisations > 0:
        raise ApiError(422, "realisations: a registered dataset is one recording; Monte Carlo "
                       "realisations, noise and held-out sets need a simulated dataset",
                       field="realisations")
    return default_variables(m, b.truth_states) if b.truth_states else []


def build_job(body: TuningStart, svc: Service) -> dict[str, Any]:
    """The ``tuning`` job file for a request (validated field by field, so a 422 names the
    request's field rather than the job file's)."""
    from estune import estimators
    from estune.models import model_names
    from estune.tuning import TuneConfig

    model = body.model if isinstance(body.model, ModelSpec) else ModelSpec(name=body.model)
    if model.name not in model_names():
        raise ApiError(422, f"model: no model named {model.name!r}", field="model")
    if body.estimator not in estimators.estimator_names():
        raise ApiError(422, f"estimator: unknown estimator {body.estimator!r}; known: "
                       f"{estimators.estimator_names()}", field="estimator")
    base = {k: v for k, v in body.base.items() if k != "estimator"}
    try:
        estimators.parse_config({**base, "estimator": body.estimator})
    except ValidationError as exc:
        raise invalid(exc, "base") from None
    limit = svc.settings.max_runs_per_job
    if body.n_trials > limit:
        raise ApiError(422, f"n_trials: {body.n_trials} trials, over the server's limit of "
                       f"{limit}", field="n_trials")
    _check_objective(body, model)
    ds_spec = _dataset_spec(body)
    variables = _check_dataset(body, ds_spec, model)
    objective = body.objective.model_dump()
    if objective["kind"] == "armse" and not objective["variables"] and variables:
        objective["variables"] = variables
    tune = {"estimator": body.estimator, "base": "base", "spread": body.spread,
            "overrides": {k: v.model_dump(exclude_none=True) for k, v in body.overrides.items()},
            "objective": objective, "n_trials": body.n_trials, "sampler": body.sampler,
            "seed": body.seed}
    try:  # the same checks the job will make, answered with the request's field names
        TuneConfig.model_validate({**tune, "base": base})
    except ValidationError as exc:
        raise _tune_error(exc) from None
    name = body.name or _default_name(ds_spec, body.estimator)
    x0 = body.x0
    if x0 is None and isinstance(base.get("x0"), list):
        # the sliders' run starts at the card's x0; the study must score the same filter
        x0 = X0Spec(fixed=[float(v) for v in base["x0"]])
    tune["study_name"] = name
    return {
        "job": name, "kind": "tuning",
        "title": f"Auto-tune {body.estimator.upper()} on {ds_spec.name or ds_spec.simulate}",
        "description": "Started from the Tune page (POST /api/tuning).",
        "model": model.model_dump(exclude_none=True),
        "dataset": ds_spec.model_dump(exclude_none=True, exclude_defaults=True),
        "noise": [body.noise], "realisations": body.realisations, "base_seed": body.base_seed,
        "x0": x0.model_dump(exclude_none=True, exclude_defaults=True) if x0 else {"truth": True},
        "estimators": [{"estimator": body.estimator, "label": "base", "config": base}],
        "metrics": {"variables": list(objective["variables"]),
                    "armse_last": body.objective.armse_last},
        "options": {"tune": tune, "eval_realisations": body.eval_realisations},
    }


def _check_objective(body: TuningStart, model: ModelSpec) -> None:
    """The objective's kind is one the model offers (a model-specific kind such as
    ``coulomb_soc`` needs the model's ``tuning`` declaration)."""
    from estune.models import model_class
    from estune.tuning.catalogue import check_kind

    try:
        check_kind(model_class(model.name), body.objective.kind)
    except ValueError as exc:
        raise ApiError(422, str(exc), field="objective.kind") from None


def _tune_error(exc: ValidationError) -> ApiError:
    """A TuneConfig error as a 422 naming the request's field (model-level validators name
    it in their message: ``overrides.Q[9]: the base config's Q has no entry 9``)."""
    err = exc.errors()[0]
    msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
    loc = ".".join(str(p) for p in err.get("loc", ()))
    if not loc:
        return ApiError(422, msg, field=msg.split(":", 1)[0] if ":" in msg else "")
    leaf = loc.rsplit(".", 1)[-1]
    text = f"{loc.rsplit('.', 1)[0]}.{msg}" if msg.startswith(leaf + ":") and "." in loc \
        else f"{loc}: {msg}"
    return ApiError(422, text, field=loc)


def _default_name(ds: DatasetSpec, estimator: str) -> str:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    src = re.sub(r"[^A-Za-z0-9_.-]", "-", ds.name or ds.simulate or "data")[:40]
    return f"tune-{src}-{estimator}-{stamp}-{uuid.uuid4().hex[:4]}"


def _study_exists(url: str, name: str) -> bool:
    from estune.tuning.inspect import list_studies

    return any(s["study"] == name for s in list_studies(url))


def _job_of(svc: Service, study: str) -> Any:
    """The newest tuning job whose study is ``study`` (None: a study made elsewhere)."""
    from estune.store.tables import Job

    with svc.db.session() as s:
        rows = list(s.scalars(select(Job).where(Job.kind == "tuning")
                              .order_by(Job.created_at.desc()).limit(500)))
    for j in rows:
        tune = ((j.spec or {}).get("options") or {}).get("tune") or {}
        if tune.get("study_name", j.name) == study:
            return j
    return None


def _job_tune(job: Any) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """(base config with ``estimator``, raw tune options) of a tuning job's spec."""
    spec = job.spec or {}
    tune = dict((spec.get("options") or {}).get("tune") or {})
    base = tune.get("base")
    if isinstance(base, str):
        entry = next((e for e in spec.get("estimators") or [] if e.get("label") == base), None)
        base = dict(entry.get("config") or {}) if entry else None
        tune.setdefault("estimator", entry.get("estimator") if entry else None)
    if isinstance(base, dict):
        base = {"estimator": tune.get("estimator"), **base}
    return base, tune


@router.post("", status_code=201, dependencies=[Depends(require_token)],
             response_model=TuningStarted, responses=errors(401, 404, 409, 413, 422))
def start(body: TuningStart, svc: Service = Depends(service)) -> dict[str, Any]:
    """Start a study: validate, build a ``tuning`` job and submit it to the job manager.

    Answers 201 ``{"job": <job as GET /api/jobs/{id}>, "study": <name>}``. Errors are JSON
    naming the field: 422 for an invalid field (``base.R``, ``overrides.Q[9]``,
    ``n_trials`` over the server's limit, ``objective.kind: armse`` on data without truth),
    404 for an unknown dataset, 409 when a study of that name exists and ``resume`` is off.
    """
    from estune.execution.manager import JobRejectedError

    from .jobs import job_row

    spec = build_job(body, svc)
    name = spec["job"]
    if not body.resume and _study_exists(service_storage(svc), name):
        raise ApiError(409, f"name: a study called {name!r} exists (set resume to continue it)",
                       field="name")
    try:
        job_id = svc.jobs.submit(spec, time_limit_s=body.time_limit_s)
    except JobRejectedError as exc:
        msg = str(exc)
        raise ApiError(422, msg, field=msg.split(":", 1)[0]) from None
    return {"job": job_row(svc, job_id), "study": name}


@router.get("", response_model=list[StudyRow])
def list_studies(svc: Service = Depends(service)) -> list[dict[str, Any]]:
    """Studies in the service's storage, newest first: ``study``, ``directions``,
    ``n_trials`` (stored so far), ``started_at`` and, when a job ran it, ``job_id``,
    ``status``, ``estimator`` and ``n_trials_target``."""
    from estune.store.tables import Job
    from estune.tuning.inspect import list_studies as studies

    rows = studies(service_storage(svc))
    with svc.db.session() as s:
        jobs = list(s.scalars(select(Job).where(Job.kind == "tuning")
                              .order_by(Job.created_at.desc()).limit(500)))
    by_study: dict[str, Any] = {}
    for j in jobs:
        _base, tune = _job_tune(j)
        by_study.setdefault(tune.get("study_name", j.name), (j, tune))
    for r in rows:
        hit = by_study.get(r["study"])
        if hit is not None:
            j, tune = hit
            r.update(job_id=j.id, status=j.status, estimator=tune.get("estimator"),
                     n_trials_target=tune.get("n_trials"))
    return rows


@router.get("/{study}", response_model=StudyView, responses=errors(404, 422))
def study_detail(study: Annotated[str, STUDY], svc: Service = Depends(service)
                 ) -> dict[str, Any]:
    """One study, read live from its storage (poll it while the job runs).

    - ``job``: the job that runs it (status, progress, error) or null; ``n_trials_target``:
      the study's total; ``finished``: trials complete, pruned or failed so far.
    - ``trials``: ``[{number, state, value, time_per_sample_s, params, raw, error, base,
      duration_s}]`` (``value`` is the objective; ``base`` marks the base config's trial).
    - ``history``: ``[{number, value, best}]`` of complete trials, ``best`` the running best.
    - ``importances``: ``{available, values: [{param, importance}] largest first, reason}``
      (fANOVA of Optuna's ``get_param_importances``; only after a few complete trials).
    - ``pareto``: the Pareto front (objective vs time per sample) when the study has two
      objectives, else null.
    - ``best``: ``{number, value, params, config}``; ``config`` is the full estimator config
      (``estimator`` included) ready for the settings form, null with ``config_reason`` when
      the study's base config is unknown.
    """
    from estune.tuning.inspect import study_view

    from .jobs import job_row

    job = _job_of(svc, study)
    base, tune = _job_tune(job) if job is not None else (None, {})
    url = service_storage(svc, tune.get("storage"))
    try:
        view = study_view(url, study, base=base)
    except KeyError:
        if job is None:
            raise ApiError(404, f"study: no study named {study!r}", field="study") from None
        # the job is queued or has not reached its first trial yet
        view = {"study": study, "directions": [], "counts": {}, "finished": 0, "trials": [],
                "history": [], "best": None, "pareto": None, "reference": None,
                "space": None, "importances": {"available": False, "values": [],
                                               "reason": "the study has not started yet"}}
    view["job"] = job_row(svc, job.id) if job is not None else None
    view["estimator"] = (base or {}).get("estimator")
    view["n_trials_target"] = tune.get("n_trials")
    view["objective"] = tune.get("objective")
    return view
