"""Result persistence of the job manager: each run's result written exactly once (trace
artifact first, then a conditional UPDATE of its row with its log line), a whole-job unit's
records and files (and its kind's extra runs), the results document, summary, report and
figures of a finished job.

``ResultPersistence`` is a part of :class:`~estune.execution.manager.JobManager` (which
gives it ``db``, ``artifacts``, ``publish`` and the replaceable ``write_trace``); the
functions below it are the pieces a stored run is made of."""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from typing import Any

from sqlalchemy import func, select, update

import estune
from estune.experiments.results import SCHEMA_VERSION, read_record, read_stored_summary
from estune.files import is_disk_full
from estune.store import ArtifactStore, Database
from estune.store.tables import RUN_FINAL, Job, JobLog, Run, utcnow

from .outputs import OutputsTask, StoredRunLabel, write_outputs_task

log = logging.getLogger("estune.jobs")

#: run id of the one store row of a job that runs as one unit (not expanded into runs)
WHOLE_JOB = "job"


class ResultPersistence:
    db: Database
    artifacts: ArtifactStore
    publish: Callable[[str, dict[str, Any]], None]
    #: writes a run's trace artifact; replaceable (fault tests)
    write_trace: Callable[[ArtifactStore, str, Any], str]

    def _log(self, s: Any, entry: JobLog) -> None:
        """Add a log line to the session and push it to live clients."""
        s.add(entry)
        self.publish(entry.job_id, {"type": "log", "level": entry.level or "info",
                                    "message": entry.message})

    def store_result(self, job_id: str, res: Any, checksum: str | None) -> bool:
        """Write one run's result exactly once (trace artifact first, then the row)."""
        rid = f"{job_id}:{res.run_id}"
        record = res.record()
        ok = res.status == "ok"
        error = None if ok else redact_urls(res.reason or "failed")
        trace_rel = None
        if ok and getattr(res, "t", None) is not None:
            try:
                trace_rel = self.write_trace(self.artifacts,
                                             f"jobs/{job_id}/runs/{res.run_id}.parquet", res)
            except Exception as exc:
                if is_disk_full(exc):  # kept by _collect and stored again once space returns
                    raise
                # any other failure: the run fails, the store stays whole
                ok, error = False, f"artifact: cannot write the trace: {exc}"
                record = {**record, "status": "failed", "reason": error}
        record["software_version"] = estune.__version__
        record["dataset_checksum"] = checksum
        status = "succeeded" if ok else "failed"
        with self.db.session() as s:
            done = s.execute(update(Run).where(Run.id == rid, Run.status.not_in(RUN_FINAL))
                          .values(status=status, record=record, error=error,
                                  dataset_checksum=checksum, trace_path=trace_rel,
                                  software_version=estune.__version__,
                                  finished_at=utcnow()))
            n = _rowcount(done)
            if n == 1:
                label = f"{res.run.estimator.label} noise={res.run.noise:g} seed={res.run.seed}"
                self._log(s, JobLog(job_id=job_id, level="info" if ok else "error",
                             message=f"run {res.run_id} ({label}): {status}"
                             + (f": {error}" if error else "")))
        if n != 1:
            log.info("result of %s arrived after the run was final; ignored", rid)
            return False
        self.publish(job_id, {"type": "run", "run_id": res.run_id, "status": status,
                              "label": res.run.estimator.label, "seed": res.run.seed,
                              "noise": res.run.noise, "metrics": record.get("metrics"),
                              "error": error, "partial": _partial_trace(res)})
        return True

    def _store_whole_job(self, job_id: str, rid: str, result: Any) -> None:
        """The records and files of a whole-job unit (``rid``: its "<job id>:job" row); the
        kind's ``extra_runs`` (control trajectories) become runs of their own."""
        from .outputs import store_files

        # tasks.run_whole_job answers {"records", "files"}; a bare list is records only
        records = result.get("records", []) if isinstance(result, dict) else list(result)
        files = result.get("files", {}) if isinstance(result, dict) else {}
        try:
            stored = store_files(self.artifacts, job_id, files)
        except OSError as exc:
            if is_disk_full(exc):  # kept by _collect and stored again once space returns
                raise
            stored = []  # anything else: the results still count, the files do not
            with self.db.session() as s:
                self._log(s, JobLog(job_id=job_id, level="warning",
                                    message=f"artifact: cannot store the job's outputs: {exc}"))
        with self.db.session() as s:
            done = s.execute(update(Run).where(Run.id == rid, Run.status.not_in(RUN_FINAL))
                             .values(status="succeeded", record={"results": records},
                                     software_version=estune.__version__,
                                     finished_at=utcnow()))
            if _rowcount(done) == 1:
                self._add_extra_runs(s, job_id, records, set(stored))
            self._log(s, JobLog(job_id=job_id, message=f"{len(records)} results"))

    def _add_extra_runs(self, s: Any, job_id: str, records: list[dict[str, Any]],
                        stored: set[str]) -> None:
        """The kind's ``extra_runs`` of a whole-job unit as runs of their own, each with its
        stored file (``trace``, in the job's output folder) as its trace."""
        from estune.experiments.kinds import job_kind

        from .outputs import output_dir

        job = s.get(Job, job_id)
        if job is None:
            return
        folder = output_dir(job_id)
        names = {rel.removeprefix(f"{folder}/") for rel in stored}
        for rec in job_kind(job.kind).extra_runs(records, names):
            run_id = str(rec["run_id"])
            if run_id == WHOLE_JOB:
                continue
            record = {k: v for k, v in rec.items() if k != "trace"}
            s.add(Run(id=f"{job_id}:{run_id}", job_id=job_id, run_id=run_id,
                      estimator=str(rec.get("controller") or rec.get("estimator") or job.kind),
                      label=str(rec.get("label", run_id)),
                      model=job.spec.get("model", {}).get("name", ""),
                      dataset="closed loop", seed=rec.get("seed"), noise="0",
                      status="succeeded" if rec.get("status") == "ok" else "failed",
                      error=rec.get("reason"), record=record,
                      trace_path=f"{folder}/{rec['trace']}",
                      software_version=estune.__version__, started_at=utcnow(),
                      finished_at=utcnow()))

    def _fail_runs(self, job_id: str, ids: list[str], why: str) -> None:
        why = redact_urls(why)  # e.g. a storage driver's message: never a URL or password
        with self.db.session() as s:
            s.execute(update(Run).where(Run.id.in_(ids), Run.status.not_in(RUN_FINAL))
                      .values(status="failed", error=why, finished_at=utcnow()))
            self._log(s, JobLog(job_id=job_id, level="error",
                                message=f"{len(ids)} runs failed: {why}"))

    def progress(self, job_id: str) -> dict[str, int]:
        with self.db.session() as s:
            rows = s.execute(select(Run.status, func.count()).where(Run.job_id == job_id)
                             .group_by(Run.status)).all()
        out = {k: 0 for k in ("pending", "running", "succeeded", "failed", "cancelled")}
        for status, n in rows:
            out[status] = int(n)
        out["total"] = sum(out.values())
        return out

    def results(self, job_id: str) -> dict[str, Any]:
        """The results.json document of a job from the store (runs so far, summary if done)."""
        with self.db.session() as s:
            job = s.get(Job, job_id)
            if job is None:
                raise KeyError(job_id)
            runs = list(s.scalars(select(Run).where(Run.job_id == job_id)
                                  .order_by(Run.created_at, Run.id)))
        # a whole-job unit's results sit in its "job" run; its extra runs repeat them
        # (rows written before results schema 2 are read under the new metric names)
        whole = any(r.run_id == WHOLE_JOB for r in runs)
        records = [read_record(r.record) for r in runs if r.record is not None
                   and (not whole or r.run_id == WHOLE_JOB)]
        return {"schema_version": SCHEMA_VERSION, "job": job.name, "kind": job.kind,
                "id": job.id, "status": job.status,
                "estune_version": job.software_version, "spec": job.spec,
                "runs": records, "summary": read_stored_summary(job.summary or [])}

    def _summarise(self, job_id: str, status: str | None = None) -> OutputsTask | None:
        """Summary rows (the kind's ``summarise``) and results.json of a finished job
        (``status``: its final status when not yet stored); for a job expanded into runs,
        what drawing its report.md and figures needs (``draw_here``, or a local pool's
        worker); None for a whole-job unit, which wrote its own."""
        from estune.experiments.kinds import job_kind
        from estune.experiments.runner import load_job

        doc = self.results(job_id)
        if status is not None:
            doc["status"] = status
        try:
            spec = load_job(doc["spec"])
            summary = job_kind(spec.kind).summarise(spec, doc["runs"])
        except Exception as exc:
            log.warning("cannot summarise job %s: %s", job_id, exc)
            summary = []
        with self.db.session() as s:
            job = s.get(Job, job_id)
            if job is not None:
                job.summary = summary
        doc["summary"] = summary
        try:
            from estune.serialize import dumps

            self.artifacts.write_bytes(f"jobs/{job_id}/results.json", dumps(doc))
        except OSError as exc:
            if is_disk_full(exc):  # the job is finished on a later tick, with its file
                raise
            log.warning("cannot write results.json of %s: %s", job_id, exc)
        with self.db.session() as s:
            whole = s.get(Run, f"{job_id}:{WHOLE_JOB}") is not None
        return None if whole else self._outputs_task(job_id, doc)

    def draw_here(self, task: OutputsTask) -> None:
        """Draw a finished job's report and figures in this thread; a failure is logged."""
        try:
            write_outputs_task(task)
        except Exception as exc:
            self._outputs_failed(task.job_id, exc)

    def _outputs_task(self, job_id: str, doc: dict[str, Any]) -> OutputsTask:
        """What drawing report.md and figures needs, as plain picklable values (it may run
        in a worker process): the stored traces of the job's succeeded runs."""
        with self.db.session() as s:
            rows = list(s.scalars(select(Run).where(Run.job_id == job_id,
                                                    Run.status == "succeeded",
                                                    Run.trace_path.is_not(None))
                                  .order_by(Run.created_at, Run.id)))
        traces = [(StoredRunLabel(r.label, float(r.noise or 0.0), r.seed),
                   str(self.artifacts.path(str(r.trace_path))))
                  for r in rows if self.artifacts.exists(r.trace_path)]
        return OutputsTask(str(self.artifacts.root), job_id, doc, traces)

    def _outputs_failed(self, job_id: str, exc: BaseException) -> None:
        """Outputs are extras: a failure is logged on the job, the job stands."""
        log.warning("cannot write the report of %s: %s", job_id, exc)
        with self.db.session() as s:
            self._log(s, JobLog(job_id=job_id, level="warning",
                                message=f"report: cannot write report.md/figures: {exc}"))

    def _progress(self, job_id: str) -> None:
        self.publish(job_id, {"type": "progress", "progress": self.progress(job_id)})


_URL = re.compile(r"\b[A-Za-z][A-Za-z0-9+.-]*://[^\s'\"<>]+")


def redact_urls(text: str) -> str:
    """``text`` with every URL (``scheme://...``, credentials included) replaced by <url>."""
    return _URL.sub("<url>", text)


def _rowcount(result: Any) -> int:
    """Rows matched by an UPDATE (CursorResult.rowcount; typed loosely by SQLAlchemy)."""
    return int(result.rowcount or 0)


def _dataset_label(spec: Any) -> str:
    if getattr(spec, "name", None):
        return str(spec.name)
    return f"sim:{spec.simulate}"


def _noise_label(noise: float) -> str:
    return f"{noise:g}"


def write_result_trace(store: ArtifactStore, rel: str, res: Any) -> str:
    """A job run's arrays (time, truth, estimate, σ, innovations) as a Parquet artifact."""
    import json

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols: dict[str, Any] = {"t": np.asarray(res.t, dtype=float)}
    for j, v in enumerate(res.variables):
        if res.truth is not None:
            cols[f"x:{v}"] = res.truth[:, j]
        if res.estimate is not None:
            cols[f"xhat:{v}"] = res.estimate[:, j]
        if res.std is not None:
            cols[f"xstd:{v}"] = res.std[:, j]
    if res.innovations is not None:
        for j, n in enumerate(res.output_names[: res.innovations.shape[1]]):
            cols[f"innov:{n}"] = res.innovations[:, j]
    meta = {"estimator": res.run.estimator.estimator, "label": res.run.estimator.label,
            "dataset": _dataset_label(res.run.dataset), "units": {},
            "state_names": list(res.variables), "truth_names": list(res.variables)
            if res.truth is not None else [], "output_names": list(res.output_names),
            "input_names": []}
    table = pa.table(cols).replace_schema_metadata({"estune-trace": json.dumps(meta)})
    return store.write_with(rel, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def _partial_trace(res: Any, width: int = 200) -> dict[str, Any] | None:
    """A small downsampled view of a finished run (estimate vs truth) for live plots."""
    if getattr(res, "t", None) is None or res.estimate is None:
        return None
    from estune.downsample import minmax
    from estune.serialize import finite_list

    t, mean, _lo, _hi = minmax(res.t, res.estimate, width)
    out: dict[str, Any] = {"t": finite_list(t, 10), "estimate": {}, "truth": {}}
    for j, v in enumerate(res.variables):
        out["estimate"][v] = finite_list(mean[:, j])
    if res.truth is not None:
        _t, tm, _l, _h = minmax(res.t, res.truth, width)
        for j, v in enumerate(res.variables):
            out["truth"][v] = finite_list(tm[:, j])
    return out
