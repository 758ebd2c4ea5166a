"""Registry entries: the ``"module:attribute"`` (or ``"module"``) strings that the registries
(models, estimators, loaders, export writers, control scenarios, job kinds, simulators) keep
and import on first use, so ``import estune`` pays for none of them.
"""

from __future__ import annotations

import importlib
import re
from typing import Any

#: the form of a ``"module:attribute"`` entry
ENTRY = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


def is_entry(spec: object) -> bool:
    """``spec`` is a string of the form ``"module:attribute"``."""
    return isinstance(spec, str) and ENTRY.match(spec) is not None


def resolve(spec: str, what: str) -> Any:
    """The object ``spec`` names: the attribute of ``"module:attribute"``, or the module of
    ``"module"``. An entry that does not import or lacks the attribute raises ``ImportError``
    naming ``what`` and the entry: a typo never makes a registered thing disappear."""
    module, _, attr = spec.partition(":")
    try:
        mod = importlib.import_module(module)
        return getattr(mod, attr) if attr else mod
    except (ImportError, AttributeError) as exc:
        raise ImportError(f"{what} ({spec}): {type(exc).__name__}: {exc}") from exc
