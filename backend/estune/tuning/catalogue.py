"""The objective kinds and which a model is offered, read from the model's declaration.

Generic kinds work on any model; a model-specific kind (``coulomb_soc``) only on a model whose
``Model.tuning`` declares it with its channels (``models/tuning_decl.py``). The default ARMSE
variables are the model's declared ``tuning.variables`` (else every state), kept to those a
dataset has truth for. ``GET /api/models`` answers :func:`objectives_for`; the Tune page
offers exactly that list.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

ObjectiveName = Literal["armse", "residual_rmse", "nis", "whiteness", "smoothness",
                        "coulomb_soc"]


@dataclass(frozen=True)
class Kind:
    title: str
    #: needs ground truth in the dataset
    truth: bool
    #: what the value is (an axis label): relative ones are ratios to the base config's
    score: str
    #: only on models whose ``tuning`` declares it
    declared: bool = False


KINDS: dict[str, Kind] = {
    "armse": Kind("ARMSE against the truth", True, "ARMSE ÷ start's [–]"),
    "residual_rmse": Kind("output residual RMSE", False, "residual RMSE ÷ start's [–]"),
    "nis": Kind("NIS consistency (χ² band)", False, "|in χ² band − 95 %| [–]"),
    "whiteness": Kind("innovation whiteness", False, "1 − white lags [–]"),
    "smoothness": Kind("smooth parameter estimates", False, "parameter jitter ÷ start's [–]"),
    "coulomb_soc": Kind("SOC against Coulomb counting", False, "SOC error ÷ start's [–]",
                        declared=True),
}
if set(KINDS) != set(get_args(ObjectiveName)):  # one list of kinds, two spellings
    raise RuntimeError("tuning.catalogue: KINDS and ObjectiveName disagree")


def supported_kinds(model: Any) -> list[str]:
    """The objective kinds ``model`` (instance or class) can be tuned with."""
    declared = model.tuning.objectives()
    return [k for k, info in KINDS.items() if not info.declared or k in declared]


def check_kind(model: Any, kind: str) -> None:
    """ValueError naming ``objective.kind`` when ``model`` does not support ``kind``."""
    kinds = supported_kinds(model)
    if kind not in kinds:
        raise ValueError(f"objective.kind: {kind!r} is not offered for model {model.name!r} "
                         f"(its tuning declaration has no {kind}); supported: {kinds}")


def declaration(model: Any, kind: str) -> Any:
    """The channels ``model`` declares for ``kind`` (ValueError naming the field if none)."""
    check_kind(model, kind)
    return model.tuning.objectives()[kind]


def default_variables(model: Any, truth_states: Any = None) -> list[str]:
    """What ARMSE scores when the objective names nothing: the declared ``tuning.variables``
    (else every state); with ``truth_states`` only those with truth (an output or derived
    name needs truth of every state)."""
    states = list(model.state_names())
    names = list(model.tuning.variables) or states
    if truth_states is None:
        return names
    truth = set(truth_states)
    full = truth >= set(states)
    keep = [n for n in names if n in truth or (full and n not in states)]
    return keep or [n for n in states if n in truth]


def objectives_for(model: Any) -> list[dict[str, Any]]:
    """JSON of each objective kind offered for ``model``: ``kind``, ``title``, ``truth``,
    ``score`` and ``channels`` (a declared kind's channel names, else empty)."""
    out = []
    declared = model.tuning.objectives()
    for kind in supported_kinds(model):
        info = KINDS[kind]
        decl = declared.get(kind)
        out.append({"kind": kind, "title": info.title, "truth": info.truth,
                    "score": info.score,
                    "channels": decl.model_dump(exclude_none=True) if decl else {}})
    return out
