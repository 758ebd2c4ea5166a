"""The one place where a dataset's columns meet a model's order: channels are matched by name.

A dataset stores its inputs, outputs and truth in whatever order it was recorded or imported;
estimators, metrics and exports need them in the model's ``inputs``/``outputs``/``states``
order. :func:`bind` gathers them by name and checks units where both sides declare one;
nothing else indexes ``dataset.U/Z/X`` by position.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

#: spellings of "dimensionless" that loaders and users write; all mean the same unit
_DIMENSIONLESS = {"1", "-"}

#: (dataset field, model attribute, what one channel is called in messages)
_KINDS = {"inputs": ("input_names", "input"), "outputs": ("output_names", "output"),
          "states": ("state_names", "state")}


class MissingTruthError(ValueError):
    """The dataset has no (finite) truth for a variable a caller asked about."""


@dataclass(frozen=True)
class Binding:
    """A dataset's columns in model order. ``X`` is None when the dataset has truth for none
    of the model's states; otherwise states without truth are NaN columns."""

    U: np.ndarray  # T×nu, model input order
    Z: np.ndarray  # T×nz, model output order
    X: np.ndarray | None  # T×nx, model state order
    truth_states: tuple[str, ...]  # states with a truth column, in model order


@lru_cache(maxsize=1024)
def normalise_unit(unit: str | None) -> str:
    """Whitespace collapsed; the dimensionless spellings ``1`` and ``-`` become ``1``;
    "" means undeclared. (Cached: the quick run binds on every slider move.)"""
    u = " ".join((unit or "").split())
    return "1" if u in _DIMENSIONLESS else u


def _check_units(model: Any, dataset: Any, kind: str, names: Sequence[str]) -> None:
    units = getattr(dataset, "units", None)
    if not units:
        return
    declared = {v.name: v.unit for v in getattr(model, kind, ())}
    for n in names:
        mu, du = normalise_unit(declared.get(n)), normalise_unit(units.get(n))
        if mu and du and mu != du:
            raise ValueError(f"dataset.units: {_KINDS[kind][1]} {n!r} is in {units.get(n)!r} "
                             f"in dataset {dataset.name!r}, model {model.name!r} declares "
                             f"{declared.get(n)!r}")


def _gather(data: np.ndarray, have: list[str], names: Sequence[str]) -> np.ndarray:
    """Columns ``names`` of ``data`` (stored as ``have``); the data itself when already in
    that order (no copy on the compiled filters' per-call path)."""
    A = np.asarray(data, dtype=float)
    if list(names) == have:
        return A
    return np.ascontiguousarray(A[:, [have.index(n) for n in names]])


def select(model: Any, dataset: Any, kind: str, names: Sequence[str]) -> np.ndarray:
    """Columns of ``kind`` (``inputs`` or ``outputs``) named ``names`` (channels of the
    model), in that order; a missing channel or a unit mismatch raises ``ValueError``
    naming the field and the channel. For code that needs a subset (regressors)."""
    field, what = _KINDS[kind]
    have = list(getattr(dataset, field))
    missing = [n for n in names if n not in have]
    if missing:
        plural = "s" if len(missing) > 1 else ""
        raise ValueError(f"dataset.{field}: model {model.name!r} needs {what}{plural} "
                         f"{', '.join(repr(n) for n in missing)}, dataset {dataset.name!r} "
                         f"has {have}")
    _check_units(model, dataset, kind, names)
    return _gather(dataset.U if kind == "inputs" else dataset.Z, have, names)


def bind(model: Any, dataset: Any) -> Binding:
    """The dataset's inputs, outputs and truth in the model's order, selected by name."""
    U = select(model, dataset, "inputs", model.input_names())
    Z = select(model, dataset, "outputs", model.output_names())
    X: np.ndarray | None = None
    states = model.state_names()
    have = list(getattr(dataset, "state_names", None) or [])
    present = tuple(n for n in states if n in have)
    if getattr(dataset, "X", None) is not None and present:
        _check_units(model, dataset, "states", present)
        if len(present) == len(states):
            X = _gather(dataset.X, have, states)
        else:
            # partial truth (a NASA extract has only the Coulomb-counting SOC)
            X = np.full((len(dataset.t), len(states)), np.nan)
            src = np.asarray(dataset.X, dtype=float)
            for i, n in enumerate(states):
                if n in have:
                    X[:, i] = src[:, have.index(n)]
    else:
        present = ()
    return Binding(U=U, Z=Z, X=X, truth_states=present)


def series(model: Any, name: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """A state, derived variable or (noise-free) output along a state trajectory ``X``
    (T×nx) with inputs ``U`` (T×nu), both in model order."""
    outs = model.output_names()
    if name in outs and name not in model.state_names():
        Zh = np.asarray(model.H.map(X.shape[0])(np.asarray(X, float).T,
                                                np.asarray(U, float).T)).T
        return Zh[:, outs.index(name)]  # type: ignore[no-any-return]
    return np.asarray(model.variable(name, X, U), dtype=float).reshape(-1)


def truth_series(model: Any, dataset: Any, name: str,
                 binding: Binding | None = None) -> np.ndarray:
    """The true series of a state, derived variable or output (outputs noise-free from the
    truth). Raises :class:`MissingTruthError` naming the variable when the dataset has no truth
    for it (or for a state it depends on), ``KeyError`` for a name the model lacks."""
    b = binding if binding is not None else bind(model, dataset)
    states = model.state_names()
    if name in states:
        if name not in b.truth_states:
            raise MissingTruthError(f"no truth for state {name!r} in dataset {dataset.name!r}")
    elif name not in model.derived_names and name not in model.output_names():
        raise KeyError(f"variable: model {model.name!r} has no state, derived variable or "
                       f"output {name!r}")
    if b.X is None:
        raise MissingTruthError(f"no truth for {name!r} in dataset {dataset.name!r} (it has no "
                           f"truth for any state of model {model.name!r})")
    xt = series(model, name, b.X, b.U)
    bad = int(np.count_nonzero(~np.isfinite(xt)))
    if bad:
        lacking = [n for n in states if n not in b.truth_states]
        why = (f"needs states {lacking} without truth" if lacking and bad == xt.size
               else f"{bad} of {xt.size} samples are not finite")
        raise MissingTruthError(f"no truth for {name!r} in dataset {dataset.name!r}: {why}")
    return xt


def in_model_order(model: Any, dataset: Any) -> Any:
    """The dataset with the model's inputs and outputs first, in model order (its other
    channels after them), so code that pairs ``output_names[j]`` with an estimator's j-th
    residual column labels it right. The dataset itself when already so ordered."""
    import dataclasses

    b = bind(model, dataset)
    ins, outs = model.input_names(), model.output_names()
    if list(dataset.input_names[:len(ins)]) == ins and \
            list(dataset.output_names[:len(outs)]) == outs:
        return dataset
    extra_in = [n for n in dataset.input_names if n not in ins]
    extra_out = [n for n in dataset.output_names if n not in outs]
    U = np.hstack([b.U, _gather(dataset.U, list(dataset.input_names), extra_in)])
    Z = np.hstack([b.Z, _gather(dataset.Z, list(dataset.output_names), extra_out)])
    return dataclasses.replace(dataset, U=U, Z=Z, input_names=ins + extra_in,
                               output_names=outs + extra_out)
