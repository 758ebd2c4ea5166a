"""Models and datasets as the service uses them: a model built for a dataset (its time step,
the model parameters fitted to it, the request's overrides), cached so repeated quick runs
reuse the compiled CasADi functions."""

from __future__ import annotations

import json
import threading
from typing import Any

from pydantic import ValidationError

from .deps import Service
from .errors import ApiError, invalid

_locks: dict[Any, threading.Lock] = {}
_locks_guard = threading.Lock()


def model_lock(key: Any) -> threading.Lock:
    """One lock per cached model: CasADi functions of one model are not evaluated from two
    threads at once (their work buffers are shared)."""
    with _locks_guard:
        return _locks.setdefault(key, threading.Lock())


def model_for(svc: Service, name: str, dataset: Any, params: dict[str, Any] | None,
              Ts: float | None, substeps: int | None) -> tuple[Any, Any]:
    """(model, cache key). Parameters: the dataset's fitted ``meta.model_params[name]``
    overridden by ``params``; Ts defaults to the dataset's time step."""
    from estune.models import get_model, model_class, model_names

    if name not in model_names():
        raise ApiError(404, f"model: no model named {name!r}; known: {model_names()}",
                       field="model")
    fitted = dict((dataset.meta.get("model_params") or {}).get(name) or {})
    merged = {**fitted, **(params or {})}
    Ts = Ts if Ts is not None else dataset.dt
    # the identity tells an edited user model of the same name apart: never a stale model
    ident = json.dumps(model_class(name).cache_identity(), sort_keys=True)
    key = (name, json.dumps(merged, sort_keys=True, default=str), float(Ts), substeps, ident)

    def build() -> Any:
        try:
            return get_model(name, merged, Ts=Ts, substeps=substeps)
        except ValidationError as exc:
            raise invalid(exc, "model_params") from None

    return svc.models.get(key, build), key
