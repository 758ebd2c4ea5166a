"""/api/scenes: a viser 3-D scene of a vehicle run (a dataset's truth or a stored run's trace),
served by its own scene server on 127.0.0.1 at a free port and embedded by the dashboard."""

from __future__ import annotations

import threading
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Request
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..schemas import SceneOut, errors
from .datasets import cached_dataset

router = APIRouter(prefix="/scenes", tags=["scenes"])

SCENE_ID = Path(pattern=r"^[0-9a-f]{32}$")
_manager_lock = threading.Lock()


class SceneRequest(BaseModel):
    """Exactly one of ``dataset`` (a bundled or imported dataset name) or ``run_id``."""

    model_config = ConfigDict(extra="forbid")
    dataset: str | None = Field(default=None, pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$")
    run_id: str | None = Field(default=None, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,79}$")

    @model_validator(mode="after")
    def _one_source(self) -> SceneRequest:
        if (self.dataset is None) == (self.run_id is None):
            raise ValueError("dataset: give exactly one of dataset or run_id")
        return self


def scene_manager(request: Request) -> Any:
    """The app's SceneManager, made on first use (no viser import until a scene starts)."""
    from estune.viz.scene_manager import SceneManager

    with _manager_lock:
        mgr = getattr(request.app.state, "scenes", None)
        if mgr is None:
            mgr = request.app.state.scenes = SceneManager()
    return mgr


def _dataset_motion(svc: Service, name: str) -> tuple[Any, str]:
    from estune.viz.scene import motion_from_columns

    ds = cached_dataset(svc, name)
    cols = {n: ds.Z[:, j] for j, n in enumerate(ds.output_names)}
    if ds.X is not None:  # truth wins over the measurements
        cols.update({n: ds.X[:, j] for j, n in enumerate(ds.state_names)})
    model = str(ds.provenance.get("model") or ds.meta.get("model") or "")
    return motion_from_columns(model, ds.t, cols), f"dataset {name} ({model})"


def _run_motion(svc: Service, run_id: str) -> tuple[Any, str]:
    from estune.store.tables import Run
    from estune.store.traces import read_trace
    from estune.viz.scene import motion_from_columns

    with svc.db.session() as s:
        r = s.get(Run, run_id)
    if r is None:
        raise ApiError(404, f"run_id: no run with id {run_id!r}", field="run_id")
    if not r.trace_path or not svc.artifacts.exists(r.trace_path):
        raise ApiError(404, f"run_id: {run_id!r} has no stored trace", field="run_id")
    cols, meta = read_trace(svc.artifacts.path(str(r.trace_path)))
    # the estimate is what the run produced; truth only fills states it did not estimate
    states = {k.split(":", 1)[1]: v for k, v in cols.items() if k.startswith("x:")}
    states.update({k.split(":", 1)[1]: v for k, v in cols.items() if k.startswith("xhat:")})
    model = r.model or str(meta.get("model", ""))
    return motion_from_columns(model, cols["t"], states), f"run {run_id} ({model})"


@router.post("", status_code=201, response_model=SceneOut,
             dependencies=[Depends(require_token)], responses=errors(401, 404, 422, 429))
def start(body: SceneRequest, request: Request,
          svc: Service = Depends(service)) -> SceneOut:
    """Start a 3-D scene server (loopback only) for a vehicle dataset or run; the page at
    ``url`` is viser's, to embed in an iframe. Idle scenes stop by themselves."""
    from estune.viz.scene import SceneError
    from estune.viz.scene_manager import SceneLimitError

    try:
        if body.dataset is not None:
            motion, title = _dataset_motion(svc, body.dataset)
        else:
            motion, title = _run_motion(svc, str(body.run_id))
    except SceneError as exc:
        field = "dataset" if body.dataset is not None else "run_id"
        raise ApiError(422, f"{field}: {exc}", field=field) from exc
    try:
        scene = scene_manager(request).start(motion, title)
    except SceneLimitError as exc:
        raise ApiError(429, str(exc), field="scenes") from exc
    return SceneOut(id=scene.id, url=scene.url, port=scene.port, title=scene.title)


@router.delete("/{scene_id}", status_code=204, dependencies=[Depends(require_token)],
               responses=errors(401, 404, 422))
def stop(scene_id: Annotated[str, SCENE_ID], request: Request) -> None:
    """Stop a scene server and free its port."""
    if not scene_manager(request).stop(scene_id):
        raise ApiError(404, f"scene: no scene with id {scene_id!r}", field="scene")
