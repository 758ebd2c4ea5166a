"""/api/runs: the quick synchronous run (POST) and the stored runs of jobs and saved quick
runs (list, detail, downsampled trace)."""

from __future__ import annotations

import uuid
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query, Response
from sqlalchemy import select

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..jsonsafe import SafeJSONResponse
from ..quickrun import QuickRunRequest, downsampled, quick_run
from ..schemas import QuickRunResult, StoredRun, Traces, errors

router = APIRouter(prefix="/runs", tags=["runs"])

RUN_ID = Path(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,79}$", description="stored run id")


def run_row(r: Any) -> dict[str, Any]:
    """The public form of a stored run (its record under the metric names of results
    schema 2, also when it was stored before)."""
    from estune.experiments.results import read_record

    record = read_record(r.record)
    return {"id": r.id, "job_id": r.job_id, "run_id": r.run_id, "status": r.status,
            "attempts": r.attempts, "estimator": r.estimator, "label": r.label,
            "model": r.model, "dataset": r.dataset, "dataset_checksum": r.dataset_checksum,
            "seed": r.seed, "noise": r.noise, "config": r.config,
            "metrics": (record or {}).get("metrics"), "record": record,
            "software_version": r.software_version, "error": r.error,
            "has_trace": bool(r.trace_path),
            "created_at": r.created_at, "started_at": r.started_at,
            "finished_at": r.finished_at}


# The two trace routes answer an already serialised SafeJSONResponse: response_model only
# documents them (validating ~20 series of 1000 points would cost the slider a few ms per
# move); tests check the real answers against the models.
@router.post("", dependencies=[Depends(require_token)], response_model=QuickRunResult,
             responses=errors(400, 401, 404, 422))
def quick(req: QuickRunRequest, svc: Service = Depends(service)) -> Response:
    """Run a quick estimator (EKF/UKF/LS/RLS, and MHE with ``solver: gn`` where its declared
    cost × samples is under a second, else 422 ``config.estimator``) on a dataset and answer
    with metrics and traces
    downsampled to ``width`` points. ``save: true`` also stores the run."""
    result = quick_run(svc, req, keep_trace=req.save)
    trace_obj = result.pop("_trace", None)
    if req.save:
        result["id"] = save_quick_run(svc, req, result, trace_obj)
    return SafeJSONResponse(result)


def save_quick_run(svc: Service, req: QuickRunRequest, result: dict[str, Any],
                   objs: Any) -> str:
    import estune
    from estune.store.tables import Run, utcnow
    from estune.store.traces import write_trace

    rid = "q-" + uuid.uuid4().hex[:16]
    ds, trace = objs
    rel = write_trace(svc.artifacts, f"runs/{rid}/trace.parquet", ds, trace)
    from estune.experiments.results import SCHEMA_VERSION

    record = {"run_id": rid, "estimator": result["estimator"], "label": "quick",
              "config": result["config"], "seed": None, "noise": None,
              "metrics": result["metrics"], "schema_version": SCHEMA_VERSION}
    with svc.db.session() as s:
        s.add(Run(id=rid, job_id=None, run_id=rid, status="succeeded", attempts=1,
                  estimator=result["estimator"], label="quick", model=req.model,
                  dataset=req.dataset, dataset_checksum=result["dataset_checksum"],
                  config=result["config"], record=record, trace_path=rel,
                  software_version=estune.__version__, started_at=utcnow(),
                  finished_at=utcnow()))
    return rid


@router.get("", response_model=list[StoredRun], responses=errors(422))
def list_runs(svc: Service = Depends(service),
              job_id: Annotated[str | None, Query(max_length=32)] = None,
              dataset: Annotated[str | None, Query(max_length=200)] = None,
              model: Annotated[str | None, Query(max_length=80)] = None,
              estimator: Annotated[str | None, Query(max_length=40)] = None,
              status: Annotated[str | None, Query(max_length=16)] = None,
              limit: Annotated[int, Query(ge=1, le=1000)] = 100,
              offset: Annotated[int, Query(ge=0)] = 0) -> list[dict[str, Any]]:
    """Stored runs, newest first, filtered by any of the given fields."""
    from estune.store.tables import Run

    q = select(Run)
    for col, val in ((Run.job_id, job_id), (Run.dataset, dataset), (Run.model, model),
                     (Run.estimator, estimator), (Run.status, status)):
        if val is not None:
            q = q.where(col == val)
    q = q.order_by(Run.created_at.desc(), Run.id).limit(limit).offset(offset)
    with svc.db.session() as s:
        return [run_row(r) for r in s.scalars(q)]


def get_run(svc: Service, run_id: str) -> Any:
    from estune.store.tables import Run

    with svc.db.session() as s:
        r = s.get(Run, run_id)
    if r is None:
        raise ApiError(404, f"run: no run with id {run_id!r}", field="run")
    return r


@router.get("/{run_id}", response_model=StoredRun, responses=errors(404, 422))
def detail(run_id: Annotated[str, RUN_ID], svc: Service = Depends(service)) -> dict[str, Any]:
    return run_row(get_run(svc, run_id))


@router.get("/{run_id}/trace", response_model=Traces, responses=errors(404, 422))
def trace(run_id: Annotated[str, RUN_ID], svc: Service = Depends(service),
          width: Annotated[int, Query(ge=2, le=20_000)] = 1000,
          method: Annotated[str, Query(pattern="^(minmax|lttb)$")] = "minmax",
          variables: Annotated[list[str] | None, Query()] = None) -> Response:
    """The stored trace of a run, downsampled to ``width`` points."""
    from estune.store.traces import from_columns, read_trace

    r = get_run(svc, run_id)
    if not svc.artifacts.exists(r.trace_path):
        raise ApiError(404, f"run: {run_id!r} has no stored trace", field="run")
    cols, meta = read_trace(svc.artifacts.path(r.trace_path))
    ds, tr = from_columns(cols, meta)
    return SafeJSONResponse(downsampled(ds, tr, min(width, svc.settings.max_trace_width),
                                        method, variables))
