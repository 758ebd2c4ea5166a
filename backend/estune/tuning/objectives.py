"""Objectives of a tuning study: how good is one estimator config on a set of realisations.

With truth (simulated data) the score is the Monte Carlo ARMSE (thesis eq. 4-47: RMSE(t)
over the realisations, mean over the last S + 1 samples) of the chosen variables. Several
variables with different units are combined as the geometric mean of their ARMSE relative to
a reference config's (1.0 = as good as the reference, 0.5 = half the error), so no unit wins
by size. Without truth: the output-residual RMSE (relative in the same way), NIS consistency
(distance of the fraction of NIS samples inside the 95 % chi-square band from 0.95) or
innovation whiteness (1 − fraction of autocorrelation lags inside the white band).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from estune.analysis import metrics as M  # noqa: N812

ObjectiveName = Literal["armse", "residual_rmse", "nis", "whiteness"]


class ObjectiveSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: ObjectiveName = "armse"
    #: variables scored by ``armse`` (states, derived names or outputs); empty = all states
    variables: list[str] = Field(default_factory=list)
    #: ARMSE over the last S + 1 samples
    armse_last: int = Field(default=100, ge=0)
    #: add time per sample [s] as a second objective (a Pareto front)
    time_per_sample: bool = False


@dataclass
class Problem:
    """The fixed part of a study: model, realisations and their initial estimates."""

    model: Any
    datasets: list[Any]
    x0s: list[np.ndarray | None]
    estimator: str
    cache: dict[str, Any] = field(default_factory=dict)


@dataclass
class Evaluation:
    """Scores of one config: the objective value(s) and the raw per-variable numbers."""

    value: float
    time_per_sample_s: float
    details: dict[str, Any]

    @property
    def finite(self) -> bool:
        return math.isfinite(self.value)


def run_traces(problem: Problem, config: dict[str, Any], idx: list[int]) -> tuple[list[Any],
                                                                                    float]:
    """Run ``config`` over the realisations ``idx`` in one batched call; returns the traces
    and the wall time per sample (compiled filters: CasADi map over realisations)."""
    from estune import estimators

    cfg = estimators.parse_config({**config, "estimator": problem.estimator})
    t0 = time.perf_counter()
    traces = estimators.run_batch(problem.model, [problem.datasets[i] for i in idx], cfg,
                                  [problem.x0s[i] for i in idx])
    wall = time.perf_counter() - t0
    samples = sum(tr.T for tr in traces)
    tps = [tr.time_per_sample_s for tr in traces if math.isfinite(tr.time_per_sample_s)]
    return traces, (float(np.mean(tps)) if tps else wall / max(samples, 1))


def _truth(problem: Problem, ds: Any) -> np.ndarray:
    from estune.experiments.runner import _truth_states

    X = _truth_states(problem.model, ds)
    if X is None:
        raise ValueError("objective.kind: 'armse' needs datasets with ground truth; use "
                         "residual_rmse, nis or whiteness on real data")
    return X


def _series(problem: Problem, name: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    from estune.experiments.runner import _series as series

    return series(problem.model, name, X, U)


def raw_scores(problem: Problem, spec: ObjectiveSpec, traces: list[Any],
               idx: list[int]) -> dict[str, float]:
    """Per-variable (armse) or per-output (residual_rmse) errors, or a single 'score'."""
    if spec.kind == "armse":
        names = spec.variables or problem.model.state_names()
        out = {}
        for var in names:
            errs = []
            for tr, i in zip(traces, idx, strict=True):
                ds = problem.datasets[i]
                xt = _series(problem, var, _truth(problem, ds), ds.U)
                xe = _series(problem, var, np.asarray(tr.x_hat, dtype=float), ds.U)
                errs.append(xe - xt)
            E = np.stack(errs)
            out[var] = M.armse(M.rmse_t(E), spec.armse_last) if np.all(np.isfinite(E)) \
                else math.nan
        return out
    if spec.kind == "residual_rmse":
        R = np.concatenate([np.asarray(tr.residuals) for tr in traces])
        return dict(zip(problem.model.output_names(), map(float, M.residual_rmse(R)),
                        strict=True))
    if spec.kind == "nis":
        nis = np.concatenate([np.asarray(tr.nis, dtype=float) for tr in traces])
        s = M.nis_stats(nis, dof=problem.model.nz)
        return {"score": abs(s.fraction_in_band - 0.95), "nis_mean": s.mean,
                "nis_in_band": s.fraction_in_band}
    w = [float(np.nanmean(M.whiteness(np.asarray(tr.innovations)))) for tr in traces]
    return {"score": 1.0 - float(np.mean(w)), "whiteness": float(np.mean(w))}


def combine(spec: ObjectiveSpec, raw: dict[str, float],
            reference: dict[str, float] | None) -> float:
    """One number to minimise from :func:`raw_scores`."""
    if spec.kind in ("nis", "whiteness"):
        return raw["score"]
    vals = []
    for k, v in raw.items():
        ref = (reference or {}).get(k)
        if not math.isfinite(v) or v < 0:
            return math.nan
        scale = ref if ref is not None and math.isfinite(ref) and ref > 0 else 1.0
        vals.append(math.log(max(v / scale, 1e-300)))
    return math.exp(float(np.mean(vals))) if vals else math.nan


def evaluate(problem: Problem, spec: ObjectiveSpec, config: dict[str, Any],
             reference: dict[str, float] | None = None,
             idx: list[int] | None = None) -> Evaluation:
    """Score ``config`` on the realisations ``idx`` (default all). Numerical failures give a
    NaN value (the trial is recorded as failed), never an exception."""
    idx = list(range(len(problem.datasets))) if idx is None else idx
    try:
        traces, tps = run_traces(problem, config, idx)
        raw = raw_scores(problem, spec, traces, idx)
    except Exception as exc:  # numerical trouble in one trial must not stop the study
        return Evaluation(math.nan, math.nan, {"error": f"{type(exc).__name__}: {exc}"})
    failed = int(sum(tr.failed_samples for tr in traces))
    return Evaluation(combine(spec, raw, reference), tps, {"raw": raw,
                                                           "failed_samples": failed})
