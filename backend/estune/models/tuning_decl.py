"""What a model declares for automatic tuning (``Model.tuning``).

The generic objectives (ARMSE against truth, output residuals, NIS, whiteness, smoothness)
work on any model. A model adds ``variables`` (what ARMSE scores by default: the quantities
the model is for) and the model-specific objectives it supports with the channels each uses.
``estune.tuning.objectives`` reads this declaration, never signal names.
"""

from __future__ import annotations

from typing import Any
from weakref import WeakKeyDictionary

from pydantic import BaseModel, ConfigDict, Field

_NAME = r"^[A-Za-z][A-Za-z0-9_]*$"


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CoulombSOC(_Frozen):
    """Objective ``coulomb_soc``: the estimated state of charge against Coulomb counting of
    the current, SOC[k] = SOC[0] − η Ts / (3600 C) Σ_{j<k} i[j]."""

    state: str = Field(pattern=_NAME, description="state of charge state (fraction, 0..1)")
    current: str = Field(pattern=_NAME, description="input: cell current [A], discharge > 0")
    capacity: str = Field(pattern=_NAME, description="parameter: charge capacity [Ah]")
    efficiency: str | None = Field(default=None, pattern=_NAME, description=(
        "parameter: coulombic efficiency [-]; none = 1"))


class TuningDecl(_Frozen):
    """A model's tuning declaration; the default (nothing declared) offers the generic
    objectives with ARMSE over every state."""

    variables: tuple[str, ...] = Field(default=(), max_length=200, description=(
        "states, derived names or outputs ARMSE scores by default; empty = every state"))
    coulomb_soc: CoulombSOC | None = Field(default=None, description=(
        "the Coulomb-counting SOC objective and its channels"))

    def objectives(self) -> dict[str, BaseModel]:
        """Model-specific objective kind -> its channel declaration."""
        return {k: getattr(self, k) for k in ("coulomb_soc",) if getattr(self, k) is not None}

    def problems(self, *, states: list[str], inputs: list[str], outputs: list[str],
                 params: list[str], derived: Any = ()) -> list[tuple[str, str]]:
        """(field, message) for each declared name the model lacks; ``derived`` may be a
        callable giving the derived names (built only when a variable needs it)."""
        out: list[tuple[str, str]] = []
        for i, v in enumerate(self.variables):
            if v in states or v in outputs:
                continue
            if callable(derived):
                derived = derived()
            if v not in derived:
                out.append((f"tuning.variables.{i}", f"{v!r} is not a state, output or "
                            "derived name"))
        c = self.coulomb_soc
        if c is not None:
            for key, name, pool, what in (("state", c.state, states, "state"),
                                          ("current", c.current, inputs, "input"),
                                          ("capacity", c.capacity, params, "parameter"),
                                          ("efficiency", c.efficiency, params, "parameter")):
                if name is not None and name not in pool:
                    out.append((f"tuning.coulomb_soc.{key}", f"{name!r} is not one of "
                                f"the model's {what}s {pool}"))
        return out


#: the registry checks a class on every lookup; a derived name costs building the model
_CHECKED: WeakKeyDictionary[type, list[tuple[str, str]]] = WeakKeyDictionary()


def class_problems(cls: Any) -> list[tuple[str, str]]:
    """:meth:`TuningDecl.problems` of a Model subclass's ``tuning``."""
    if cls not in _CHECKED:
        decl: TuningDecl = cls.tuning
        _CHECKED[cls] = decl.problems(
            states=cls.state_names(), inputs=cls.input_names(), outputs=cls.output_names(),
            params=list(cls.Params.model_fields), derived=lambda: cls().derived_names)
    return _CHECKED[cls]
