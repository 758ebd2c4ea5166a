"""The job manager: jobs are written to the store before anything runs, then one background
thread moves their runs through pending -> running -> succeeded/failed/cancelled.

* Durable: the store is the truth. At start, runs left "running" by a previous server are put
  back to "pending" and their jobs resume; runs already finished are never run again.
* Exactly once: a result is written with a conditional UPDATE (only if the run is not yet
  final) in the same transaction as its log line, so a late duplicate changes nothing.
* A run whose worker dies is retried up to ``run_attempts`` times, then failed with the reason.
* Cancel and job time limits stop queued and running tasks.
* Job kinds (experiments/kinds.py): a job is expanded into runs by its kind's ``expand``
  (estimation), scheduled in units of a Monte Carlo group; a kind that expands to nothing
  runs as one unit (its ``run``, or its fanned-out parts, execution/fanout.py). New kinds need
  no change here.

Scheduling lives here; storing results, the results document and the outputs of a finished
job in execution/persistence.py.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
import uuid
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import select, update

import estune
from estune.files import is_disk_full
from estune.settings import Settings
from estune.store import ArtifactStore, Database
from estune.store.tables import JOB_ACTIVE, RUN_FINAL, Job, JobLog, Run, utcnow

from .base import Executor, WorkerLostError
from .fanout import FanOut
from .outputs import OutputsTask
from .persistence import (
    WHOLE_JOB,
    ResultPersistence,
    _dataset_label,
    _noise_label,
    _rowcount,
    write_result_trace,
)

log = logging.getLogger("estune.jobs")

#: runs per unit of work (runs of a unit share data and are batched through CasADi map)
UNIT_SIZE = 8


class JobRejectedError(ValueError):
    """A job that cannot be accepted; the message names the field."""


@dataclass
class _Unit:
    key: str
    job_id: str
    run_ids: list[str]
    future: Future[Any]
    cancelled: bool = False
    #: fanned-out jobs (execution/fanout.py): "part" (with its index) or "combine"
    stage: str = ""
    part: int = -1
    #: results of this unit already stored (a full disk stops storing part-way)
    stored: int = 0
    #: its live files were drained (done once, even when storing is retried)
    drained: bool = False
    #: monotonic time before which storing is not retried (disk full)
    retry_at: float = 0.0


@dataclass
class _JobPlan:
    spec: Any  # experiments.spec.JobSpec
    runs: dict[str, Any] = field(default_factory=dict)  # run_id -> RunSpec


def _whole(runs: list[Run]) -> bool:
    """The job's one row: a kind that runs as one unit (not expanded into runs)."""
    return bool(runs) and runs[0].run_id == WHOLE_JOB


def _aware(dt: datetime | None) -> datetime | None:
    # SQLite returns naive datetimes for timezone-aware columns
    if dt is not None and dt.tzinfo is None:
        return dt.replace(tzinfo=UTC)
    return dt


class JobManager(ResultPersistence):
    def __init__(self, settings: Settings, db: Database, artifacts: ArtifactStore,
                 publish: Callable[[str, dict[str, Any]], None] | None = None,
                 executor_factory: Callable[[], Executor] | None = None) -> None:
        self.settings = settings
        self.db = db
        self.artifacts = artifacts
        self.publish = publish or (lambda _job, _event: None)
        self._executor_factory = executor_factory or self._default_executor
        self._executor: Executor | None = None
        self._executor_lock = threading.Lock()  # the job thread and API handlers both ask
        self._units: dict[str, _Unit] = {}
        self._plans: dict[str, _JobPlan] = {}
        self._fanouts: dict[str, FanOut] = {}  # job id -> parts of a fanned-out job
        self._outputs: dict[str, Future[Any]] = {}  # job id -> its report being drawn
        self._counter = itertools.count()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: the disk was full at the last attempt to store (logged once per condition)
        self._disk_full: str | None = None
        self._tick_error: str | None = None
        #: writes a run's trace artifact; replaceable (fault tests)
        self.write_trace: Callable[[ArtifactStore, str, Any], str] = write_result_trace
        from .live_tail import LiveTail

        #: live traces of running runs (files written by the workers, see live_tail.py)
        self.live = LiveTail(settings.data_dir, self.publish)

    # ---- lifecycle ---------------------------------------------------------------------------
    def _default_executor(self) -> Executor:
        if self.settings.dask_address:
            from .dask import DaskExecutor

            return DaskExecutor(self.settings.dask_address)
        from .local import LocalPool

        return LocalPool(self.settings.worker_count)

    @property
    def executor(self) -> Executor:
        with self._executor_lock:  # created once, even when two threads ask first
            if self._executor is None:
                self._executor = self._executor_factory()
            return self._executor

    def start(self) -> None:
        self.recover()
        self.live.start()
        self._thread = threading.Thread(target=self._loop, name="estune-jobs", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=15)
        self.live.stop()
        if self._executor is not None:
            self._executor.close()
            self._executor = None

    def recover(self) -> int:
        """Put runs a previous server left running back in the queue; returns how many."""
        with self.db.session() as s:
            active = list(s.scalars(select(Job.id).where(Job.status.in_(JOB_ACTIVE))))
            self.live.remove_stale(set(active))
            if not active:
                return 0
            n = _rowcount(s.execute(update(Run).where(Run.job_id.in_(active),
                                                      Run.status == "running")
                                    .values(status="pending")))
            for jid in active:
                msg = (f"server restarted: job re-queued ({n} runs were running)" if n
                       else "server restarted: job resumed")
                self._log(s, JobLog(job_id=jid, message=msg))
        return int(n or 0)

    # ---- submission --------------------------------------------------------------------------
    def submit(self, source: dict[str, Any] | str, time_limit_s: float | None = None) -> str:
        """Validate and store a job; it runs in the background. Raises JobRejectedError."""
        from pydantic import ValidationError

        from estune.experiments.kinds import job_kind
        from estune.experiments.runner import _read_source, load_job
        from estune.experiments.spec import JobError, JobSpec, format_validation_error

        try:
            try:
                job = JobSpec.model_validate(_read_source(source))
            except ValidationError as exc:
                raise JobError(format_validation_error(exc)) from None
            # the server's limits, from counts, before any model, seed list or run is built
            job = self._server_limits(job)
            job = load_job(job)
        except ValueError as exc:
            raise JobRejectedError(str(exc)) from None
        self._check_limits(job)
        runs = job_kind(job.kind).expand(job)
        limit = min(time_limit_s or self.settings.job_time_limit_s,
                    self.settings.job_time_limit_s)
        job_id = uuid.uuid4().hex
        spec = job.model_dump(mode="json")
        with self.db.session() as s:
            s.add(Job(id=job_id, name=job.job, kind=job.kind, spec=spec, status="queued",
                      n_runs=len(runs) or 1, time_limit_s=limit,
                      software_version=estune.__version__))
            s.flush()
            if runs:
                for r in runs:
                    e = r.estimator
                    s.add(Run(id=f"{job_id}:{r.run_id}", job_id=job_id, run_id=r.run_id,
                              estimator=e.estimator, label=e.label, model=r.model.name,
                              dataset=_dataset_label(r.dataset), seed=r.seed,
                              noise=_noise_label(r.noise),
                              config={"estimator": e.estimator, **e.config}))
            else:
                s.add(Run(id=f"{job_id}:{WHOLE_JOB}", job_id=job_id, run_id=WHOLE_JOB,
                          estimator=job.kind, label=job.kind, model=job.model.name,
                          dataset=_dataset_label(job.dataset)))
            self._log(s, JobLog(job_id=job_id, message=f"submitted: {len(runs) or 1} runs"))
        self._plans[job_id] = _JobPlan(job, {r.run_id: r for r in runs})
        self.publish(job_id, {"type": "status", "status": "queued"})
        self._wake.set()
        return job_id

    def _server_limits(self, job: Any) -> Any:
        """Limits a job file cannot raise, checked from counts (nothing expanded): the
        realisations, samples per run and what the kind counts (``server_limits``: runs of an
        estimation job, trials and the study's storage of a tuning job). Returns the job
        with its ``limits`` lowered to the server's (the workers enforce those)."""
        st = self.settings
        n_mc = job.n_seeds
        if n_mc > st.max_monte_carlo:
            raise JobRejectedError(f"realisations: {n_mc} Monte Carlo realisations, over the "
                                   f"server's limit of {st.max_monte_carlo}")
        fields = type(job.limits).model_fields
        for key, cap in (("max_samples", st.max_job_samples), ("max_runs", st.max_runs_per_job)):
            v = getattr(job.limits, key)
            # a value the job asked for is refused; the schema's default (which a dumped spec
            # carries) is lowered to the server's below
            if v > cap and v != fields[key].default:
                raise JobRejectedError(f"limits.{key}: {v} is over the server's limit of {cap}")
        from estune.experiments.kinds import job_kind

        job_kind(job.kind).server_limits(job, st)  # JobError naming the field
        lowered = {"max_samples": min(job.limits.max_samples, st.max_job_samples),
                   "max_runs": min(job.limits.max_runs, st.max_runs_per_job)}
        return job.model_copy(update={"limits": job.limits.model_copy(update=lowered)})

    def _check_limits(self, job: Any) -> None:
        st = self.settings
        from estune.estimators import capabilities_of

        for i, e in enumerate(job.estimators):
            # each estimator declares which of its fields a server setting bounds
            for key, name in capabilities_of(e.estimator).bounded_fields.items():
                v, limit = e.config.get(key), getattr(st, name)
                if isinstance(v, int | float) and v > limit:
                    raise JobRejectedError(f"estimators[{i}].config.{key}: {v} is over the "
                                           f"server's limit of {limit} ({name})")

    def cancel(self, job_id: str) -> bool:
        """Ask a job to stop; False if it had already finished."""
        with self.db.session() as s:
            job = s.get(Job, job_id)
            if job is None:
                raise KeyError(job_id)
            if job.status not in JOB_ACTIVE:
                return False
            job.cancel_requested = True
            self._log(s, JobLog(job_id=job_id, message="cancel requested"))
        self._wake.set()
        return True


    # ---- the loop ----------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            try:
                self.tick()
            except Exception as exc:  # the loop must survive anything (a database hiccup)
                msg = f"{type(exc).__name__}: {exc}"
                if msg != self._tick_error:  # one traceback per condition, not per tick
                    log.exception("job manager tick failed")
                self._tick_error = msg
            else:
                if self._tick_error is not None:
                    log.warning("job manager tick works again (was: %s)", self._tick_error)
                self._tick_error = None

    def tick(self) -> None:
        """One pass: collect finished units, enforce cancel/time limits, dispatch, finish."""
        self._collect()
        self._police()
        self._dispatch()
        self._finish_jobs()

    def _plan(self, job_id: str) -> _JobPlan:
        plan = self._plans.get(job_id)
        if plan is None:
            from estune.experiments.kinds import job_kind
            from estune.experiments.runner import load_job

            with self.db.session() as s:
                stored = s.scalar(select(Job.spec).where(Job.id == job_id))
            if stored is None:
                raise KeyError(f"job {job_id} is gone")
            spec = load_job(stored)
            runs = job_kind(spec.kind).expand(spec)
            plan = self._plans[job_id] = _JobPlan(spec, {r.run_id: r for r in runs})
        return plan

    def _dispatch(self) -> None:
        free = self.executor.capacity + 1 - len(self._units)
        if free <= 0:
            return
        inflight = {rid for u in self._units.values() for rid in u.run_ids}
        # ids only: every tick reads the active jobs, and parsing each one's stored spec
        # (JSON) cost the loop more than it dispatched once a backlog had formed
        with self.db.session() as s:
            job_ids = list(s.scalars(select(Job.id).where(Job.status.in_(JOB_ACTIVE),
                                                          Job.cancel_requested.is_(False))
                                     .order_by(Job.created_at)))
        for job_id in job_ids:
            if free <= 0:
                return
            try:
                plan = self._plan(job_id)
            except Exception as exc:
                self._fail_job(job_id, f"spec: the stored job no longer loads: {exc}")
                continue
            with self.db.session() as s:
                pending = [r for r in s.scalars(select(Run).where(Run.job_id == job_id,
                                                                   Run.status == "pending")
                                                .order_by(Run.created_at, Run.id))
                           if r.id not in inflight]
            if not pending:
                continue
            for unit_runs in self._units_of(plan, pending)[:free]:
                self._start_unit(job_id, plan, unit_runs)
                free -= 1

    def _units_of(self, plan: _JobPlan, pending: list[Run]) -> list[list[Run]]:
        if _whole(pending):
            return [pending]
        from estune.experiments.runner import group_runs

        by_id = {r.run_id: r for r in pending}
        lost = [r.id for r in pending if r.run_id not in plan.runs]
        if lost:  # the stored job no longer expands to these ids (e.g. the code changed)
            self._fail_runs(pending[0].job_id or "", lost, "run: the job file no longer "
                            "expands to this run id; resubmit the job")
        specs = [plan.runs[r.run_id] for r in pending if r.run_id in plan.runs]
        units = []
        for group in group_runs(specs):
            for i in range(0, len(group), UNIT_SIZE):
                units.append([by_id[g.run_id] for g in group[i:i + UNIT_SIZE]])
        return units

    def _start_unit(self, job_id: str, plan: _JobPlan, runs: list[Run]) -> None:
        from .tasks import call, run_estimation_units, run_whole_job

        whole = _whole(runs)
        if whole and self._start_fan_out(job_id, plan, runs):
            return
        key = f"{job_id[:8]}-{next(self._counter)}"
        data_dir = str(self.settings.data_dir)
        ids = [r.id for r in runs]
        self._mark_started(job_id, ids)
        payload: tuple[Any, tuple[Any, ...], dict[str, Any]]
        live_dir = str(self.live.job_dir(job_id))
        if whole:
            payload = (run_whole_job, (plan.spec.model_dump(mode="json"),),
                       {"data_dir": data_dir, "live_dir": live_dir})
        else:
            payload = (run_estimation_units, ([plan.runs[r.run_id] for r in runs],),
                       {"data_dir": data_dir, "live_dir": live_dir})
        try:
            fut = self.executor.submit(key, call, payload)
        except Exception as exc:  # executor gone (e.g. Dask unreachable): back to the queue
            with self.db.session() as s:
                s.execute(update(Run).where(Run.id.in_(ids), Run.status == "running")
                          .values(status="pending"))
                self._log(s, JobLog(job_id=job_id, level="warning",
                                    message=f"executor: cannot submit ({exc}); will retry"))
            raise
        unit = _Unit(key, job_id, ids, fut)
        self._units[key] = unit
        self.live.watch(job_id, [(r.run_id, r.label) for r in runs])
        fut.add_done_callback(lambda _f: self._wake.set())
        self._progress(job_id)

    #: seconds between attempts to store a finished unit while the disk is full
    DISK_RETRY_S = 2.0

    def _collect(self) -> None:
        """Store what finished units returned. A unit stays in ``_units`` until everything
        it returned is stored: on a full disk it is kept and retried every DISK_RETRY_S
        (its runs stay ``running``, never dropped), and it goes on once space returns."""
        now = time.monotonic()
        for key, unit in list(self._units.items()):
            if not unit.future.done() or unit.retry_at > now:
                continue
            if not unit.drained:
                # the runs' last live chunks go out before their "run" events
                self.live.finish(unit.job_id, [i.split(":", 1)[1] for i in unit.run_ids])
                unit.drained = True
            if unit.cancelled:
                del self._units[key]
                continue
            try:
                self._unit_done(unit)
            except Exception as exc:
                if is_disk_full(exc):
                    unit.retry_at = now + self.DISK_RETRY_S
                    self._note_disk_full(exc)
                    continue
                del self._units[key]  # anything else: its runs fail with the reason
                log.exception("cannot store the results of unit %s", key)
                self._fail_runs(unit.job_id, unit.run_ids, f"store: {type(exc).__name__}: "
                                f"{exc}")
                continue
            del self._units[key]
            self._note_disk_ok()
            self._progress(unit.job_id)

    def _unit_done(self, unit: _Unit) -> None:
        if unit.stage:
            self._fan_out_done(unit)
            return
        exc = unit.future.exception() if not unit.future.cancelled() else WorkerLostError(
            "task cancelled by the executor")
        if isinstance(exc, WorkerLostError):
            self._worker_lost(unit, str(exc))
        elif exc is not None:
            self._fail_runs(unit.job_id, unit.run_ids, f"worker: {exc}")
        else:
            self._store_results(unit, unit.future.result())

    def _note_disk_full(self, exc: BaseException) -> None:
        """One log line when the disk fills, not one per retry."""
        if self._disk_full is None:
            log.warning("disk full: finished results are kept and stored again every %g s "
                        "until space is freed (%s)", self.DISK_RETRY_S, exc)
        self._disk_full = str(exc)

    def _note_disk_ok(self) -> None:
        if self._disk_full is not None:
            log.warning("disk space is back: the kept results are stored")
        self._disk_full = None

    def _worker_lost(self, unit: _Unit, why: str) -> None:
        limit = self.settings.run_attempts
        with self.db.session() as s:
            for r in s.scalars(select(Run).where(Run.id.in_(unit.run_ids),
                                                 Run.status == "running")):
                r.attempts += 1
                if r.attempts >= limit:
                    r.status, r.error, r.finished_at = "failed", (
                        f"worker lost {r.attempts} times (limit {limit}): {why}"), utcnow()
                else:
                    r.status = "pending"
            self._log(s, JobLog(job_id=unit.job_id, level="warning",
                         message=f"worker lost ({why}); {len(unit.run_ids)} runs re-queued "
                         "or failed at the retry limit"))

    def _store_results(self, unit: _Unit, results: Any) -> None:
        if unit.run_ids and unit.run_ids[0].endswith(f":{WHOLE_JOB}"):
            self._store_whole_job(unit.job_id, unit.run_ids[0], results)
            return
        for res, checksum in list(results)[unit.stored:]:
            self.store_result(unit.job_id, res, checksum)  # raises on a full disk
            unit.stored += 1


    def _police(self) -> None:
        now = datetime.now(UTC)
        with self.db.session() as s:
            jobs = list(s.execute(select(Job.id, Job.started_at, Job.time_limit_s,
                                         Job.cancel_requested)
                                  .where(Job.status.in_(JOB_ACTIVE))))
        for job_id, started_at, limit_s, cancel in jobs:
            started = _aware(started_at)
            if cancel:
                self._stop_job(job_id, "cancelled", None, "cancelled")
            elif started and now - started > timedelta(seconds=limit_s):
                self._stop_job(job_id, "failed", f"time limit of {limit_s:g} s "
                               "exceeded", "cancelled")

    def _stop_job(self, job_id: str, status: str, error: str | None, run_status: str) -> None:
        self._fanouts.pop(job_id, None)
        self._outputs.pop(job_id, None)  # drawn again below, with the final status
        for unit in [u for u in self._units.values() if u.job_id == job_id]:
            unit.cancelled = True
            self.executor.cancel(unit.key)
        with self.db.session() as s:
            s.execute(update(Run).where(Run.job_id == job_id, Run.status.not_in(RUN_FINAL))
                      .values(status=run_status, error=error or "job cancelled",
                              finished_at=utcnow()))
        # results.json and the report exist before the job reads as final (one loop thread:
        # nothing else finishes this job in between)
        task = self._summarise(job_id, status)
        if task is not None:
            self.draw_here(task)
        with self.db.session() as s:
            job = s.get(Job, job_id)
            if job is not None:
                job.status, job.error, job.finished_at = status, error, utcnow()
            self._log(s, JobLog(job_id=job_id, level="warning", message=error or "cancelled"))
        self.live.forget_job(job_id)
        self.publish(job_id, {"type": "status", "status": status, "error": error,
                              "progress": self.progress(job_id)})

    def _fail_job(self, job_id: str, why: str) -> None:
        self._stop_job(job_id, "failed", why, "failed")

    def _finish_jobs(self) -> None:
        # ONE statement decides which jobs are done, from each job's own runs: two queries
        # (jobs with open runs, then active jobs) saw a job committed between them as one
        # with no open runs, and failed it unrun (issue 15). A job and its runs are
        # committed together, so one snapshot sees both or neither.
        open_run = select(Run.id).where(Run.job_id == Job.id, Run.status.not_in(RUN_FINAL))
        any_run = select(Run.id).where(Run.job_id == Job.id)
        with self.db.session() as s:
            done = list(s.scalars(select(Job.id).where(Job.status.in_(JOB_ACTIVE),
                                                       any_run.exists(), ~open_run.exists())))
        busy = {u.job_id for u in self._units.values()}
        for job_id in done:
            if job_id in busy:
                continue
            counts = self.progress(job_id)
            if counts["pending"] or counts["running"] or not counts["total"]:
                continue  # never final while a run is open
            ok = counts["succeeded"] > 0
            if not self._outputs_written(job_id, "succeeded" if ok else "failed"):
                continue
            with self.db.session() as s:
                job = s.get(Job, job_id)
                if job is None:
                    continue
                first_err = s.scalars(select(Run.error).where(Run.job_id == job_id,
                                                              Run.status == "failed")).first()
                job.status = "succeeded" if ok else "failed"
                job.error = None if ok else f"every run failed; first: {first_err}"
                job.finished_at = utcnow()
                self._log(s, JobLog(job_id=job_id, message=f"finished: {counts['succeeded']} "
                             f"succeeded, {counts['failed']} failed"))
            self._plans.pop(job_id, None)
            self._fanouts.pop(job_id, None)
            self.live.forget_job(job_id)
            self.publish(job_id, {"type": "status", "status": "succeeded" if ok else "failed",
                                  "progress": counts})


    def _outputs_written(self, job_id: str, status: str) -> bool:
        """Whether results.json, report.md and the figures exist, so that the job may read as
        final. The report and figures are drawn by a worker of a local pool (its processes
        share this machine's artifact store) while the loop goes on; matplotlib in the loop
        thread held the GIL for ~0.2 s a job, and the soak's quick runs waited behind it."""
        pending = self._outputs.pop(job_id, None)
        if pending is None:
            try:
                task = self._summarise(job_id, status)
            except Exception as exc:
                if not is_disk_full(exc):
                    raise
                self._note_disk_full(exc)  # finished on a later tick, once space returns
                return False
            if task is None:
                return True
            pending = self._draw_outputs(task)
        if not pending.done():
            self._outputs[job_id] = pending
            return False
        failure = pending.exception()
        if failure is not None:
            self._outputs_failed(job_id, failure)
        return True

    def _draw_outputs(self, task: OutputsTask) -> Future[Any]:
        """Hand ``task`` to the executor when its workers share this machine's files
        (``draws_locally``), else draw it here; either way a future, done when drawn."""
        from .outputs import write_outputs_task

        ex = self.executor
        if getattr(ex, "draws_locally", False):
            try:
                fut = ex.submit(f"{task.job_id}:outputs", write_outputs_task, task,
                                urgent=True)  # type: ignore[call-arg]
                fut.add_done_callback(lambda _f: self._wake.set())
                return fut
            except Exception as exc:  # a closed or broken pool: draw here
                log.warning("drawing the report of %s here: %s", task.job_id, exc)
        self.draw_here(task)
        done: Future[Any] = Future()
        done.set_result(None)
        return done

    # ---- fanned-out jobs (a kind with fan_out/run_part/combine; execution/fanout.py) -------
    def _start_fan_out(self, job_id: str, plan: _JobPlan, runs: list[Run]) -> bool:
        """Start the parts of a job whose kind spreads over workers; False if it does not."""
        from .fanout import start

        fo = start(plan.spec, runs[0].id, self._fan_out_context(job_id))
        if fo is None:
            return False
        if isinstance(fo, str):  # fan_out itself failed (bad options, storage unreachable)
            self._fail_runs(job_id, [runs[0].id], fo)
            return True
        self._mark_started(job_id, [runs[0].id])
        self._fanouts[job_id] = fo
        with self.db.session() as s:
            self._log(s, JobLog(job_id=job_id, message=f"fanned out over {len(fo.parts)} "
                                "workers"))
        for i in range(len(fo.parts)):
            self._submit_stage(job_id, fo, "part", i)
        return True

    def _fan_out_context(self, job_id: str) -> dict[str, Any]:
        with self.db.session() as s:
            job = s.get(Job, job_id)
            resume = job is not None and job.started_at is not None
        return {"workers": self.executor.capacity, "database_url": self.settings.db_url,
                "data_dir": str(self.settings.data_dir), "resume": resume}

    def _mark_started(self, job_id: str, ids: list[str]) -> None:
        now = utcnow()
        with self.db.session() as s:
            s.execute(update(Run).where(Run.id.in_(ids)).values(status="running",
                                                                 started_at=now))
            job = s.get(Job, job_id)
            started = job is not None and job.status == "queued"
            if job is not None and started:
                job.status, job.started_at = "running", now
                self._log(s, JobLog(job_id=job_id, message="started"))
        if started:  # pages that connected while the job was queued switch to "running"
            self.publish(job_id, {"type": "status", "status": "running"})

    def _submit_stage(self, job_id: str, fo: FanOut, stage: str, part: int = -1) -> None:
        from .tasks import call

        key = f"{job_id[:8]}-{next(self._counter)}"
        payload = fo.payload(stage, part, str(self.settings.data_dir))
        try:
            fut = self.executor.submit(key, call, payload)
        except Exception as exc:  # executor gone: the job goes back to the queue
            self._fanouts.pop(job_id, None)
            for u in [u for u in self._units.values() if u.job_id == job_id]:
                u.cancelled = True
                self.executor.cancel(u.key)
            with self.db.session() as s:
                s.execute(update(Run).where(Run.id == fo.run_id, Run.status == "running")
                          .values(status="pending"))
                self._log(s, JobLog(job_id=job_id, level="warning",
                                    message=f"executor: cannot submit ({exc}); will retry"))
            raise
        self._units[key] = _Unit(key, job_id, [fo.run_id], fut, stage=stage, part=part)
        fut.add_done_callback(lambda _f: self._wake.set())

    def _fan_out_done(self, unit: _Unit) -> None:
        """A part or the combine step returned: retry a lost worker's part (its trials are
        in the study's storage, a new part goes on from there), fail the job on an error,
        combine when every part is in, store the combined results."""
        fo = self._fanouts.get(unit.job_id)
        if fo is None:
            return  # the job was stopped meanwhile
        fut = unit.future
        exc = fut.exception() if not fut.cancelled() else WorkerLostError("task cancelled")
        if isinstance(exc, WorkerLostError):
            n = fo.lost(unit.stage, unit.part)
            if n < self.settings.run_attempts:
                with self.db.session() as s:
                    self._log(s, JobLog(job_id=unit.job_id, level="warning",
                                        message=f"worker lost ({exc}); {unit.stage} "
                                        f"{max(unit.part, 0)} restarted (attempt {n + 1})"))
                self._submit_stage(unit.job_id, fo, unit.stage, unit.part)
                return
            exc = RuntimeError(f"worker lost {n} times (limit "
                               f"{self.settings.run_attempts}): {exc}")
        if exc is not None:
            self._fanouts.pop(unit.job_id, None)
            for u in [u for u in self._units.values() if u.job_id == unit.job_id]:
                u.cancelled = True
                self.executor.cancel(u.key)
            self._fail_runs(unit.job_id, [fo.run_id], f"worker: {exc}")
            return
        if unit.stage == "combine":
            # a full disk raises: retried as is
            self._store_whole_job(unit.job_id, fo.run_id, fut.result())
            self._fanouts.pop(unit.job_id, None)
            return
        fo.results[unit.part] = fut.result()
        with self.db.session() as s:
            self._log(s, JobLog(job_id=unit.job_id, message=f"part {unit.part}: "
                                f"{fo.describe(unit.part)}"))
        if len(fo.results) == len(fo.parts):
            self._submit_stage(unit.job_id, fo, "combine")

