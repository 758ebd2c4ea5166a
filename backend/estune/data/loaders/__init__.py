"""The registry of file loaders: one entry per import ``format``, read by ``data/importer.py``.

A loader is ``load(path, name, mapping, *, fmt, provenance, nonfinite) -> Dataset`` that raises
``DatasetImportError`` (or any ``DatasetError``) naming the field or column at fault; entries
name it as ``"module:function"`` and are imported on first use, so ``import estune`` pays for
none of them. ``register_loader`` adds one and refuses a bad entry loudly.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from ...entries import is_entry, resolve

Loader = Callable[..., Any]

_FORMAT = re.compile(r"^[a-z][a-z0-9-]*$")

#: format -> "module:function", in the order formats are listed to users
_LOADERS: dict[str, str] = {}


def register_loader(fmt: str, target: str, *, replace: bool = False) -> None:
    """Register the loader ``target`` (``"module:function"``) for ``fmt``. A malformed name or
    target, or a format already registered (without ``replace``), raises ``ValueError``."""
    if not isinstance(fmt, str) or not _FORMAT.match(fmt):
        raise ValueError(f"format: {fmt!r} must match {_FORMAT.pattern}")
    if not is_entry(target):
        raise ValueError(f"loader: {target!r} for format {fmt!r} must be 'module:function'")
    if fmt in _LOADERS and not replace:
        raise ValueError(f"format: {fmt!r} has a loader already ({_LOADERS[fmt]})")
    _LOADERS[fmt] = target


def formats() -> tuple[str, ...]:
    """Every registered import format."""
    return tuple(_LOADERS)


def loader(fmt: str) -> Loader:
    """The loader of ``fmt``; ``KeyError`` for an unknown format, ``ImportError`` naming the
    entry when it does not import or lacks the function (never silently skipped)."""
    return resolve(_LOADERS[fmt], f"loader of format {fmt!r}")  # type: ignore[no-any-return]


for _fmt, _target in (("nasa-rw", "estune.data.loaders.nasa_rw:load_extract"),
                      ("bucknell", "estune.data.loaders.bucknell:load_bucknell"),
                      ("tyre-ttc", "estune.data.loaders.tyre_test:load_tyre_dataset"),
                      ("csv", "estune.data.loaders.tabular:load_tabular"),
                      ("parquet", "estune.data.loaders.tabular:load_tabular"),
                      ("mat", "estune.data.loaders.tabular:load_tabular")):
    register_loader(_fmt, _target)
