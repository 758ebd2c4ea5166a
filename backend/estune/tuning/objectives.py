"""Objectives of a tuning study: how good is one estimator config on a set of realisations.

With truth (simulated data) the score is the ARMSE of the chosen variables: by default
the conventional one (sqrt of the mean e² over the realisations and the last S + 1 samples),
or with ``armse_definition: thesis`` the thesis's Monte Carlo ARMSE (eq. 4-47: RMSE(t) over
the realisations, its mean over the last S + 1 samples). A study keeps the definition it was
created with (study.py), so a resumed study never mixes the two scales. Several
variables with different units are combined as the geometric mean of their ARMSE relative to
a reference config's (1.0 = as good as the reference, 0.5 = half the error), so no unit wins
by size. Without truth: the output-residual RMSE (relative in the same way), NIS consistency
(distance of the fraction of NIS samples inside the 95 % chi-square band from 0.95),
innovation whiteness (1 − fraction of autocorrelation lags inside the white band),
smoothness of parameter estimates (mean squared first difference of each chosen estimated
variable over its nominal value, relative to the reference config's) or, for models that
declare it (``Model.tuning.coulomb_soc``: a battery's SOC state, current input and capacity
parameter), the RMSE of the estimated SOC against Coulomb counting of the dataset's current
from a known initial SOC (relative like ARMSE). Which kinds a model is offered and the
default ARMSE variables come from its declaration (``catalogue.py``). ``smoothness_weight``
w adds the smoothness of ``smooth_variables`` to any relative objective: value ·
smoothness^w (both ratios to the reference), so a fit that buys accuracy with jittery
parameters pays for it.

The Coulomb reference is what real cells have for truth (the NASA extracts' SOC column is a
Coulomb count too). It rewards following the current exactly: started from the true SOC, a
filter that never lets the voltage move SOC scores best, so it is for estimators that start
from an uncertain SOC, with ``soc0`` known from a full charge or a long rest.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from estune.analysis import metrics as M  # noqa: N812
from estune.analysis import scoring

from .catalogue import ObjectiveName, declaration, default_variables


class ObjectiveSpec(BaseModel):
    #: strict: ``soc0: false`` or ``armse_last: true`` is an error, not 0.0 / 1
    model_config = ConfigDict(extra="forbid", strict=True)
    kind: ObjectiveName = "armse"
    #: variables scored by ``armse`` (states, derived names or outputs); empty = the model's
    #: declared ``tuning.variables`` with truth (``catalogue.default_variables``)
    variables: list[str] = Field(default_factory=list)
    #: ARMSE over the last S + 1 samples
    armse_last: int = Field(default=100, ge=0)
    #: ``conventional``: sqrt(mean e²) over the realisations and the last S + 1 samples;
    #: ``thesis``: eq. 4-47, the mean of RMSE(t) over them (the scale of studies made before)
    armse_definition: Literal["conventional", "thesis"] = "conventional"
    #: add time per sample [s] as a second objective (a Pareto front)
    time_per_sample: bool = False
    #: smoothness: the estimated variables whose jitter is scored (default: ``variables``,
    #: else the model's parameter states, those with zero dynamics)
    smooth_variables: list[str] = Field(default_factory=list)
    #: exponent of the smoothness ratio multiplied into a relative objective (0 = off)
    smoothness_weight: float = Field(default=0.0, ge=0.0)
    #: coulomb_soc: the known initial SOC; None = the dataset's truth of the declared SOC
    #: state at its first sample
    soc0: float | None = Field(default=None, ge=0.0, le=1.0)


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


def _paired(problem: Problem, ds: Any, trace: Any, var: str) -> tuple[np.ndarray, np.ndarray]:
    """(truth, estimate) of ``var`` (``analysis.scoring.paired``, as the run records)."""
    from estune.data.binding import MissingTruthError

    try:
        return scoring.paired(problem.model, ds, trace, var)
    except MissingTruthError as exc:
        raise ValueError(f"objective.kind: 'armse' needs datasets with ground truth ({exc}); use "
                         "residual_rmse, nis or whiteness on real data") from None


def raw_scores(problem: Problem, spec: ObjectiveSpec, traces: list[Any],
               idx: list[int]) -> dict[str, float]:
    """Per-variable (armse, smoothness, coulomb_soc) or per-output (residual_rmse) errors, or a
    single 'score' (nis, whiteness); with ``smoothness_weight``, also ``smooth:<var>``."""
    out = _raw_scores(problem, spec, traces, idx)
    if spec.smoothness_weight > 0 and spec.kind not in ("smoothness", "nis", "whiteness"):
        for k, v in smoothness(problem, _smooth_names(problem, spec), traces,
                                 idx).items():
            out[f"smooth:{k}"] = v
    return out


def _raw_scores(problem: Problem, spec: ObjectiveSpec, traces: list[Any],
                idx: list[int]) -> dict[str, float]:
    if spec.kind == "armse":
        names = spec.variables or _default_variables(problem)
        out = {}
        for var in names:
            errs = []
            for tr, i in zip(traces, idx, strict=True):
                xt, xe = _paired(problem, problem.datasets[i], tr, var)
                errs.append(xe - xt)
            E = np.stack(errs)
            out[var] = _armse(E, spec) if np.all(np.isfinite(E)) else math.nan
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
    if spec.kind == "smoothness":
        return smoothness(problem, _smooth_names(problem, spec), traces, idx)
    if spec.kind == "coulomb_soc":
        soc = declaration(problem.model, "coulomb_soc").state
        return {soc: coulomb_soc_rmse(problem, spec, traces, idx)}
    w = [float(np.nanmean(M.whiteness(np.asarray(tr.innovations)))) for tr in traces]
    return {"score": 1.0 - float(np.mean(w)), "whiteness": float(np.mean(w))}


def _default_variables(problem: Problem) -> list[str]:
    if "default_variables" not in problem.cache:
        from estune.data.binding import bind

        truth = bind(problem.model, problem.datasets[0]).truth_states if problem.datasets \
            else None
        problem.cache["default_variables"] = default_variables(problem.model, truth)
    return list(problem.cache["default_variables"])


def _armse(E: np.ndarray, spec: ObjectiveSpec) -> float:
    """ARMSE over the realisations ``E`` (R, T) in the study's definition."""
    if spec.armse_definition == "thesis":
        return M.armse_thesis(M.rmse_t(E), spec.armse_last)
    return M.armse(E, spec.armse_last)


def _smooth_names(problem: Problem, spec: ObjectiveSpec) -> list[str]:
    names = spec.smooth_variables or (spec.variables if spec.kind == "smoothness" else [])
    if not names:
        names = parameter_states(problem.model)
    if not names:
        raise ValueError("objective.smooth_variables: the model has no parameter states; "
                         "name the estimated variables to score")
    return list(names)


def parameter_states(model: Any) -> list[str]:
    """States with zero dynamics (augmented parameters such as R_s, μp): x+ = x."""
    x = np.asarray(model.x_nominal, dtype=float)
    moved = np.zeros(model.nx, dtype=bool)
    for u in (np.ones(model.nu), -0.5 * np.ones(model.nu)):  # any input moves a real state
        xn = np.asarray(model.F(x, u), dtype=float).ravel()
        moved |= np.abs(xn - x) > 1e-12 * np.maximum(1.0, np.abs(x))
    return [n for n, m in zip(model.state_names(), moved, strict=True) if not m]


def smoothness(problem: Problem, names: list[str], traces: list[Any],
               idx: list[int]) -> dict[str, float]:
    """Mean squared first difference of each estimated variable, over its squared nominal
    value (dimensionless; a constant estimate scores 0), averaged over the realisations."""
    model = problem.model
    states = model.state_names()
    nominal = np.asarray(model.x_nominal, dtype=float)
    out: dict[str, float] = {}
    for var in names:
        scale = abs(float(nominal[states.index(var)])) if var in states else 0.0
        vals = []
        for tr, i in zip(traces, idx, strict=True):
            x = scoring.estimate_series(model, problem.datasets[i], tr, var)
            d = np.diff(x)
            ref = scale if scale > 0 else float(np.sqrt(np.nanmean(x ** 2))) or 1.0
            vals.append(float(np.mean((d / ref) ** 2)) if np.all(np.isfinite(d)) else math.nan)
        out[var] = float(np.mean(vals))
    return out


def coulomb_reference(model: Any, dataset: Any, soc0: float) -> np.ndarray:
    """SOC by Coulomb counting of the dataset's current from ``soc0`` with the channels the
    model declares (``tuning.coulomb_soc``: current input i, capacity C [Ah], efficiency η,
    a dataset's fitted capacity being in the model's params):
    SOC[k] = soc0 − η Ts / (3600 C) Σ_{j<k} i[j], the battery model's own SOC update and
    the estimators' time convention (u[k−1] moves the state from k−1 to k)."""
    from estune.data.binding import bind

    decl = declaration(model, "coulomb_soc")
    i = bind(model, dataset).U[:, model.input_names().index(decl.current)]  # model order
    dt = float(dataset.t[1] - dataset.t[0]) if dataset.T > 1 else 0.0
    eta = float(getattr(model.p, decl.efficiency)) if decl.efficiency else 1.0
    charge = np.concatenate([[0.0], np.cumsum(i[:-1])]) * dt / 3600.0
    return np.asarray(soc0 - eta * charge / float(getattr(model.p, decl.capacity)))


def coulomb_soc_rmse(problem: Problem, spec: ObjectiveSpec, traces: list[Any],
                     idx: list[int]) -> float:
    """RMSE of the estimated SOC against :func:`coulomb_reference` over every sample of the
    realisations ``idx``."""
    model = problem.model
    soc = declaration(model, "coulomb_soc").state
    errs = []
    for tr, i in zip(traces, idx, strict=True):
        ds = problem.datasets[i]
        soc0 = spec.soc0
        if soc0 is None:
            from estune.data.binding import bind

            b = bind(model, ds)
            if soc not in b.truth_states:
                raise ValueError(f"objective.soc0: the dataset has no {soc} truth to start "
                                 "the Coulomb count from; give the initial SOC")
            soc0 = float(b.X[0, model.state_index(soc)])  # type: ignore[index]
        ref = coulomb_reference(model, ds, soc0)
        est = np.asarray(tr.x_hat, dtype=float)[:, model.state_index(soc)]
        errs.append(est - ref)
    E = np.concatenate(errs)
    return float(np.sqrt(np.mean(E ** 2))) if np.all(np.isfinite(E)) else math.nan


def combine(spec: ObjectiveSpec, raw: dict[str, float],
            reference: dict[str, float] | None) -> float:
    """One number to minimise from :func:`raw_scores`: nis/whiteness scores as they are;
    the others as the geometric mean of ratios to the reference's, times the smoothness
    ratio to the power ``smoothness_weight``."""
    if spec.kind in ("nis", "whiteness"):
        return raw["score"]
    main = {k: v for k, v in raw.items() if not k.startswith("smooth:")}
    value = _geo_ratio(main, reference)
    smooth = {k: v for k, v in raw.items() if k.startswith("smooth:")}
    if smooth and spec.smoothness_weight > 0:
        value *= _geo_ratio(smooth, reference) ** spec.smoothness_weight
    return value


def _geo_ratio(raw: dict[str, float], reference: dict[str, float] | None) -> float:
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
