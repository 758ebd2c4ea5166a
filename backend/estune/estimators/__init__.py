"""Estimator registry. Each estimator module defines ``Config`` (a pydantic EstimatorConfig
whose ``estimator`` field is the registry name), ``run(model, dataset, config, x0=None) ->
Trace`` and optionally ``run_batch(model, datasets, config, x0s) -> list[Trace]`` for Monte
Carlo. A module declares what it can do as ``CAPABILITIES`` (``capabilities.Capabilities``;
absent = ``capabilities.DEFAULT``). Adding a built-in is a module and a line in ``_BUILTIN``;
others call ``register_estimator``."""

from __future__ import annotations

import re
from types import ModuleType
from typing import Any

import numpy as np

from ..entries import resolve
from .base import EstimatorConfig, KalmanConfig, Status, Trace
from .capabilities import DEFAULT, Capabilities

_BUILTIN: dict[str, str] = {
    "ekf": "estune.estimators.ekf",
    "ukf": "estune.estimators.ukf",
    "mhe": "estune.estimators.mhe",
    "nnmhe": "estune.estimators.nnmhe",
    "ls": "estune.estimators.least_squares",
    "rls": "estune.estimators.least_squares",
    "pf": "estune.estimators.pf",
}
# registry name -> dotted module path (imported on first use) or the module itself
_REGISTRY: dict[str, str | ModuleType] = dict(_BUILTIN)
_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")


def _import(name: str, target: str | ModuleType) -> ModuleType:
    if isinstance(target, ModuleType):
        return target
    return resolve(target, f"estimator {name!r}")  # type: ignore[no-any-return]


def _module(name: str) -> ModuleType:
    if name not in _REGISTRY:
        raise KeyError(f"unknown estimator {name!r}; known: {sorted(_REGISTRY)}")
    return _import(name, _REGISTRY[name])


def register_estimator(name: str, module: str | ModuleType, *, replace: bool = False) -> str:
    """Register an estimator module (dotted path, imported now, or the module): it has
    ``Config`` (or ``CONFIGS[name]``) whose ``estimator`` field is ``name``, ``run`` and
    optionally ``run_batch``. A built-in name is refused, a taken one unless ``replace``."""
    if not _NAME_RE.match(name):
        raise ValueError(f"name: estimator name {name!r} must match {_NAME_RE.pattern}")
    if name in _BUILTIN:
        raise ValueError(f"name: {name!r} is a built-in estimator; choose another name")
    if name in _REGISTRY and not replace:
        raise ValueError(f"name: an estimator {name!r} is already registered")
    mod = _import(name, module)
    configs = getattr(mod, "CONFIGS", None)
    cls = configs.get(name) if isinstance(configs, dict) else getattr(mod, "Config", None)
    if not (isinstance(cls, type) and issubclass(cls, EstimatorConfig)):
        raise TypeError(f"estimator {name!r}: module {mod.__name__} has no Config (or "
                        f"CONFIGS[{name!r}]) subclass of EstimatorConfig")
    if not callable(getattr(mod, "run", None)):
        raise TypeError(f"estimator {name!r}: module {mod.__name__} has no run()")
    _REGISTRY[name] = mod
    return name


def unregister_estimator(name: str) -> None:
    """Remove a registered (non built-in) estimator."""
    if name in _BUILTIN:
        raise ValueError(f"name: {name!r} is a built-in estimator and cannot be removed")
    if name not in _REGISTRY:
        raise KeyError(f"unknown estimator {name!r}")
    del _REGISTRY[name]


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


def capabilities_of(name: str) -> Capabilities:
    """What the estimator declares (its module's ``CAPABILITIES``, per name for a module with
    ``CONFIGS``); a module that declares nothing gets ``capabilities.DEFAULT``."""
    caps = getattr(_module(name), "CAPABILITIES", DEFAULT)
    if isinstance(caps, dict):
        caps = caps.get(name, DEFAULT)
    if not isinstance(caps, Capabilities):
        raise TypeError(f"estimator {name!r}: CAPABILITIES must be a Capabilities")
    return caps


def _seeded(name: str, seed: int | None) -> dict[str, Any]:
    return {"seed": seed} if seed is not None and capabilities_of(name).uses_seed else {}


def run(model: Any, dataset: Any, config: EstimatorConfig,
        x0: np.ndarray | None = None, seed: int | None = None) -> Trace:
    """One run; ``seed`` reaches the estimators that declare ``uses_seed``."""
    kw = _seeded(config.estimator, seed)
    return _module(config.estimator).run(model, dataset, config, x0=x0, **kw)  # type: ignore[no-any-return]


def run_batch(model: Any, datasets: list[Any], config: EstimatorConfig,
              x0s: list[np.ndarray | None], seeds: list[int] | None = None) -> list[Trace]:
    """Monte Carlo: one trace per (dataset, x0[, seed]). Uses the estimator's batched path if
    it has one; ``seeds`` (one per dataset) reach the estimators that declare ``uses_seed``."""
    mod = _module(config.estimator)
    if seeds is not None and capabilities_of(config.estimator).uses_seed:
        return [mod.run(model, d, config, x0=x, seed=s)
                for d, x, s in zip(datasets, x0s, seeds, strict=True)]
    if hasattr(mod, "run_batch"):
        return mod.run_batch(model, datasets, config, x0s)  # type: ignore[no-any-return]
    return [mod.run(model, d, config, x0=x) for d, x in zip(datasets, x0s, strict=True)]


def estimator_names() -> list[str]:
    """Every registered name (a broken entry is listed and raises where it is used)."""
    return list(_REGISTRY)


def estimators_for(model: Any) -> list[str]:
    """The registered estimators whose ``requires`` the model (instance or class) meets."""
    out = []
    for n in _REGISTRY:
        try:
            if capabilities_of(n).supports(model):
                out.append(n)
        except ImportError:  # a broken entry raises where it is run, not in every model list
            continue
    return out


def describe(name: str) -> dict[str, Any]:
    cls = config_class(name)
    caps = capabilities_of(name)
    return {"name": name, "quick": caps.quick, "doc": (cls.__doc__ or "").strip(),
            "schema": cls.model_json_schema(), "capabilities": caps.to_dict()}


__all__ = ["Capabilities", "EstimatorConfig", "KalmanConfig", "Status", "Trace",
           "capabilities_of", "config_class", "describe", "estimator_names", "estimators_for",
           "parse_config", "register_estimator", "run", "run_batch", "unregister_estimator"]
