"""/api/jobs: submit a job file (JSON object or YAML text), list, detail, cancel, results,
log lines, report.md and figures.
Live events are on the WebSocket /api/jobs/{id}/events (api/events.py)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query, Response
from fastapi.responses import FileResponse, PlainTextResponse
from pydantic import BaseModel, ConfigDict, Field, model_validator
from sqlalchemy import select

from estune.execution.outputs import FIGURE_NAME

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..schemas import FigureOut, JobResults, JobRow, LogLine, StoredRun, as_utc, errors
from .runs import run_row

router = APIRouter(prefix="/jobs", tags=["jobs"])

JOB_ID = Path(pattern=r"^[0-9a-f]{32}$", description="job id")


class JobSubmit(BaseModel):
    """A job file: ``spec`` as a JSON object or ``yaml`` as the text of a jobs/*.yaml file."""

    model_config = ConfigDict(extra="forbid")

    spec: dict[str, Any] | None = None
    yaml: str | None = Field(default=None, max_length=1_000_000)
    #: wall-clock limit of the job [s] (capped by the server's ESTUNE_JOB_TIME_LIMIT_S)
    time_limit_s: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one(self) -> JobSubmit:
        if (self.spec is None) == (self.yaml is None):
            raise ValueError("spec: give exactly one of 'spec' (an object) or 'yaml' (text)")
        return self


def job_row(svc: Service, job_id: str) -> dict[str, Any]:
    from estune.store.tables import Job

    with svc.db.session() as s:
        job = s.get(Job, job_id)
        if job is None:
            raise KeyError(job_id)
    return _public(job, svc.jobs.progress(job_id))


def _public(job: Any, progress: dict[str, int]) -> dict[str, Any]:
    return {"id": job.id, "name": job.name, "kind": job.kind, "status": job.status,
            "progress": progress, "error": job.error, "time_limit_s": job.time_limit_s,
            "cancel_requested": job.cancel_requested,
            "software_version": job.software_version, "created_at": as_utc(job.created_at),
            # the job WebSocket sends this row as it is: the same UTC form as the REST answer
            "started_at": job.started_at and as_utc(job.started_at),
            "finished_at": job.finished_at and as_utc(job.finished_at)}


def job_logs(svc: Service, job_id: str, after: int) -> list[dict[str, Any]]:
    from estune.store.tables import JobLog

    with svc.db.session() as s:
        rows = s.scalars(select(JobLog).where(JobLog.job_id == job_id, JobLog.id > after)
                         .order_by(JobLog.id).limit(1000))
        return [{"id": r.id, "ts": as_utc(r.ts), "level": r.level, "message": r.message}
                for r in rows]


def _get(svc: Service, job_id: str) -> dict[str, Any]:
    try:
        return job_row(svc, job_id)
    except KeyError:
        raise ApiError(404, f"job: no job with id {job_id!r}", field="job") from None


@router.post("", status_code=201, dependencies=[Depends(require_token)], response_model=JobRow,
             responses=errors(401, 413, 422))
def submit(body: JobSubmit, svc: Service = Depends(service)) -> dict[str, Any]:
    """Validate and store a job; it runs in the background on the local pool or Dask."""
    from estune.execution.manager import JobRejectedError

    source: dict[str, Any] | str = body.spec if body.spec is not None else str(body.yaml)
    if isinstance(source, str) and "\n" not in source:
        source += "\n"  # always YAML text, never a file path on the server
    try:
        job_id = svc.jobs.submit(source, time_limit_s=body.time_limit_s)
    except JobRejectedError as exc:
        msg = str(exc)
        raise ApiError(422, msg, field=msg.split(":", 1)[0]) from None
    return _get(svc, job_id)


@router.get("", response_model=list[JobRow], responses=errors(422))
def list_jobs(svc: Service = Depends(service),
              status: Annotated[str | None, Query(max_length=16)] = None,
              limit: Annotated[int, Query(ge=1, le=500)] = 50,
              offset: Annotated[int, Query(ge=0)] = 0) -> list[dict[str, Any]]:
    """Jobs, newest first."""
    from estune.store.tables import Job

    q = select(Job)
    if status:
        q = q.where(Job.status == status)
    with svc.db.session() as s:
        jobs = list(s.scalars(q.order_by(Job.created_at.desc()).limit(limit).offset(offset)))
    return [_public(j, svc.jobs.progress(j.id)) for j in jobs]


@router.get("/{job_id}", response_model=JobRow, responses=errors(404, 422))
def detail(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> dict[str, Any]:
    return _get(svc, job_id)


@router.post("/{job_id}/cancel", dependencies=[Depends(require_token)], response_model=JobRow,
             responses=errors(401, 404, 422))
def cancel(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> dict[str, Any]:
    """Stop a job: queued runs are dropped and running ones stopped."""
    _get(svc, job_id)
    svc.jobs.cancel(job_id)
    return _get(svc, job_id)


@router.get("/{job_id}/results", response_model=JobResults, responses=errors(404, 422),
            response_model_exclude_unset=True)
def results(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> dict[str, Any]:
    """The results.json document: every finished run's record and, once done, the summary."""
    _get(svc, job_id)
    return svc.jobs.results(job_id)  # type: ignore[no-any-return]


@router.get("/{job_id}/runs", response_model=list[StoredRun],
            responses=errors(404, 422))
def runs(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> list[dict[str, Any]]:
    from estune.store.tables import Run

    _get(svc, job_id)
    with svc.db.session() as s:
        rows = list(s.scalars(select(Run).where(Run.job_id == job_id)
                              .order_by(Run.created_at, Run.id)))
    return [run_row(r) for r in rows]


@router.get("/{job_id}/logs", response_model=list[LogLine], responses=errors(404, 422))
def logs(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service),
         after: Annotated[int, Query(ge=0)] = 0) -> list[dict[str, Any]]:
    """Log lines with id > ``after`` (poll with the last id seen)."""
    _get(svc, job_id)
    return job_logs(svc, job_id, after)


# response_class=Response (no media type of its own): FastAPI would otherwise document the
# JSON errors of this route as text/plain
@router.get("/{job_id}/report", response_class=Response,
            responses={200: {"content": {"text/markdown": {"schema": {"type": "string"}}},
                             "description": "the report"}, **errors(404, 422)})
def report(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> PlainTextResponse:
    """The job's report.md (as ``estune run`` writes it), once the job has finished."""
    from estune.execution.outputs import output_dir

    _get(svc, job_id)
    rel = f"{output_dir(job_id)}/report.md"
    if not svc.artifacts.exists(rel):
        raise ApiError(404, f"report: job {job_id!r} has no report (yet)", field="report")
    return PlainTextResponse(svc.artifacts.path(rel).read_text(), media_type="text/markdown")


@router.get("/{job_id}/figures", response_model=list[FigureOut],
            responses=errors(404, 422))
def figures(job_id: Annotated[str, JOB_ID], svc: Service = Depends(service)) -> list[FigureOut]:
    """The job's PNG figures (empty until the job has finished)."""
    from estune.execution.outputs import figure_names

    _get(svc, job_id)
    return [FigureOut(name=n, url=f"/api/jobs/{job_id}/figures/{n}")
            for n in figure_names(svc.artifacts, job_id)]


@router.get("/{job_id}/figures/{name}", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}}}, **errors(404, 422)})
def figure(job_id: Annotated[str, JOB_ID],
           name: Annotated[str, Path(pattern=FIGURE_NAME, description="figure file name")],
           svc: Service = Depends(service)) -> FileResponse:
    """One PNG figure of the job."""
    from estune.execution.outputs import output_dir

    _get(svc, job_id)
    rel = f"{output_dir(job_id)}/{name}"
    if not svc.artifacts.exists(rel):
        raise ApiError(404, f"figure: job {job_id!r} has no figure {name!r}", field="figure")
    return FileResponse(svc.artifacts.path(rel), media_type="image/png")
