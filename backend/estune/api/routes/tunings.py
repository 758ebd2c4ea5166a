"""/api/tunings: named estimator configurations saved from the dashboard ("Save tuning")."""

from __future__ import annotations

import uuid
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query
from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationError
from sqlalchemy import select

from ..deps import Service, require_token, service
from ..errors import ApiError, invalid
from ..schemas import TuningOut, errors

router = APIRouter(prefix="/tunings", tags=["tunings"])

TUNING_ID = Path(pattern=r"^[0-9a-f]{32}$", description="tuning id")


class TuningIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9 _.+()-]{0,99}$")
    model: str = Field(max_length=80)
    #: estimator config; its ``estimator`` field selects the class
    config: dict[str, Any]
    dataset: str | None = Field(default=None, pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$")
    model_params: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None
    notes: str = Field(default="", max_length=10_000)
    #: replace a tuning of the same name
    overwrite: StrictBool = False


def _public(t: Any) -> dict[str, Any]:
    return {"id": t.id, "name": t.name, "model": t.model, "estimator": t.estimator,
            "dataset": t.dataset, "config": t.config, "model_params": t.model_params,
            "metrics": t.metrics, "notes": t.notes, "created_at": t.created_at}


@router.post("", status_code=201, dependencies=[Depends(require_token)],
             response_model=TuningOut, responses=errors(401, 409, 422))
def save(body: TuningIn, svc: Service = Depends(service)) -> dict[str, Any]:
    """Validate the config against its estimator and store it under ``name``."""
    from estune import estimators
    from estune.models import model_names
    from estune.store.tables import Tuning

    if body.model not in model_names():
        raise ApiError(422, f"model: no model named {body.model!r}", field="model")
    name = str(body.config.get("estimator", ""))
    if name not in estimators.estimator_names():
        raise ApiError(422, f"config.estimator: unknown estimator {name or 'missing'!s}; known: "
                       f"{estimators.estimator_names()}", field="config.estimator")
    try:
        cfg = estimators.parse_config(body.config)
    except ValidationError as exc:
        raise invalid(exc, "config") from None
    with svc.db.session() as s:
        old = s.scalars(select(Tuning).where(Tuning.name == body.name)).first()
        if old is not None:
            if not body.overwrite:
                raise ApiError(409, f"name: a tuning called {body.name!r} exists "
                               "(set overwrite)", field="name")
            s.delete(old)
            s.flush()
        t = Tuning(id=uuid.uuid4().hex, name=body.name, model=body.model, estimator=name,
                   dataset=body.dataset, config=cfg.model_dump(mode="json"),
                   model_params=body.model_params, metrics=body.metrics, notes=body.notes)
        s.add(t)
    return _public(t)


@router.get("", response_model=list[TuningOut], responses=errors(422))
def list_tunings(svc: Service = Depends(service),
                 model: Annotated[str | None, Query(max_length=80)] = None,
                 estimator: Annotated[str | None, Query(max_length=40)] = None,
                 dataset: Annotated[str | None, Query(max_length=64)] = None
                 ) -> list[dict[str, Any]]:
    from estune.store.tables import Tuning

    q = select(Tuning)
    for col, val in ((Tuning.model, model), (Tuning.estimator, estimator),
                     (Tuning.dataset, dataset)):
        if val is not None:
            q = q.where(col == val)
    with svc.db.session() as s:
        return [_public(t) for t in s.scalars(q.order_by(Tuning.name))]


def _get(svc: Service, tuning_id: str) -> Any:
    from estune.store.tables import Tuning

    with svc.db.session() as s:
        t = s.get(Tuning, tuning_id)
    if t is None:
        raise ApiError(404, f"tuning: no tuning with id {tuning_id!r}", field="tuning")
    return t


@router.get("/{tuning_id}", response_model=TuningOut, responses=errors(404, 422))
def detail(tuning_id: Annotated[str, TUNING_ID], svc: Service = Depends(service)
           ) -> dict[str, Any]:
    return _public(_get(svc, tuning_id))


@router.delete("/{tuning_id}", status_code=204, dependencies=[Depends(require_token)],
               responses=errors(401, 404, 422))
def delete(tuning_id: Annotated[str, TUNING_ID], svc: Service = Depends(service)) -> None:
    from estune.store.tables import Tuning

    _get(svc, tuning_id)
    with svc.db.session() as s:
        t = s.get(Tuning, tuning_id)
        if t is not None:
            s.delete(t)
