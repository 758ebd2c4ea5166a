"""Config field metadata: one declaration per setting, read by job validation, the dashboard's
forms, tuning and the docs (ARCHITECTURE.md "Config field metadata").

A setting is declared with :func:`setting`, which is ``pydantic.Field`` plus JSON-schema
extensions:

- ``x-kind``: what the value is (:data:`KINDS`);
- ``x-dim``: the model dimension a vector or matrix runs over (:data:`DIMS`);
- ``x-range``: ``[lo, hi]``, a slider range hint (not a validation bound);
- ``x-scale``: ``log`` or ``linear``, how a slider over the range moves.

Everything else reads these back from ``Config.model_json_schema()`` (:func:`field_meta`), so
the schema the API serves is the one source.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

#: model dimensions a vector/matrix setting can run over; ``parameters`` is the model's
#: identified parameters (``model.parameter_names``, LS/RLS)
DIMS = ("states", "outputs", "inputs", "parameters")
#: covariance: PSD matrix (diagonal list, full matrix, or scalar times I where allowed);
#: weight: an inverse covariance in the same forms; vector: one value per entry of ``x-dim``;
#: count: a positive integer size (window, particles, layers); scalar: a real number;
#: choice: one of an enum; flag: a boolean; path: a file or folder; options: a nested model
KINDS = ("covariance", "weight", "vector", "count", "scalar", "choice", "flag", "path",
         "options")
SCALES = ("log", "linear")
#: kinds whose value is sized by ``x-dim`` (job validation checks them against the model)
SIZED_KINDS = ("covariance", "weight", "vector")
#: ``x-definite`` of a covariance or weight: ``positive`` (definite: every diagonal entry or
#: scalar > 0) or ``semidefinite`` (>= 0, e.g. process noise that may be zero); one validator
#: (``base.check_definite``) and the dashboard's matrix editor read it
DEFINITENESS = ("positive", "semidefinite")
MATRIX_KINDS = ("covariance", "weight")


def setting(default: Any = ..., *, description: str, kind: str, dim: str | None = None,
            range: tuple[float, float] | None = None, scale: str | None = None,
            definite: str | None = None, advanced: bool = False, **constraints: Any) -> Any:
    """``Field(default, description=..., **constraints)`` with the metadata extensions
    (``advanced``: ``x-advanced``, a setting an ordinary user rarely changes; the Tune form
    shows it collapsed)."""
    if kind not in KINDS:
        raise ValueError(f"x-kind: {kind!r} is not one of {KINDS}")
    if dim is not None and dim not in DIMS:
        raise ValueError(f"x-dim: {dim!r} is not one of {DIMS}")
    if (dim is None) != (kind not in SIZED_KINDS):
        raise ValueError(f"x-dim: kind {kind!r} {'needs' if dim is None else 'takes no'} x-dim")
    if (definite is None) != (kind not in MATRIX_KINDS):
        raise ValueError(f"x-definite: kind {kind!r} "
                         f"{'needs' if definite is None else 'takes no'} x-definite")
    if definite is not None and definite not in DEFINITENESS:
        raise ValueError(f"x-definite: {definite!r} is not one of {DEFINITENESS}")
    if scale is not None and scale not in SCALES:
        raise ValueError(f"x-scale: {scale!r} is not one of {SCALES}")
    extra: dict[str, Any] = {"x-kind": kind}
    if dim is not None:
        extra["x-dim"] = dim
    if definite is not None:
        extra["x-definite"] = definite
    if advanced:
        extra["x-advanced"] = True
    if range is not None:
        lo, hi = range
        if not lo < hi:
            raise ValueError(f"x-range: [{lo}, {hi}] must be increasing")
        extra["x-range"] = [lo, hi]
    if scale is not None:
        extra["x-scale"] = scale
    if "default_factory" in constraints:
        return Field(description=description, json_schema_extra=extra, **constraints)
    return Field(default, description=description, json_schema_extra=extra, **constraints)


def field_meta(cls: type[BaseModel]) -> dict[str, dict[str, Any]]:
    """``{field: {"kind", "dim"?, "range"?, "scale"?, "description"?}}`` of a config class, read
    from its JSON schema (so it says what the API serves)."""
    props = cls.model_json_schema().get("properties", {})
    out: dict[str, dict[str, Any]] = {}
    for name, p in props.items():
        m = {k[2:]: v for k, v in p.items() if k.startswith("x-")}
        if "description" in p:
            m["description"] = p["description"]
        out[name] = m
    return out


def sized_fields(cls: type[BaseModel]) -> dict[str, tuple[str, str]]:
    """``{field: (kind, dim)}`` of the settings sized by a model dimension."""
    return {n: (m["kind"], m["dim"]) for n, m in field_meta(cls).items()
            if m.get("kind") in SIZED_KINDS and "dim" in m}


def dim_size(model: Any, dim: str) -> int | None:
    """How many entries ``dim`` has for ``model`` (None: the model does not say, e.g. a model
    without identified parameters)."""
    if dim == "states":
        return int(model.nx)
    if dim == "outputs":
        return int(model.nz)
    if dim == "inputs":
        return int(model.nu)
    if dim == "parameters":
        names = getattr(model, "parameter_names", None)
        return None if names is None else len(names)
    raise ValueError(f"x-dim: {dim!r} is not one of {DIMS}")


def undocumented(cls: type[BaseModel], prefix: str = "") -> list[str]:
    """Fields (nested option models included, as ``a.b``) without a description or without an
    ``x-kind``: the contract test fails on any."""
    schema = cls.model_json_schema()
    return _missing(schema, schema, prefix)


def _missing(node: dict[str, Any], root: dict[str, Any], prefix: str) -> list[str]:
    out: list[str] = []
    for name, p in node.get("properties", {}).items():
        if name == "estimator":  # the registry name, a Literal: documented by the registry
            continue
        where = f"{prefix}{name}"
        if not p.get("description"):
            out.append(f"{where}: no description")
        if p.get("x-kind") not in KINDS:
            out.append(f"{where}: no x-kind")
        elif p["x-kind"] in MATRIX_KINDS and p.get("x-definite") not in DEFINITENESS:
            out.append(f"{where}: no x-definite")
        ref = p.get("$ref") or next((a.get("$ref") for a in p.get("anyOf", []) + p.get(
            "allOf", []) if isinstance(a, dict) and a.get("$ref")), None)
        if ref:
            sub = root.get("$defs", {}).get(ref.rsplit("/", 1)[-1], {})
            out += _missing(sub, root, f"{where}.")
    return out
