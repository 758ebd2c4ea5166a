"""User models kept as files: ``ESTUNE_DATA_DIR/models/<name>.yaml`` (the text as given).

``add_model`` checks a declaration, refuses a name taken by a built-in or a plugin, writes the
file atomically and registers it (source ``user``); ``remove_model`` deletes it. ``sync`` (called
by every registry lookup) keeps the registry equal to the folder's files, so another process
(the API, a pool or Dask worker with the same data dir) sees an added, edited or removed model
without a restart; a file is parsed again only when its size or modification time changes.
"""

from __future__ import annotations

import os
import re
import tempfile
import threading
from pathlib import Path
from typing import Any

from .declarative import DeclaredModel, ModelFileError, check

_LOCK = threading.RLock()
#: path -> ((mtime_ns, size), class or None, error line or None) of the files parsed so far
_PARSED: dict[str, tuple[tuple[int, int], type[DeclaredModel] | None, str | None]] = {}
_state: dict[str, Any] = {"signature": None, "errors": []}


class ModelExistsError(ValueError):
    """A user model of that name exists and ``overwrite`` was not asked for."""


def models_dir() -> Path:
    """The folder of user model files (follows ``ESTUNE_DATA_DIR`` at every call)."""
    from estune.data.registry import data_dir

    return data_dir() / "models"


def validate_model_text(text: str) -> tuple[type[DeclaredModel] | None, list[ModelFileError]]:
    """(class, []) or (None, errors), a name taken by a built-in or plugin model included (a
    user model's is fine: adding it with ``overwrite`` replaces it); stores nothing."""
    from . import model_names, model_source

    cls, errs = check(text)
    if cls is not None and cls.name in model_names() and model_source(cls.name) != "user":
        kind = "built-in" if model_source(cls.name) == "builtin" else model_source(cls.name)
        return None, [ModelFileError(_name_line(text), "name", f"{cls.name!r} is a {kind} "
                                                               "model; choose another name")]
    return cls, errs


def _name_line(text: str) -> int | None:
    for i, line in enumerate(text.splitlines(), 1):
        if re.match(r'^\s*[{,]?\s*"?name"?\s*:', line):
            return i
    return None


def _path(name: str) -> Path:
    return models_dir() / f"{name}.yaml"


def add_model(text: str, overwrite: bool = False) -> str:
    """Check, store and register a declaration; returns its name. Raises ``ModelFileError``
    for a bad file, ``ValueError`` (starting ``name:``) for a built-in or plugin name and
    ``ModelExistsError`` for a user model's without ``overwrite``; stores nothing then."""
    from . import model_names, model_source

    cls, errs = check(text)
    if cls is None:
        raise errs[0]
    name = cls.name
    with _LOCK:
        if name in model_names():
            source = model_source(name)
            if source != "user":
                kind = "built-in" if source == "builtin" else source
                raise ValueError(f"name: {name!r} is a {kind} model; choose another name")
            if not overwrite:
                raise ModelExistsError(f"name: a user model {name!r} exists (overwrite it "
                                       "to replace it)")
        _write_atomic(_path(name), text)
        sync()
    return name


def remove_model(name: str) -> None:
    """Delete a user model. ``KeyError`` for an unknown name, ``ValueError`` for a built-in or
    plugin model."""
    from . import model_names, model_source

    with _LOCK:
        if name not in model_names():
            raise KeyError(f"unknown model {name!r}")
        source = model_source(name)
        if source != "user":
            kind = "built-in" if source == "builtin" else source
            raise ValueError(f"name: {name!r} is a {kind} model, not a user model")
        _path(name).unlink(missing_ok=True)
        sync()


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _scan(folder: Path) -> list[tuple[str, int, int]]:
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return []
    out = []
    for e in entries:
        if e.name.endswith(".yaml") and not e.name.startswith(".") and e.is_file():
            st = e.stat()
            out.append((e.path, st.st_mtime_ns, st.st_size))
    return sorted(out)


def _parse(path: str, stamp: tuple[int, int]) -> tuple[type[DeclaredModel] | None, str | None]:
    hit = _PARSED.get(path)
    if hit is not None and hit[0] == stamp:
        return hit[1], hit[2]
    cls: type[DeclaredModel] | None = None
    err: str | None = None
    try:
        cls, errs = check(Path(path).read_text(encoding="utf-8"))
        if cls is None:
            err = str(errs[0])
        elif f"{cls.name}.yaml" != Path(path).name:
            err = f"declares name {cls.name!r}, the file must be {cls.name}.yaml"
            cls = None
    except (OSError, UnicodeDecodeError) as exc:
        err = f"cannot read it: {exc}"
    _PARSED[path] = (stamp, cls, err)
    return cls, err


def sync() -> None:
    """Make the registry's user models equal to the files of ``models_dir()``."""
    from . import _LOCK as REGISTRY_LOCK
    from . import _REGISTRY, _SOURCES, register_model, unregister_model

    folder = models_dir()
    files = _scan(folder)
    signature = (str(folder), tuple(files))
    if signature == _state["signature"]:
        return
    with _LOCK, REGISTRY_LOCK:
        wanted: dict[str, type[DeclaredModel]] = {}
        errors: list[str] = []
        for path, mtime, size in files:
            cls, err = _parse(path, (mtime, size))
            if cls is None:
                errors.append(f"user model file {path}: {err}")
            else:
                wanted[cls.name] = cls
        for name in [n for n, s in _SOURCES.items() if s == "user" and n not in wanted]:
            unregister_model(name)
        for name, cls in wanted.items():
            if _REGISTRY.get(name) is cls:
                continue
            if name in _REGISTRY and _SOURCES.get(name) != "user":
                errors.append(f"user model file {folder / (name + '.yaml')}: the name {name!r} "
                              "is taken by a built-in or plugin model")
                continue
            register_model(cls, source="user", replace=True)
        _state["signature"], _state["errors"] = signature, errors


def errors() -> list[str]:
    """One line per user model file that is not registered (bad or colliding)."""
    return list(_state["errors"])
