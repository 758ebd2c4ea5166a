"""What an estimator can do, declared once by its module as ``CAPABILITIES`` (a module with
several estimators, ``least_squares``, declares ``CAPABILITIES = {name: Capabilities}``).

Consumers read the declaration, never a list of names: the quick run (``quick``), live
streaming (``streams``), the job manager's resource limits (``bounded_fields``), the export
rule (``export_targets`` + ``export_check``), ``run(seed=)`` (``uses_seed``), which estimators a
model is offered (``requires`` vs :func:`model_features`) and ``GET /api/estimators``
(:meth:`Capabilities.to_dict`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

#: model features an estimator may require, each a test on the model class
FEATURES: dict[str, Callable[[type], bool]] = {
    # LS/RLS identify parameters from a linear regression the model builds
    "regressor": lambda cls: callable(getattr(cls, "regressor", None))
                 and getattr(cls, "parameter_names", None) is not None,
}


@dataclass(frozen=True)
class Capabilities:
    #: fast enough to answer synchronously (the quick runs behind the Tune page's sliders)
    quick: bool = False
    #: rough wall time per sample [s] (a number, or ``f(model, config)``) for planning; None
    #: when unknown
    cost_per_sample_s: float | Callable[[Any, Any], float] | None = None
    #: a job run reports live (one slow solve per sample); a callable decides per config
    streams_live: bool | Callable[[Mapping[str, Any]], bool] = False
    #: export targets (``export.source.TARGETS`` keys) with a path for this estimator
    export_targets: tuple[str, ...] = ()
    #: ``f(config, target)`` raising ``ValueError("<field>: reason")`` when this config cannot
    #: be exported although the estimator can (e.g. MHE only with ``solver: gn``)
    export_check: Callable[[Mapping[str, Any], str], None] | None = None
    #: ``run(..., seed=)`` is passed the run's seed (random estimators, e.g. particle filters)
    uses_seed: bool = False
    #: model features needed (keys of :data:`FEATURES`)
    requires: tuple[str, ...] = ()
    #: config field -> server setting bounding it (``execution.manager`` limits), e.g.
    #: ``{"N": "max_horizon"}``
    bounded_fields: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = [r for r in self.requires if r not in FEATURES]
        if unknown:
            raise ValueError(f"requires: unknown model feature(s) {unknown}; known: "
                             f"{sorted(FEATURES)}")

    def streams(self, config: Mapping[str, Any]) -> bool:
        s = self.streams_live
        return bool(s(config) if callable(s) else s)

    def cost(self, model: Any, config: Any) -> float | None:
        c = self.cost_per_sample_s
        return float(c(model, config)) if callable(c) else c

    def supports(self, model: Any) -> bool:
        """The model (instance or class) has every feature this estimator requires."""
        cls = model if isinstance(model, type) else type(model)
        return all(FEATURES[r](cls) for r in self.requires)

    def to_dict(self) -> dict[str, Any]:
        """JSON for the API: the static parts (callables are reported as config-dependent)."""
        return {"quick": self.quick,
                "cost_per_sample_s": None if callable(self.cost_per_sample_s)
                else self.cost_per_sample_s,
                "streams_live": self.streams({}),  # with the default config
                "export_targets": list(self.export_targets),
                "uses_seed": self.uses_seed, "requires": list(self.requires),
                "bounded_fields": dict(self.bounded_fields)}


#: an estimator module that declares nothing: slow, not streamed, not exported, no seed
DEFAULT = Capabilities()


def model_features(model: Any) -> list[str]:
    """The :data:`FEATURES` a model (instance or class) has."""
    cls = model if isinstance(model, type) else type(model)
    return [name for name, test in FEATURES.items() if test(cls)]
