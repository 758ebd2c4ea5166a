"""The search space of a tuning study, generated from an estimator's config JSON schema.

Every numeric field of the base config that the schema allows to be a number or a diagonal
(covariances ``P0``/``Q``/``R``, MHE arrival weights ``rho``/``P``/``arrival_Q``, tolerances)
becomes one log-uniform parameter per entry, between ``base / spread`` and ``base · spread``;
integer fields of the base config (the MHE window ``N``) become integer parameters between
``base / 2`` and ``base · 2`` clipped to the schema's bounds. Entries that are zero, full
matrices, booleans and strings are kept as in the base config. The user fixes or narrows any
entry through ``overrides`` keyed by field (``"Q"``) or entry (``"Q[4]"``), and may offer a
categorical choice (``{"choices": ["gn", "ipopt"]}``) for any field.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: never tuned: identity and initial state are not tuning knobs
_SKIP = {"estimator", "x0"}
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


class Override(BaseModel):
    """Fix (``fixed``), narrow (``low``/``high``, ``spread``) or offer ``choices`` for an entry."""

    model_config = ConfigDict(extra="forbid")
    fixed: Any = None
    low: float | None = None
    high: float | None = None
    spread: float | None = Field(default=None, gt=1.0)
    choices: list[Any] | None = None
    log: bool | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Override:
        if self.fixed is not None and any(v is not None for v in (self.low, self.high,
                                                                  self.spread, self.choices)):
            raise ValueError("fixed: give either 'fixed' or a range/choices, not both")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError("low: must be below high")
        if self.choices is not None and not self.choices:
            raise ValueError("choices: give at least one choice")
        return self


@dataclass(frozen=True)
class Param:
    """One dimension of the search space."""

    name: str  # "Q[2]", "N", "solver"
    field: str
    index: int | None  # entry of a diagonal; None = the whole (scalar) field
    kind: str  # "float" | "int" | "categorical"
    low: float = math.nan
    high: float = math.nan
    log: bool = True
    choices: tuple[Any, ...] = ()

    def suggest(self, trial: Any) -> Any:
        if self.kind == "categorical":
            return trial.suggest_categorical(self.name, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.name, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "kind": self.kind}
        if self.kind == "categorical":
            d["choices"] = list(self.choices)
        else:
            d.update(low=self.low, high=self.high, log=self.log)
        return d


@dataclass
class SearchSpace:
    """Parameters to sample and how to put a sample back into a full config."""

    estimator: str
    base: dict[str, Any]
    params: list[Param]

    def config_from(self, values: dict[str, Any]) -> dict[str, Any]:
        """The full config dict for sampled ``values`` (keyed by parameter name)."""
        cfg = {k: (list(v) if isinstance(v, list) else v) for k, v in self.base.items()}
        for p in self.params:
            if p.name not in values:
                continue
            v = values[p.name]
            if p.index is None:
                cfg[p.field] = v
            else:
                cfg[p.field][p.index] = v
        return cfg

    def suggest(self, trial: Any) -> dict[str, Any]:
        return self.config_from({p.name: p.suggest(trial) for p in self.params})

    def values_of(self, config: dict[str, Any]) -> dict[str, Any]:
        """Parameter values of a full config (to enqueue a hand tuning as a trial)."""
        out: dict[str, Any] = {}
        for p in self.params:
            v = config.get(p.field)
            v = v if p.index is None else (v[p.index] if isinstance(v, list) else v)
            if p.kind == "categorical" or (isinstance(v, int | float)
                                            and p.low <= v <= p.high):
                out[p.name] = v
        return out

    def describe(self) -> list[dict[str, Any]]:
        return [p.to_dict() for p in self.params]


def _types(prop: dict[str, Any]) -> set[str]:
    """The JSON types a schema property accepts: 'number', 'integer', 'diag', 'matrix', ..."""
    out: set[str] = set()
    for s in prop.get("anyOf", [prop]):
        t = s.get("type")
        if t == "array":
            inner = s.get("items", {}).get("type")
            out.add("diag" if inner in ("number", "integer") else "matrix")
        elif t is not None:
            out.add(str(t))
        if "enum" in s or "const" in s:
            out.add("enum")
    return out


def _int_bounds(prop: dict[str, Any]) -> tuple[float, float]:
    lo, hi = -math.inf, math.inf
    for s in prop.get("anyOf", [prop]):
        if s.get("type") == "integer":
            lo = float(s.get("minimum", s.get("exclusiveMinimum", -math.inf)))
            hi = float(s.get("maximum", s.get("exclusiveMaximum", math.inf)))
    return lo, hi


def build_space(estimator: str, base: dict[str, Any], spread: float = 100.0,
                overrides: dict[str, Override] | None = None,
                schema: dict[str, Any] | None = None) -> SearchSpace:
    """The search space around ``base`` for ``estimator`` (schema from the registry unless
    given). Raises ValueError naming the override key that does not fit the schema."""
    if schema is None:
        from estune.estimators import describe

        schema = describe(estimator)["schema"]
    props: dict[str, Any] = schema.get("properties", {})
    overrides = dict(overrides or {})
    base = {k: v for k, v in base.items() if k != "estimator"}
    for key in overrides:
        m = _KEY.match(key)
        if m is None:
            raise ValueError(f"overrides.{key}: write a field name or field[index]")
        if m.group(1) not in props or m.group(1) in _SKIP:
            raise ValueError(f"overrides.{key}: estimator {estimator!r} has no tunable field "
                             f"{m.group(1)!r}; known: {sorted(set(props) - _SKIP)}")
    params: list[Param] = []
    for name, prop in props.items():
        if name in _SKIP:
            continue
        types = _types(prop)
        value = base.get(name, prop.get("default"))
        whole = overrides.get(name)
        if whole is not None and whole.fixed is not None:
            base[name] = whole.fixed
            continue
        if whole is not None and whole.choices is not None:
            params.append(Param(name, name, None, "categorical", choices=tuple(whole.choices)))
            continue
        if name not in base and whole is None:
            continue  # a default the user did not ask to tune
        if isinstance(value, bool) or value is None:
            continue
        if isinstance(value, int) and "integer" in types:
            params.append(_int_param(name, value, _int_bounds(prop), whole))
            base[name] = value
        elif isinstance(value, int | float) and "number" in types:
            p = _float_param(name, name, None, float(value), spread, whole)
            if p is not None:
                params.append(p)
            base[name] = value
        elif isinstance(value, list) and "diag" in types and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            base[name] = [float(v) for v in value]
            for i, v in enumerate(value):
                entry = overrides.get(f"{name}[{i}]")
                if entry is not None and entry.fixed is not None:
                    base[name][i] = float(entry.fixed)
                    continue
                p = _float_param(f"{name}[{i}]", name, i, float(v), spread, entry or whole)
                if p is not None:
                    params.append(p)
    for key in overrides:
        m = _KEY.match(key)
        assert m is not None
        if m.group(2) is not None:
            v = base.get(m.group(1))
            if not isinstance(v, list) or int(m.group(2)) >= len(v):
                raise ValueError(f"overrides.{key}: the base config's {m.group(1)} has no "
                                 f"entry {m.group(2)}")
    return SearchSpace(estimator, base, params)


def _float_param(name: str, field: str, index: int | None, value: float, spread: float,
                 ov: Override | None) -> Param | None:
    s = ov.spread if ov is not None and ov.spread is not None else spread
    lo = ov.low if ov is not None and ov.low is not None else None
    hi = ov.high if ov is not None and ov.high is not None else None
    if value <= 0 and (lo is None or hi is None):
        return None  # a zero entry has no scale to search around: kept as given
    lo = value / s if lo is None else lo
    hi = value * s if hi is None else hi
    log = ov.log if ov is not None and ov.log is not None else lo > 0
    if log and lo <= 0:
        raise ValueError(f"overrides.{name}.low: a log-uniform range needs low > 0")
    if not lo < hi:
        raise ValueError(f"overrides.{name}: low ({lo:g}) must be below high ({hi:g})")
    return Param(name, field, index, "float", lo, hi, log)


def _int_param(name: str, value: int, bounds: tuple[float, float],
               ov: Override | None) -> Param:
    lo = ov.low if ov is not None and ov.low is not None else max(1.0, value / 2)
    hi = ov.high if ov is not None and ov.high is not None else value * 2.0
    lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
    lo, hi = float(math.ceil(lo)), float(math.floor(hi))
    if not lo < hi:
        raise ValueError(f"overrides.{name}: integer range [{lo:g}, {hi:g}] is empty")
    log = ov.log if ov is not None and ov.log is not None else False
    return Param(name, name, None, "int", lo, hi, log)
