"""The one reader of YAML (and JSON) text that comes from users: job files, tuning files,
declarative model files, import mappings.

``load(text, what=...)`` is ``yaml.safe_load`` with four differences:

* **Bounded**: the text is at most ``max_bytes``; collections nest at most ``max_depth``
  levels; aliases may add at most ``max_alias_nodes`` nodes in total (a few-hundred-byte
  "billion laughs" file of anchors otherwise expands to gigabytes). The checks run on the
  parser's event stream, before anything is built.
* **Numbers are numbers**: YAML 1.1 reads ``1e-05``, ``1E5`` and ``.5e3`` (an exponent
  without a dot or without a sign) as strings; here they are floats, as in YAML 1.2 and JSON.
* **One error type**: :class:`YamlError` (a ``ValueError``) whose message starts with
  ``what`` and names the line, e.g. ``job file: line 12: nested deeper than 64 levels``.
* The C parser (libyaml) when available: fast, and not recursive.

``load_json(text, what=...)`` and ``check_depth(obj, what=...)`` give JSON the same limits.
"""

from __future__ import annotations

import json
import re
from typing import Any

import yaml

#: collections nested deeper than this are refused (a job file nests about 6 levels)
MAX_DEPTH = 64
#: nodes that aliases may add in total (the repository's own job files add a few dozen)
MAX_ALIAS_NODES = 10_000
#: default size cap of a text [bytes]
MAX_BYTES = 4 * 1024 * 1024


class YamlError(ValueError):
    """Text that cannot be read; the message names what it is and, where known, the line."""


_Base: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class SafeLoader(_Base):  # type: ignore[misc,valid-type]
    """safe_load's loader, plus floats written with an exponent but no dot (``1e-05``)."""


# YAML 1.2 floats that YAML 1.1 misses: 1e5, 1E-5, -2e+3, .5e3, 1.e5, 1.0e5 (no sign)
_FLOAT_12 = re.compile(r"""^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+
                          |\.[0-9][0-9_]*[eE][-+]?[0-9]+)$""", re.X)
SafeLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12,
                                 list("-+0123456789."))


def _where(what: str, mark: Any) -> str:
    return f"{what}: line {mark.line + 1}" if mark is not None else what


def check_events(text: str, what: str, *, max_depth: int = MAX_DEPTH,
                 max_alias_nodes: int = MAX_ALIAS_NODES) -> None:
    """Refuse deep nesting and alias bombs from the event stream (nothing is built)."""
    depth = 0
    # per open collection: [anchor, nodes so far]; sizes: anchor -> nodes of its subtree
    stack: list[list[Any]] = []
    sizes: dict[str, int] = {}
    alias_nodes = 0

    def add(n: int) -> None:
        if stack:
            stack[-1][1] += n

    try:
        for ev in yaml.parse(text, Loader=SafeLoader):
            if isinstance(ev, yaml.ScalarEvent):
                if ev.anchor:
                    sizes[ev.anchor] = 1
                add(1)
            elif isinstance(ev, yaml.MappingStartEvent | yaml.SequenceStartEvent):
                depth += 1
                if depth > max_depth:
                    raise YamlError(f"{_where(what, ev.start_mark)}: nested deeper than "
                                    f"{max_depth} levels")
                stack.append([ev.anchor, 1])
            elif isinstance(ev, yaml.MappingEndEvent | yaml.SequenceEndEvent):
                depth -= 1
                anchor, n = stack.pop()
                if anchor:
                    sizes[anchor] = n
                add(n)
            elif isinstance(ev, yaml.AliasEvent):
                n = sizes.get(ev.anchor or "", 1)
                alias_nodes += n
                if alias_nodes > max_alias_nodes:
                    raise YamlError(f"{_where(what, ev.start_mark)}: aliases (*{ev.anchor}) "
                                    f"expand to more than {max_alias_nodes} nodes; write the "
                                    "values out instead of using anchors")
                add(n)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, what) from None


def _yaml_error(exc: yaml.YAMLError, what: str) -> YamlError:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f" at line {mark.line + 1}" if mark is not None else ""
    return YamlError(f"{what}: invalid YAML{where}: {problem}")


def load(text: str | bytes, what: str = "file", *, max_bytes: int = MAX_BYTES,
         max_depth: int = MAX_DEPTH, max_alias_nodes: int = MAX_ALIAS_NODES) -> Any:
    """Parse YAML (or JSON, a subset) from a user, within the limits above."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise YamlError(f"{what}: not UTF-8 text") from None
    if len(text) > max_bytes or len(text.encode("utf-8", "surrogatepass")) > max_bytes:
        raise YamlError(f"{what}: {len(text.encode('utf-8', 'surrogatepass'))} bytes, over "
                        f"the limit of {max_bytes}")
    check_events(text, what, max_depth=max_depth, max_alias_nodes=max_alias_nodes)
    try:
        return yaml.load(text, Loader=SafeLoader)  # noqa: S506  (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, what) from None
    except RecursionError:  # not reached after check_events; never a 500 regardless
        raise YamlError(f"{what}: nested too deeply") from None


def check_depth(obj: Any, what: str = "body", max_depth: int = MAX_DEPTH) -> None:
    """Refuse parsed JSON/YAML nested deeper than ``max_depth`` (iterative: any depth)."""
    todo: list[tuple[Any, int]] = [(obj, 0)]
    while todo:
        o, d = todo.pop()
        if isinstance(o, dict | list | tuple):
            if d + 1 > max_depth:
                raise YamlError(f"{what}: nested deeper than {max_depth} levels")
            todo.extend((v, d + 1) for v in (o.values() if isinstance(o, dict) else o))


def load_json(text: str | bytes, what: str = "body", *, max_bytes: int = MAX_BYTES,
              max_depth: int = MAX_DEPTH) -> Any:
    """``json.loads`` within the same limits; errors are :class:`YamlError` naming ``what``."""
    if len(text) > max_bytes:
        raise YamlError(f"{what}: {len(text)} bytes, over the limit of {max_bytes}")
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise YamlError(f"{what}: invalid JSON: {exc}") from None
    except RecursionError:  # the C decoder stops at the interpreter's recursion limit
        raise YamlError(f"{what}: nested deeper than {max_depth} levels") from None
    check_depth(data, what, max_depth)
    return data
