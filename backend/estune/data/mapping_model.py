"""An import mapping read against a model: carried parameters, default roles, checks.

``model_params: {MODEL: {...}}`` is validated against ``MODEL``'s ``Params`` (merged over the
defaults, so cross-field rules apply) and kept as given, with validated values, for
``meta["model_params"]`` (the runner and the quick run merge it under their own params).

With ``model`` named, roles the mapping leaves empty default to the file's columns named like
the model's channels: ``inputs`` and ``outputs`` to the model's inputs and outputs, ``truth``
to its states whose column is not already used as an input or output (a measured ``v`` is not
the true ``v``). Then every model input and output must be mapped, every truth channel must be
a state or derived variable of the model, and units are compared where both declare one.
Every error names the mapping field and the channel.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from estune.data.schema import DatasetImportError

if TYPE_CHECKING:
    from estune.data.columns import ColumnMapping

_ROLES = {"inputs": "input", "outputs": "output", "truth": "truth"}


def _model_class(name: str, field: str) -> Any:
    from estune.models import model_class, model_names

    try:
        return model_class(name)
    except KeyError:
        raise DatasetImportError(
            f"{field}: no model named {name!r}; known: {', '.join(model_names())}") from None


def validate_model_params(raw: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``{model: params}`` checked against each model's ``Params``; the given keys only, with
    their validated (JSON) values."""
    out: dict[str, dict[str, Any]] = {}
    for name, params in raw.items():
        field = f"mapping.model_params.{name}"
        cls = _model_class(name, field)
        if not isinstance(params, Mapping):
            raise DatasetImportError(f"{field}: must be an object of parameter values")
        try:
            p = cls.Params.model_validate(dict(params))
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = ".".join(str(x) for x in err["loc"])
            raise DatasetImportError(f"{field}.{loc}: {err['msg']}") from None
        out[name] = p.model_dump(mode="json", include=set(params))
    return out


def _normalise_unit(unit: str | None) -> str:
    from estune.data.binding import normalise_unit

    return normalise_unit(unit)


def apply_model(m: ColumnMapping, columns: Mapping[str, Any],
                params: Mapping[str, Any] | None = None) -> ColumnMapping:
    """``m`` with default roles filled from ``m.model``'s channel names, checked against the
    model (see the module docstring). ``params`` build the model (derived variables may
    depend on them)."""
    assert m.model is not None
    cls = _model_class(m.model, "mapping.model")
    try:
        model = cls(dict(params or {}))
    except (ValidationError, TypeError, ValueError) as exc:
        raise DatasetImportError(f"mapping.model_params.{m.model}: {exc}") from None
    chans = {"inputs": model.input_names(), "outputs": model.output_names(),
             "truth": model.state_names()}
    filled: dict[str, Any] = {}
    for role in ("inputs", "outputs"):
        if not getattr(m, role):
            filled[role] = [c for c in chans[role] if c in columns]
    if not m.truth:
        taken = {col for role in ("inputs", "outputs")
                 for _, col in m.model_copy(update=filled).pairs(role)}
        filled["truth"] = [c for c in chans["truth"] if c in columns and c not in taken]
    if filled:
        m = m.model_copy(update=filled)
    for role in ("inputs", "outputs"):
        have = [c for c, _ in m.pairs(role)]
        missing = [c for c in chans[role] if c not in have]
        if missing:
            cols = ", ".join(sorted(map(str, columns))[:20])
            raise DatasetImportError(
                f"mapping.{role}: model {m.model!r} needs {_ROLES[role]} {missing[0]!r}, "
                f"which the mapping does not name (mapped: {have}; file columns: {cols})")
    allowed = set(model.state_names()) | set(model.derived_names)
    for chan, _ in m.pairs("truth"):
        if chan not in allowed:
            raise DatasetImportError(
                f"mapping.truth.{chan}: {chan!r} is not a state or derived variable of model "
                f"{m.model!r} (states: {model.state_names()})")
    _check_units(m, model)
    return m.model_copy(update={"units": _with_model_units(m, model)})


def _with_model_units(m: ColumnMapping, model: Any) -> dict[str, str]:
    """The mapping's units plus the model's declared unit of every mapped channel the mapping
    leaves without one, so an imported record shows and checks its units like a built-in."""
    declared = {"inputs": {v.name: v.unit for v in model.inputs},
                "outputs": {v.name: v.unit for v in model.outputs},
                "truth": {v.name: v.unit for v in model.states}}
    units = dict(m.units)
    for role in ("inputs", "outputs", "truth"):
        for chan, _ in m.pairs(role):
            if not units.get(chan) and declared[role].get(chan):
                units[chan] = declared[role][chan]
    return units


def _check_units(m: ColumnMapping, model: Any) -> None:
    declared = {"inputs": {v.name: v.unit for v in model.inputs},
                "outputs": {v.name: v.unit for v in model.outputs},
                "truth": {v.name: v.unit for v in model.states}}
    what = {"inputs": "input", "outputs": "output", "truth": "state"}
    for role in ("inputs", "outputs", "truth"):
        for chan, _ in m.pairs(role):
            given = _normalise_unit(m.units.get(chan))
            model_unit = _normalise_unit(declared[role].get(chan))
            if given and model_unit and given != model_unit:
                raise DatasetImportError(
                    f"mapping.units.{chan}: {_ROLES[role]} {chan!r} is in {m.units[chan]!r}, "
                    f"model {m.model!r} declares {what[role]} {chan!r} in "
                    f"{declared[role][chan]!r}")
