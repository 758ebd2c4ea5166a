"""Model registry. Adding a model is one module and one line here."""

from __future__ import annotations

import importlib
from typing import Any

from .base import Model, ModelParams, Var

# registry name -> "module:Class"; imported lazily so one broken model never hides the others
_REGISTRY: dict[str, str] = {
    "battery": "estune.models.battery:BatteryThevenin",
    "quarter_car": "estune.models.quarter_car:QuarterCar",
    "ev_longitudinal": "estune.models.ev_longitudinal:EVLongitudinal",
    "landing_gear": "estune.models.landing_gear:LandingGear",
    "single_track": "estune.models.single_track:SingleTrack",
}


def model_class(name: str) -> type[Model]:
    if name not in _REGISTRY:
        raise KeyError(f"unknown model {name!r}; known: {sorted(_REGISTRY)}")
    module, cls = _REGISTRY[name].split(":")
    return getattr(importlib.import_module(module), cls)  # type: ignore[no-any-return]


def get_model(name: str, params: dict[str, Any] | None = None, *, Ts: float | None = None,
              substeps: int | None = None) -> Model:
    return model_class(name)(params, Ts=Ts, substeps=substeps)


def model_names() -> list[str]:
    """Names of the registered models whose module imports."""
    names = []
    for name in _REGISTRY:
        try:
            model_class(name)
        except (ImportError, AttributeError):
            continue
        names.append(name)
    return names


__all__ = ["Model", "ModelParams", "Var", "get_model", "model_class", "model_names"]
