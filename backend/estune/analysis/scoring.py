"""Scoring an estimate against the truth: the one place a trace meets its dataset's truth.

:func:`score` gives the per-run metrics of the job records (``experiments/runner.py``) and the
quick run (``api/quickrun.py``); :func:`paired` and :func:`estimate_series` give tuning's
objectives (``tuning/objectives.py``) the same truth and estimate series. Variables are states,
``model.derived`` names or outputs (compared noise-free); channels are met by name through the
binding. Metric names as in ARCHITECTURE "Metrics names": ``rmse``/``armse`` conventional
(sqrt of the mean e²), ``rmse_thesis``/``armse_thesis`` the thesis's (for one realisation the
mean of |e|), ``r2`` floored at 0 as the thesis reports it and ``r2_raw``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import metrics as M  # noqa: N812

#: per-variable error metrics, in the order of the run records
ERROR_METRICS = ("rmse", "armse", "rmse_thesis", "armse_thesis", "r2", "r2_raw")


def estimate_series(model: Any, dataset: Any, trace: Any, name: str,
                    binding: Any = None) -> np.ndarray:
    """``name`` along the trace's estimate, with the dataset's inputs bound by name."""
    from estune.data.binding import bind, series

    b = binding if binding is not None else bind(model, dataset)
    return series(model, name, np.asarray(trace.x_hat, dtype=float), b.U)


def paired(model: Any, dataset: Any, trace: Any, name: str,
           binding: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """(truth, estimate) of ``name``; raises ``MissingTruthError`` naming the variable when the
    dataset has no truth for it."""
    from estune.data.binding import bind, truth_series

    b = binding if binding is not None else bind(model, dataset)
    return truth_series(model, dataset, name, b), estimate_series(model, dataset, trace, name, b)


@dataclass
class Score:
    """What :func:`score` found: ``metrics`` (record keys to values) and the scored series."""

    metrics: dict[str, Any] = field(default_factory=dict)
    #: the asked-for variables that have truth, in the asked order
    variables: list[str] = field(default_factory=list)
    #: asked-for variables without truth, and why (reported, never silently dropped)
    missing: dict[str, str] = field(default_factory=dict)
    #: T × len(variables) columns, None without variables
    truth: np.ndarray | None = None
    estimate: np.ndarray | None = None
    std: np.ndarray | None = None


def score(model: Any, dataset: Any, trace: Any, variables: Iterable[str], armse_last: int, *,
          steps: Iterable[str] = (), post_step_s: float = 1.0,
          consistency: bool = False, linearisation: bool = False) -> Score:
    """Metrics of one trace: for each of ``variables`` with truth the :data:`ERROR_METRICS`,
    ``truth_std``, ``initial_abs_error``, the estimator's ``posterior_std`` and
    ``coverage_2sigma`` (where it gives σ) and, for ``steps``, :func:`step_metrics`; with
    ``consistency``, :func:`consistency_metrics` of the residuals and innovations."""
    from estune.data.binding import MissingTruthError, bind

    names = list(variables)
    out = Score()
    bound = bind(model, dataset)  # truth and inputs by channel name, in model order
    T = int(np.asarray(trace.x_hat).shape[0])
    truth_cols, est_cols, std_cols = [], [], []
    if names:
        per: dict[str, dict[str, float]] = {k: {} for k in ERROR_METRICS}
        for var in names:
            try:
                xt, xe = paired(model, dataset, trace, var, bound)
            except MissingTruthError as exc:
                out.missing[var] = str(exc)
                continue
            out.variables.append(var)
            e = xe - xt
            curve = np.abs(e)  # RMSE(t) of one realisation
            per["rmse"][var] = M.rmse(e)
            per["armse"][var] = M.armse(e, armse_last)
            per["rmse_thesis"][var] = M.rmse_time_mean(curve)
            per["armse_thesis"][var] = M.armse_thesis(curve, armse_last)
            raw, floored = M.r2(xt, xe)
            per["r2"][var], per["r2_raw"][var] = floored, raw
            truth_cols.append(xt)
            est_cols.append(xe)
            if trace.x_std is not None and var in model.state_names():
                std_cols.append(np.asarray(trace.x_std)[:, model.state_index(var)])
            else:
                std_cols.append(np.full(T, np.nan))
        out.metrics.update(per)
        covered = out.variables
        # the spread of the truth itself: what R² divides by (the thesis's RMSE/R² pairs imply
        # its truth's spread, std = RMSE/√(1 − R²); reports compare the two)
        out.metrics["truth_std"] = {v: float(np.nanstd(xt))
                                    for v, xt in zip(covered, truth_cols, strict=True)}
        # |error| of the first estimate: how far off a drawn x0 started
        out.metrics["initial_abs_error"] = {v: float(abs(xe[0] - xt[0])) for v, xt, xe in zip(
            covered, truth_cols, est_cols, strict=True)}
        stepped = [v for v in steps if v in covered]
        if stepped:
            t = np.asarray(dataset.t, dtype=float)
            got: dict[str, dict[str, float]] = {"step_lag_s": {}, "converge_90_s": {},
                                                "post_step_abs_e": {}}
            for var in stepped:
                j = covered.index(var)
                for k, v in step_metrics(t, truth_cols[j], est_cols[j], post_step_s).items():
                    got[k][var] = v
            out.metrics.update({k: v for k, v in got.items() if v})
        post, cover = _uncertainty(covered, truth_cols, est_cols, std_cols)
        if post:
            out.metrics["posterior_std"] = post
            out.metrics["coverage_2sigma"] = cover
    if consistency:
        out.metrics.update(consistency_metrics(model, trace))
    if linearisation and bound.X is not None and len(bound.truth_states) == model.nx:
        out.metrics.update(linearisation_error(model, bound.X, np.asarray(trace.x_hat, float),
                                               bound.U, armse_last))
    if truth_cols:
        out.truth = np.column_stack(truth_cols)
        out.estimate = np.column_stack(est_cols)
        out.std = np.column_stack(std_cols)
    return out


def _uncertainty(names: list[str], truth: list[np.ndarray], est: list[np.ndarray],
                 std: list[np.ndarray]) -> tuple[dict[str, float], dict[str, float]]:
    """The estimator's own uncertainty, where it gives one: median posterior std and the
    fraction of samples whose error lies inside ±2σ (claims a report makes are stored)."""
    cover: dict[str, float] = {}
    post: dict[str, float] = {}
    for var, xt, xe, sd in zip(names, truth, est, std, strict=True):
        ok = np.isfinite(sd) & np.isfinite(xe) & np.isfinite(xt)
        if ok.any():
            post[var] = float(np.median(sd[ok]))
            cover[var] = float(np.mean(np.abs(xe[ok] - xt[ok]) <= 2.0 * sd[ok]))
    return post, cover


def residual_rmse(model: Any, trace: Any) -> dict[str, float]:
    """RMSE of each output's residual (columns in the model's output order); {} without."""
    if trace.residuals is None:
        return {}
    return {n: float(v) for n, v in zip(model.output_names(),
                                        np.atleast_1d(M.residual_rmse(trace.residuals)),
                                        strict=False)}


def consistency_metrics(model: Any, trace: Any) -> dict[str, Any]:
    """``residual_rmse`` per output, ``nis_mean``/``nis_in_band`` (NIS against chi²(nz)) and
    ``whiteness`` per output, as far as the trace carries them."""
    out: dict[str, Any] = {}
    outs = model.output_names()
    if trace.residuals is not None:
        out["residual_rmse"] = residual_rmse(model, trace)
    if trace.nis is not None and np.any(np.isfinite(trace.nis)):
        s = M.nis_stats(trace.nis, dof=model.nz)
        out["nis_mean"] = s.mean
        out["nis_in_band"] = s.fraction_in_band
    if trace.innovations is not None:
        out["whiteness"] = dict(zip(outs, M.whiteness(trace.innovations), strict=False))
    return out


def step_metrics(t: np.ndarray, xt: np.ndarray, xe: np.ndarray,
                 post_s: float = 1.0) -> dict[str, float]:
    """Lag and settling of an estimate whose truth changes (issue 18 #3, Fig. 8.4): the
    largest interval where the truth moves (a step or a ramp) goes from ``old`` to ``new``;
    ``step_lag_s`` = first time the estimate passes old + 0.9 (new − old) after the change
    began, minus the time the truth did (nan if it never does); ``converge_90_s`` = first time
    |e| ≤ 0.1 |e(0)| before the change; ``post_step_abs_e`` = mean |e| over ``post_s`` after the
    truth reaches ``new``."""
    out: dict[str, float] = {}
    moving = np.flatnonzero(np.abs(np.diff(xt)) > 1e-12 * max(1.0, float(np.nanmax(np.abs(xt)))))
    e = np.abs(xe - xt)
    end_first = len(t) if moving.size == 0 else int(moving[0]) + 1
    ok = np.flatnonzero(e[:end_first] <= 0.1 * e[0]) if e[0] > 0 else np.array([0])
    out["converge_90_s"] = float(t[ok[0]] - t[0]) if ok.size else math.nan
    if moving.size == 0:
        return out
    # contiguous runs of moving samples (gaps of up to 2 samples join), the largest change wins
    splits = np.flatnonzero(np.diff(moving) > 2) + 1
    best = max(np.split(moving, splits), key=lambda g: abs(xt[g[-1] + 1] - xt[g[0]]))
    k0, k1 = int(best[0]), int(best[-1]) + 1
    old, new = float(xt[k0]), float(xt[k1])
    level = old + 0.9 * (new - old)
    sign = 1.0 if new > old else -1.0
    passed_t = np.flatnonzero(sign * (xt[k0:] - level) >= 0)
    passed_e = np.flatnonzero(sign * (xe[k0:] - level) >= 0)
    if passed_t.size:
        out["step_lag_s"] = (float(t[k0 + passed_e[0]] - t[k0 + passed_t[0]])
                             if passed_e.size else math.nan)
    window = (t >= t[k1]) & (t < t[k1] + post_s)
    if window.any():
        out["post_step_abs_e"] = float(np.mean(e[window]))
    return out


_TRANSITIONS: dict[str, Any] = {}


def _transition_functions(model: Any) -> tuple[Any, Any]:
    """``F(x, u)`` and ``(F, ∂F/∂x)`` of ``model``, built once per model settings (AD of
    the RK4 transition takes seconds to build for many sub-steps)."""
    import json

    import casadi as ca

    key = json.dumps({"model": model.name, "class": type(model).__qualname__,
                      "params": model.p.model_dump(mode="json"), "Ts": model.Ts,
                      "substeps": getattr(model, "substeps", None)}, sort_keys=True, default=str)
    if key not in _TRANSITIONS:
        xs, us = model.symbols
        Fx = model.F(xs, us)
        _TRANSITIONS.clear()  # one model at a time is the common case; keep memory flat
        _TRANSITIONS[key] = (ca.Function("F", [xs, us], [Fx]),
                             ca.Function("F_jac", [xs, us], [Fx, ca.jacobian(Fx, xs)]))
    return _TRANSITIONS[key]  # type: ignore[no-any-return]


def linearisation_error(model: Any, X: np.ndarray, X_hat: np.ndarray, U: np.ndarray,
                        last: int) -> dict[str, dict[str, float]]:
    """How linear the transition is at the scale of the estimator's actual errors (issue 18
    #2: why the EKF and the UKF agree). For every sample k, with δ = x_k − x̂_k (truth minus
    estimate) the step's true change ΔF = F(x_k, u_k) − F(x̂_k, u_k) and its first-order part
    J(x̂_k, u_k) δ (J = ∂F/∂x, what an EKF propagates): per state,
    ``linearisation_error`` = ‖ΔF − J δ‖ / ‖ΔF‖ (2-norms over the samples) over the whole run
    and ``linearisation_error_tail`` over the last ``last`` + 1 samples (the ARMSE window).
    Near 0: the model is linear across the errors, so an unscented transform sees what the
    Jacobian sees; near 1: the first-order prediction misses the change."""
    T = min(len(X), len(X_hat)) - 1
    ok = np.all(np.isfinite(X[:T]), axis=1) & np.all(np.isfinite(X_hat[:T]), axis=1)
    if T < 1 or not ok.any():
        return {}
    Xt, Xe, Uk = X[:T][ok], X_hat[:T][ok], np.asarray(U, float)[:T][ok]
    n = len(Xt)
    f_only, f_jac = _transition_functions(model)
    F_true = np.asarray(f_only.map(n)(Xt.T, Uk.T)).T
    F_est, J = f_jac.map(n)(Xe.T, Uk.T)
    F_est = np.asarray(F_est).T
    J = np.asarray(J).reshape(model.nx, n, model.nx).transpose(1, 0, 2)  # n × nx × nx
    dF = F_true - F_est
    lin = np.einsum("kij,kj->ki", J, Xt - Xe)
    res = dF - lin
    tail = slice(max(0, n - (last + 1)), n)
    out: dict[str, dict[str, float]] = {"linearisation_error": {},
                                        "linearisation_error_tail": {}}
    for i, name in enumerate(model.state_names()):
        for key, sl in (("linearisation_error", slice(0, n)),
                        ("linearisation_error_tail", tail)):
            den = float(np.linalg.norm(dF[sl, i]))
            out[key][name] = float(np.linalg.norm(res[sl, i]) / den) if den > 0 else math.nan
    return out
