"""Rerun recordings: ``/api/runs/{id}/recording.rrd`` (one run) and
``/api/jobs/{id}/recording.rrd`` (every run of a job). Built on first request from the stored
traces, written atomically as artifacts, then served as files with Rerun's media type."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path
from fastapi.responses import FileResponse
from sqlalchemy import select, update

from ..deps import Service, service
from ..errors import ApiError
from ..schemas import errors

router = APIRouter(tags=["recordings"])

RUN_ID = Path(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,79}$")
JOB_ID = Path(pattern=r"^[0-9a-f]{32}$")


def _file(svc: Service, rel: str, name: str) -> FileResponse:
    from estune.viz.rerun import MEDIA_TYPE

    return FileResponse(svc.artifacts.path(rel), media_type=MEDIA_TYPE, filename=name)


def _model_units(model: str | None) -> dict[str, str]:
    """Units of a model's states and outputs (for the recording's RMSE(t) panels); {} if the
    model is unknown here."""
    from estune.models import get_model

    try:
        m = get_model(str(model))
    except Exception:  # a model removed since the run: the recording keeps its plots
        return {}
    return {v.name: v.unit for v in (*m.states, *m.outputs) if v.unit}


def run_recording_path(svc: Service, run_id: str) -> str:
    """The artifact path of a run's recording, building it if needed."""
    from estune.store.tables import Run
    from estune.store.traces import read_trace
    from estune.viz.rerun import run_recording

    with svc.db.session() as s:
        r = s.get(Run, run_id)
    if r is None:
        raise ApiError(404, f"run: no run with id {run_id!r}", field="run")
    if r.recording_path and svc.artifacts.exists(r.recording_path):
        return str(r.recording_path)
    if not svc.artifacts.exists(r.trace_path):
        raise ApiError(404, f"run: {run_id!r} has no stored trace to record", field="run")
    cols, meta = read_trace(svc.artifacts.path(str(r.trace_path)))
    meta["units"] = {**_model_units(r.model), **(meta.get("units") or {})}
    data = run_recording(cols, meta, run_id)
    rel = str(r.trace_path).rsplit(".", 1)[0] + ".rrd"
    svc.artifacts.write_bytes(rel, data)
    with svc.db.session() as s:
        s.execute(update(Run).where(Run.id == run_id).values(recording_path=rel))
    return rel


@router.get("/runs/{run_id}/recording.rrd", response_class=FileResponse,
            responses={200: {"content": {"application/x-rerun": {}},
                             "description": "a Rerun recording"}, **errors(404, 422)})
def run_rrd(run_id: Annotated[str, RUN_ID], svc: Service = Depends(service)) -> Any:
    """The Rerun recording of one run (estimate vs truth with ±2σ, residuals, RMSE(t))."""
    return _file(svc, run_recording_path(svc, run_id), f"{run_id.replace(':', '-')}.rrd")


@router.get("/jobs/{job_id}/recording.rrd", response_class=FileResponse,
            responses={200: {"content": {"application/x-rerun": {}},
                             "description": "a Rerun recording"}, **errors(404, 422)})
def job_rrd(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> Any:
    """One recording comparing every finished run of a job (estimates and RMSE(t) per
    tuning and noise level). Rebuilt while the job runs; cached once it has finished."""
    from estune.store.tables import JOB_FINAL, Job, Run
    from estune.store.traces import read_trace
    from estune.viz.rerun import job_recording

    with svc.db.session() as s:
        job = s.get(Job, job_id)
        if job is None:
            raise ApiError(404, f"job: no job with id {job_id!r}", field="job")
        runs = list(s.scalars(select(Run).where(Run.job_id == job_id,
                                                Run.status == "succeeded")
                              .order_by(Run.created_at, Run.id)))
    rel = f"jobs/{job_id}/comparison.rrd"
    final = job.status in JOB_FINAL
    if final and svc.artifacts.exists(rel):
        return _file(svc, rel, f"job-{job_id}.rrd")

    def pairs() -> Any:
        for r in runs:
            if svc.artifacts.exists(r.trace_path):
                cols, _meta = read_trace(svc.artifacts.path(str(r.trace_path)))
                yield (r.record or {}), cols

    svc.artifacts.write_bytes(rel, job_recording(job_id, pairs()))
    return _file(svc, rel, f"job-{job_id}.rrd")
