"""Model registry: the built-in models, Python plugins and user model files.

- Built-ins: ``_BUILTIN`` below ("module:Class", imported on first use). An entry that fails to
  import raises an ``ImportError`` naming it: a typo never makes a model silently disappear.
- Plugins (``load_plugins``): the entry-point group ``estune.models`` (an entry is a Model
  subclass or a module whose own Model subclasses with a ``name`` are registered) and the
  ``.py`` files or folders of them on ``ESTUNE_MODEL_PATH`` (``os.pathsep``-separated). A plugin
  that fails is one line in ``plugin_errors()``; the CLI and ``estune serve`` print them.
- User models: declarations in ``ESTUNE_DATA_DIR/models/*.yaml`` (``user_models``), synced
  into the registry on every lookup, so every process (workers too) sees the current files.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
import threading
from pathlib import Path
from types import ModuleType
from typing import Any, Literal

from ..entries import resolve
from .base import Model, ModelParams, Var

Source = Literal["builtin", "plugin", "user"]
NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")
ENTRY_POINT_GROUP = "estune.models"

_BUILTIN: dict[str, str] = {
    "battery": "estune.models.battery:BatteryThevenin",
    "quarter_car": "estune.models.quarter_car:QuarterCar",
    "ev_longitudinal": "estune.models.ev_longitudinal:EVLongitudinal",
    "landing_gear": "estune.models.landing_gear:LandingGear",
    "single_track": "estune.models.single_track:SingleTrack",
}
# registry name -> "module:Class" (imported lazily) or the class itself
_REGISTRY: dict[str, str | type[Model]] = dict(_BUILTIN)
_SOURCES: dict[str, Source] = {}
_PLUGIN_ERRORS: list[str] = []
_LOADED: set[str] = set()  # plugin entries already loaded (entry points, path files)
_LOCK = threading.RLock()
_state = {"plugins": False}


def _check_class(cls: Any, where: str) -> type[Model]:
    if not (isinstance(cls, type) and issubclass(cls, Model)):
        raise TypeError(f"{where}: {cls!r} is not a Model subclass")
    for attr in ("name", "title", "states", "outputs"):
        if not hasattr(cls, attr):
            raise TypeError(f"{where}: model class {cls.__qualname__} has no {attr!r}")
    from .tuning_decl import class_problems

    for field, message in class_problems(cls)[:1]:  # a tuning objective naming no channel
        raise TypeError(f"{where}: {field}: {message}")
    return cls


def register_model(target: type[Model] | str, *, source: Source = "plugin",
                   replace: bool = False) -> str:
    """Register a Model subclass (or ``"module:Class"``, imported now) under its ``name``.
    A built-in name is refused, and so is a taken name unless ``replace``."""
    if source not in ("builtin", "plugin", "user"):
        raise ValueError(f"source: must be builtin, plugin or user, not {source!r}")
    where = target if isinstance(target, str) else getattr(target, "__qualname__", str(target))
    cls = _check_class(resolve(target, "model entry") if isinstance(target, str) else target,
                       where)
    name = str(cls.name)
    if not NAME_RE.match(name):
        raise ValueError(f"name: model name {name!r} must match {NAME_RE.pattern}")
    with _LOCK:
        if name in _BUILTIN and source != "builtin":
            raise ValueError(f"name: {name!r} is a built-in model; choose another name")
        if name in _REGISTRY and not replace and name not in _BUILTIN:
            raise ValueError(f"name: a {model_source_unlocked(name)} model {name!r} is "
                             "already registered")
        _REGISTRY[name] = cls
        _SOURCES[name] = source
    return name


def unregister_model(name: str) -> None:
    """Remove a registered plugin or user model (never a built-in)."""
    with _LOCK:
        if name in _BUILTIN:
            raise ValueError(f"name: {name!r} is a built-in model and cannot be removed")
        if name not in _REGISTRY:
            raise KeyError(f"unknown model {name!r}")
        del _REGISTRY[name]
        _SOURCES.pop(name, None)


def _ensure() -> None:
    """Plugins once per process; user model files on every call (cheap: one directory scan)."""
    if not _state["plugins"]:
        with _LOCK:  # another thread may be loading them: wait for it, never see half
            if not _state["plugins"]:
                load_plugins()
    from . import user_models

    user_models.sync()


def model_class(name: str) -> type[Model]:
    _ensure()
    with _LOCK:
        if name not in _REGISTRY:
            raise KeyError(f"unknown model {name!r}; known: {sorted(_REGISTRY)}")
        target = _REGISTRY[name]
    if isinstance(target, str):
        return _check_class(resolve(target, "model entry"), f"model {name!r}")
    return target


def get_model(name: str, params: dict[str, Any] | None = None, *, Ts: float | None = None,
              substeps: int | None = None) -> Model:
    return model_class(name)(params, Ts=Ts, substeps=substeps)


def model_names() -> list[str]:
    """Every registered name: built-ins, plugins, user models (a broken entry is listed and
    raises in ``model_class``)."""
    _ensure()
    with _LOCK:
        return list(_REGISTRY)


def model_source_unlocked(name: str) -> Source:
    if name in _BUILTIN:
        return "builtin"
    return _SOURCES.get(name, "plugin")


def model_source(name: str) -> Source:
    """``builtin``, ``plugin`` or ``user``; ``KeyError`` for an unknown name."""
    _ensure()
    with _LOCK:
        if name not in _REGISTRY:
            raise KeyError(f"unknown model {name!r}; known: {sorted(_REGISTRY)}")
        return model_source_unlocked(name)


def plugin_errors() -> list[str]:
    """One line per plugin or user model file that could not be registered."""
    _ensure()
    from . import user_models

    with _LOCK:
        return list(_PLUGIN_ERRORS) + user_models.errors()


# ---- plugins ------------------------------------------------------------------------------
def _register_module(mod: ModuleType, where: str) -> list[str]:
    """Register the Model subclasses a plugin module defines (not those it imports)."""
    names = []
    for _, obj in inspect.getmembers(mod, inspect.isclass):
        if (issubclass(obj, Model) and obj.__module__ == mod.__name__
                and isinstance(getattr(obj, "name", None), str)):
            names.append(register_model(obj, source="plugin"))
    if not names:
        raise ValueError(f"{where}: defines no Model subclass with a name")
    return names


def _load_entry_points() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(getattr(ep, "dist", None), "name", None)
        key = f"ep:{dist}:{ep.name}={ep.value}"
        if key in _LOADED:
            continue
        _LOADED.add(key)
        where = f"plugin entry point {ep.name} = {ep.value}" + (f" ({dist})" if dist else "")
        try:
            obj = ep.load()
            if isinstance(obj, ModuleType):
                _register_module(obj, where)
            else:
                register_model(_check_class(obj, where), source="plugin")
        except Exception as exc:  # noqa: BLE001 - any failure of foreign code is reported
            _PLUGIN_ERRORS.append(f"{where}: {type(exc).__name__}: {_one_line(exc)}")


def _path_files() -> list[tuple[str, Path | None]]:
    out: list[tuple[str, Path | None]] = []
    for entry in filter(None, os.environ.get("ESTUNE_MODEL_PATH", "").split(os.pathsep)):
        p = Path(entry).expanduser()
        if p.is_dir():
            out += [(str(f), f) for f in sorted(p.glob("*.py")) if not f.name.startswith("_")]
        elif p.is_file() and p.suffix == ".py":
            out.append((str(p), p))
        else:
            out.append((entry, None))
    return out


def _load_path() -> None:
    for where, path in _path_files():
        key = f"path:{where}"
        if key in _LOADED:
            continue
        _LOADED.add(key)
        if path is None:
            _PLUGIN_ERRORS.append(f"ESTUNE_MODEL_PATH {where}: not a .py file or a folder")
            continue
        # a stable name, so a worker process that loads the same file pickles the same classes
        digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]
        modname = f"estune_plugin_{digest}_{path.stem}"
        try:
            spec = importlib.util.spec_from_file_location(modname, path)
            if spec is None or spec.loader is None:
                raise ImportError("cannot load it as a module")
            mod = importlib.util.module_from_spec(spec)
            sys.modules[modname] = mod  # so classes pickle and dataclasses resolve
            spec.loader.exec_module(mod)
            _register_module(mod, f"ESTUNE_MODEL_PATH {where}")
        except Exception as exc:  # noqa: BLE001 - any failure of foreign code is reported
            sys.modules.pop(modname, None)
            _PLUGIN_ERRORS.append(f"ESTUNE_MODEL_PATH {where}: {type(exc).__name__}: "
                                  f"{_one_line(exc)}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:500]


def load_plugins() -> list[str]:
    """Load entry-point and ``ESTUNE_MODEL_PATH`` plugins not loaded yet (idempotent); returns
    ``plugin_errors()`` of the plugins."""
    with _LOCK:
        _load_entry_points()
        _load_path()
        _state["plugins"] = True
        return list(_PLUGIN_ERRORS)


__all__ = ["Model", "ModelParams", "Var", "get_model", "load_plugins", "model_class",
           "model_names", "model_source", "plugin_errors", "register_model",
           "unregister_model"]
