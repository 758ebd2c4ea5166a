"""Tuning studies on Optuna with RDB storage (:func:`storage_url`: beside the service's
database unless a ``storage`` URL is given), so an interrupted study resumes with its finished
trials and several workers can share one study.

Distributed form: :func:`prepare_study` (one caller) queues the study's trials as WAITING
slots; any number of workers run :func:`run_trials`, each taking slots atomically until none is
left; :func:`study_result` reads the outcome. A worker that dies leaves its trial RUNNING
without heartbeats; another worker marks it FAIL after ``stale_after_s``, so the study still
ends with exactly ``n_trials`` finished trials (COMPLETE, PRUNED or FAIL), none run twice.

``n_trials`` is the study's total: resuming a study that has 120 of 200 finished trials runs
the missing 80. The reference scores (the base config's, which make multi-variable ARMSE
dimensionless) are stored in the study's user attributes, so a resumed study keeps comparing
on the same scale.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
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
    #: a RUNNING trial without a heartbeat for this long [s] is marked FAIL (its worker died)
    stale_after_s: int = Field(default=60, ge=2, le=3600)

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


def storage_url(storage: str | None, *, database_url: str | None = None,
                data_dir: str | Path | None = None) -> str:
    """THE resolution of a study's Optuna storage (workers, CLI and API views all use it).

    ``storage`` as given; else beside the service's database (``database_url``, default
    ``ESTUNE_DATABASE_URL``): on PostgreSQL the same database in a schema of its own,
    ``<store schema>_optuna`` (``estune_optuna`` when the store uses the default schema),
    because Optuna's Alembic version table ``alembic_version`` has the same name as the
    store's; on SQLite the file ``tuning.db`` in the store file's folder, or in ``data_dir``
    (default ``ESTUNE_DATA_DIR``) when no database is configured. Creates the folder or
    schema it names."""
    if storage:
        return storage
    db = database_url if database_url is not None else os.environ.get("ESTUNE_DATABASE_URL")
    if db and db.startswith("postgresql"):
        return _postgres_optuna_url(db)
    if db and db.startswith("sqlite:///") and db != "sqlite:///:memory:":
        base = Path(db.removeprefix("sqlite:///")).parent
    elif data_dir is not None:
        base = Path(data_dir)
    elif os.environ.get("ESTUNE_DATA_DIR"):
        base = Path(os.environ["ESTUNE_DATA_DIR"])
    else:
        from estune.settings import default_data_dir

        base = default_data_dir()
    base.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(base / 'tuning.db').as_posix()}"


_SEARCH_PATH = re.compile(r"-c\s*search_path\s*=\s*([^\s]+)")
_SCHEMAS_MADE: set[str] = set()


def _postgres_optuna_url(db: str) -> str:
    """``db`` with ``options=-csearch_path=<schema>_optuna``; the schema is created once."""
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    url = make_url(db)
    options = str(url.query.get("options", ""))
    m = _SEARCH_PATH.search(options)
    first = m.group(1).split(",")[0].strip('"') if m else ""
    schema = f"{first}_optuna" if first and first != "public" else "estune_optuna"
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,62}", schema):
        raise ValueError(f"database_url: search_path schema {first!r} is not a plain name")
    rest = _SEARCH_PATH.sub("", options).strip()
    new = url.update_query_dict({"options": f"{rest} -csearch_path={schema}".strip()})
    out = new.render_as_string(hide_password=False)
    if out not in _SCHEMAS_MADE:
        engine = create_engine(url)
        try:
            with engine.begin() as conn:
                conn.execute(text(f'CREATE SCHEMA IF NOT EXISTS "{schema}"'))
        finally:
            engine.dispose()
        _SCHEMAS_MADE.add(out)
    return out


def open_storage(url: str, tune: TuneConfig | None = None) -> Any:
    """Optuna's RDBStorage on ``url`` with heartbeats: a trial whose worker died (no heartbeat
    for ``stale_after_s``) is marked FAIL by the next worker instead of staying RUNNING."""
    import warnings

    import optuna

    stale = tune.stale_after_s if tune is not None else 60
    kwargs: dict[str, Any] = ({"connect_args": {"timeout": 60}} if url.startswith("sqlite")
                              else {"pool_pre_ping": True})
    if url.startswith("sqlite:///"):
        _sqlite_wal(url.removeprefix("sqlite:///"))
    from sqlalchemy.exc import IntegrityError, OperationalError

    for attempt in range(5):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.storages.RDBStorage(url, engine_kwargs=kwargs,
                                                  heartbeat_interval=max(1, stale // 6),
                                                  grace_period=stale)
        except (OperationalError, IntegrityError):
            # two processes creating Optuna's tables at once (first use of a storage): one
            # loses the race ("table already exists"); the tables are there on the next try
            if attempt == 4:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def _sqlite_wal(path: str) -> None:
    # WAL lets the API read a study while workers write it (the mode is stored in the file)
    import sqlite3

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(path, timeout=60)
    try:
        # switching needs the file to itself (SQLite answers "locked" at once, without waiting
        # the timeout, while workers write); once switched, reading the mode needs no lock
        for attempt in range(50):
            if con.execute("PRAGMA journal_mode").fetchone()[0] == "wal":
                return
            try:
                con.execute("PRAGMA journal_mode=WAL")
            except sqlite3.OperationalError:
                if attempt == 49:
                    raise
                time.sleep(0.1)
    finally:
        con.close()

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
    #: the ARMSE definition of the study's scores (see :func:`study_definition`)
    armse_definition: str = "conventional"


def study_definition(tune: TuneConfig, study: Any) -> str:
    """The ARMSE definition a study scores with: the one recorded when it was created; a
    study created before definitions were recorded already holds base scores (``reference``)
    in the thesis's, which it keeps so its trials stay comparable."""
    stored = study.user_attrs.get("armse_definition")
    if stored is not None:
        return str(stored)
    if study.user_attrs.get("reference") is not None:
        return "thesis"
    return tune.objective.armse_definition


def with_definition(tune: TuneConfig, definition: str) -> TuneConfig:
    """``tune`` whose objective uses the ARMSE ``definition``."""
    if definition == tune.objective.armse_definition:
        return tune
    objective = tune.objective.model_copy(update={"armse_definition": definition})
    return tune.model_copy(update={"objective": objective})


def _trial_record(t: Any) -> dict[str, Any]:
    vals = t.values if t.values is not None else None
    return {"number": t.number, "state": t.state.name,
            "value": vals[0] if vals else None,
            "time_per_sample_s": t.user_attrs.get("time_per_sample_s"),
            "params": dict(t.params), "raw": t.user_attrs.get("raw"),
            "worker": t.user_attrs.get("worker"),
            "duration_s": t.duration.total_seconds() if t.duration is not None else None,
            "start": t.datetime_start.isoformat() if t.datetime_start else None,
            "complete": t.datetime_complete.isoformat() if t.datetime_complete else None}


def _sampler(tune: TuneConfig, part: int) -> Any:
    import optuna

    seed = tune.seed + 7919 * part  # parallel workers must not draw the same random trials
    if tune.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    # constant liar: a running trial counts as bad, so parallel workers spread out
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)


def _load(tune: TuneConfig, storage: Any, part: int = 0) -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=10) if tune.prune_chunks > 1 \
        else optuna.pruners.NopPruner()
    multi = tune.objective.time_per_sample
    return optuna.create_study(
        study_name=tune.study_name, storage=storage, load_if_exists=True,
        sampler=_sampler(tune, part), pruner=pruner,
        directions=["minimize", "minimize"] if multi else ["minimize"])


def prepare_study(tune: TuneConfig, url: str, n_trials: int | None = None) -> int:
    """Create the study (once) and queue trial slots until it holds ``n_trials`` trials.

    Every trial is a queued (WAITING) slot that exactly one worker takes (an atomic state
    change in the database), so K workers together run exactly ``n_trials`` trials: none is
    run twice and none beyond the total. Trial 0 is the base config. Database work only (no
    estimator runs): the caller is the one process that fans the study out. Returns the
    number of slots added."""
    total = n_trials if n_trials is not None else tune.n_trials
    space = tune.space()
    rdb = open_storage(url, tune)
    study = _load(tune, rdb)
    have = len(study.get_trials(deepcopy=False))
    added = 0
    if have == 0:
        study.set_user_attr("space", space.describe())
        study.set_user_attr("armse_definition", tune.objective.armse_definition)
        study.enqueue_trial(space.values_of(space.base))  # trial 0 = the base config
        have = added = 1
    for _ in range(total - have):
        study.enqueue_trial({})
        added += 1
    rdb.engine.dispose()  # no pooled connection survives into forked workers
    return added


class _Heartbeat:
    """Records a trial's heartbeat every ``interval`` s in a thread while the trial runs."""

    def __init__(self, storage: Any, trial_id: int) -> None:
        import threading

        self.storage, self.trial_id = storage, trial_id
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True,
                                        name=f"estune-heartbeat-{trial_id}")

    def _beat(self) -> None:
        interval = self.storage.get_heartbeat_interval()
        while not self._stop.wait(interval):
            with contextlib.suppress(Exception):  # a database hiccup: the next beat retries
                self.storage.record_heartbeat(self.trial_id)

    def __enter__(self) -> _Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *_exc: Any) -> None:
        self._stop.set()
        self._thread.join(timeout=10)


def _pop_slot(rdb: Any, storage: Any, study_id: int, target: int) -> int | None:
    """Take one queued trial (WAITING -> RUNNING); None when the study is full.

    One conditional UPDATE per attempt, so exactly one worker gets a slot on SQLite too
    (Optuna's own pop reads, then writes: two SQLite processes can both take a trial)."""
    from datetime import UTC, datetime

    from optuna.storages._rdb.models import TrialModel
    from optuna.trial import TrialState
    from sqlalchemy import update

    trials = storage.get_all_trials(study_id, deepcopy=False)
    if sum(1 for t in trials if t.state != TrialState.WAITING) >= target:
        return None
    table = TrialModel.__table__
    for t in trials:
        if t.state != TrialState.WAITING:
            continue
        tid = storage.get_trial_id_from_study_id_trial_number(study_id, t.number)
        # the heartbeat first: a trial is never RUNNING without one, so it can go stale
        storage.record_heartbeat(tid)
        with rdb.engine.begin() as conn:
            taken = conn.execute(
                update(table).where(table.c.trial_id == tid,
                                    table.c.state == TrialState.WAITING)
                .values(state=TrialState.RUNNING,
                        datetime_start=datetime.now(UTC).replace(tzinfo=None))).rowcount
        if taken == 1:
            return int(tid)
    return None


def _fail_stale(study: Any) -> None:
    import warnings

    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)


def _reference(problem: Problem, tune: TuneConfig, study: Any) -> dict[str, float]:
    """The base config's raw scores, stored once in the study (the scale of every trial).
    Several workers may compute it at once: the evaluation is deterministic, and every worker
    goes on with the stored value."""
    reference = study.user_attrs.get("reference")
    if reference is not None:
        return dict(reference)
    space = tune.space()
    ref = evaluate(problem, tune.objective, space.base)
    if "raw" not in ref.details:
        raise ValueError(f"base: the base config does not run on this problem "
                         f"({ref.details.get('error', 'no result')})")
    stored = study.user_attrs.get("reference")
    if stored is None:
        study.set_user_attr("reference", ref.details["raw"])
        stored = ref.details["raw"]
    return dict(stored)


def run_trials(problem: Problem, tune: TuneConfig, url: str, n_trials: int | None = None,
               part: int = 0, worker: str | None = None, progress: Any = None,
               wait_for_others: bool = True) -> int:
    """One worker's share of a study: take queued trials and run them until none is left
    (:func:`prepare_study` queued them), then (``wait_for_others``) wait until no trial is
    RUNNING any more, failing those whose worker died, so that when every worker has
    returned the study holds ``n_trials`` finished trials. Returns how many trials this
    worker ran. ``worker`` (default ``pid-<pid>``) and the pid go into each trial's user
    attributes."""
    import optuna
    from optuna.trial import TrialState

    total = n_trials if n_trials is not None else tune.n_trials
    # one (caching) storage object for the study, the Trial and the slot queue
    rdb = open_storage(url, tune)
    storage: Any = optuna.storages.get_storage(rdb)
    study = _load(tune, storage, part)
    tune = with_definition(tune, study_definition(tune, study))
    study_id = storage.get_study_id_from_name(tune.study_name)
    space = tune.space()
    multi = tune.objective.time_per_sample
    reference = _reference(problem, tune, study)
    who = {"worker": worker or f"pid-{os.getpid()}", "pid": os.getpid(), "part": part}
    done = 0
    while True:
        _fail_stale(study)
        tid = _pop_slot(rdb, storage, study_id, total)
        if tid is None:
            break
        trial = optuna.trial.Trial(study, tid)
        trial.set_user_attr("worker", who)
        values: Any = None
        state: Any = None
        with _Heartbeat(storage, tid):
            try:
                config = space.suggest(trial)
                ev = _evaluate_pruned(problem, tune, config, reference, trial)
                trial.set_user_attr("raw", ev.details.get("raw"))
                trial.set_user_attr("time_per_sample_s", ev.time_per_sample_s)
                if "error" in ev.details:
                    trial.set_user_attr("error", ev.details["error"])
                if progress is not None:
                    progress(trial.number, ev)
                values = [ev.value, ev.time_per_sample_s] if multi else ev.value
            except optuna.TrialPruned:
                state = TrialState.PRUNED
            except (Exception, KeyboardInterrupt):
                study.tell(trial, state=TrialState.FAIL, skip_if_finished=True)
                raise
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a NaN score is a FAIL trial, not news
            # skip_if_finished: a worker that took this one for dead may have failed it
            study.tell(trial, values, state=state, skip_if_finished=True)
        done += 1
    while wait_for_others:
        _fail_stale(study)
        running = storage.get_all_trials(study_id, deepcopy=False,
                                         states=(TrialState.RUNNING,))
        if not running:
            break
        time.sleep(min(2.0, tune.stale_after_s / 6))
    return done


def study_result(tune: TuneConfig, url: str, new_trials: int = 0,
                 wall_s: float = 0.0) -> StudyResult:
    """Best config, every trial and (two objectives) the Pareto front, from storage."""
    import optuna

    space = tune.space()
    storage = open_storage(url, tune)
    study = _load(tune, storage)
    reference = study.user_attrs.get("reference") or {}
    definition = study_definition(tune, study)
    all_trials = study.get_trials(deepcopy=False)
    trials = [_trial_record(t) for t in all_trials]
    complete = [t for t in all_trials if t.state == optuna.trial.TrialState.COMPLETE
                and t.values is not None and math.isfinite(t.values[0])]
    if not complete:
        raise RuntimeError(f"study {tune.study_name!r}: no trial finished with a finite score")
    best = min(complete, key=lambda t: t.values[0])
    pareto = [_trial_record(t) for t in study.best_trials] if tune.objective.time_per_sample \
        else []
    return StudyResult(
        study_name=tune.study_name, storage=url, best_config=space.config_from(best.params),
        best_value=float(best.values[0]),
        best_details={"number": best.number, "raw": best.user_attrs.get("raw"),
                      "time_per_sample_s": best.user_attrs.get("time_per_sample_s")},
        reference=dict(reference), trials=trials, pareto=pareto, new_trials=new_trials,
        wall_s=wall_s, space=space.describe(), armse_definition=definition)


def run_study(problem: Problem, tune: TuneConfig, n_trials: int | None = None,
              progress: Any = None) -> StudyResult:
    """Run (or resume) the study in this process until it has ``n_trials`` finished trials
    (the serial form of :func:`prepare_study` + :func:`run_trials` + :func:`study_result`)."""
    url = storage_url(tune.storage)
    t0 = time.perf_counter()
    prepare_study(tune, url, n_trials)
    done = run_trials(problem, tune, url, n_trials, progress=progress)
    return study_result(tune, url, new_trials=done, wall_s=time.perf_counter() - t0)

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


def delete_study(tune: TuneConfig, url: str | None = None) -> bool:
    """Delete the stored study of ``tune.study_name`` (for a fresh start); False if absent."""
    import optuna

    try:
        optuna.delete_study(study_name=tune.study_name,
                            storage=open_storage(url or storage_url(tune.storage), tune))
    except KeyError:
        return False
    return True
