"""Estimator registry. Each estimator module defines ``Config`` (a pydantic EstimatorConfig
whose ``estimator`` field is the registry name), ``run(model, dataset, config, x0=None) ->
Trace`` and optionally ``run_batch(model, datasets, config, x0s) -> list[Trace]`` for Monte
Carlo. Adding one is a module and a line in ``_REGISTRY``."""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

import numpy as np

from .base import EstimatorConfig, KalmanConfig, Status, Trace

_REGISTRY: dict[str, str] = {
    "ekf": "estune.estimators.ekf",
    "ukf": "estune.estimators.ukf",
    "mhe": "estune.estimators.mhe",
    "nnmhe": "estune.estimators.nnmhe",
    "ls": "estune.estimators.least_squares",
    "rls": "estune.estimators.least_squares",
}

#: estimators fast enough to answer synchronously (quick runs behind the sliders)
QUICK = {"ekf", "ukf", "ls", "rls"}


def _module(name: str) -> ModuleType:
    if name not in _REGISTRY:
        raise KeyError(f"unknown estimator {name!r}; known: {sorted(_REGISTRY)}")
    return importlib.import_module(_REGISTRY[name])


def config_class(name: str) -> type[EstimatorConfig]:
    mod = _module(name)
    configs = getattr(mod, "CONFIGS", None)
    cls = configs[name] if configs else mod.Config
    return cls  # type: ignore[no-any-return]


def parse_config(data: dict[str, Any]) -> EstimatorConfig:
    """Validate a config dict; ``estimator`` selects the class."""
    if "estimator" not in data:
        raise ValueError(f"estimator: required (one of {sorted(_REGISTRY)})")
    return config_class(str(data["estimator"])).model_validate(data)


def run(model: Any, dataset: Any, config: EstimatorConfig,
        x0: np.ndarray | None = None) -> Trace:
    return _module(config.estimator).run(model, dataset, config, x0=x0)  # type: ignore[no-any-return]


def run_batch(model: Any, datasets: list[Any], config: EstimatorConfig,
              x0s: list[np.ndarray | None]) -> list[Trace]:
    """Monte Carlo: one trace per (dataset, x0). Uses the estimator's batched path if it has one."""
    mod = _module(config.estimator)
    if hasattr(mod, "run_batch"):
        return mod.run_batch(model, datasets, config, x0s)  # type: ignore[no-any-return]
    return [mod.run(model, d, config, x0=x) for d, x in zip(datasets, x0s, strict=True)]


def estimator_names() -> list[str]:
    names = []
    for name in _REGISTRY:
        try:
            config_class(name)
        except (ImportError, AttributeError, KeyError):
            continue
        names.append(name)
    return names


def describe(name: str) -> dict[str, Any]:
    cls = config_class(name)
    return {"name": name, "quick": name in QUICK, "doc": (cls.__doc__ or "").strip(),
            "schema": cls.model_json_schema()}


__all__ = ["EstimatorConfig", "KalmanConfig", "Status", "Trace", "config_class", "describe",
           "estimator_names", "parse_config", "run", "run_batch"]
