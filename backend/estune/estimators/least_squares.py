"""Grey-box parameter identification by least squares (SPEC §2, thesis §4.1).

The model supplies a regressor ``Φ Θ = F`` that is linear in its parameters (``model.
regressor(dataset) -> (Phi, F)``, ``model.parameter_names``, ``model.regressor_rows_per_sample``;
see :mod:`estune.models.landing_gear`). Two estimators:

* ``ls``: batch least squares ``Θ = argmin ‖Φ Θ − F‖`` solved by ``numpy.linalg.lstsq`` (SVD)
  on column-scaled Φ, never through an explicit inverse. The trace repeats the final
  estimate at every sample (it is one batch estimate, not a running one). Option
  ``instrument: lagged_regressor`` solves the instrumental-variable equations instead (for
  noise in Φ, where least squares is biased).
* ``rls``: recursive least squares / Kalman parameter estimator, one update per sample with
  that sample's rows: ``ε = F − ΦΘ``, ``K = PΦᵀ(I + ΦPΦᵀ)⁻¹`` (a linear solve),
  ``P ← P − KΦP + R1``, ``Θ ← Θ + Kε``; defaults ``P0 = 1e3·I``, ``Θ0 = 0``, ``R1 = 0``.

Rows with NaN/Inf are skipped and their samples flagged ``NONFINITE``. Both traces carry the
final Θ, and the percentage errors against ``dataset.meta["true_params"]`` when present, in
``Trace.extra``.
"""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, field_validator

from ..analysis.differentiate import stencil_half_width
from .base import EstimatorConfig, MatrixSpec, Status, Trace, as_matrix
from .capabilities import Capabilities
from .fields import setting


class RegressorOptions(BaseModel):
    """How the model builds its regressor (forwarded to the model)."""

    model_config = ConfigDict(extra="forbid")
    acceleration: Literal["central_difference", "accelerometer"] = setting(
        "central_difference", kind="choice",
        description="central_difference (SPEC) or accelerometer (the rig's measured z̈, thesis "
                    "§6.2)")
    exclude_force_steps_s: float = setting(
        0.0, ge=0, kind="scalar", range=(0.0, 0.1), scale="linear",
        description="leave out samples within this many seconds of a step in a measured "
                    "ground force (central differences are wrong across such steps, e.g. the "
                    "end of the wheel spin-down); 0 = use every sample, as the thesis does")
    step_fraction: float = setting(
        0.05, gt=0, le=1, kind="scalar", range=(0.01, 0.5), scale="log",
        description="a sample-to-sample change larger than this fraction of a force's peak "
                    "is a step")
    differentiator: Literal["central_difference", "savitzky_golay"] = setting(
        "central_difference", kind="choice",
        description="how velocities are differentiated: central_difference (SPEC §1.6) or "
                    "savitzky_golay (slope of a local cubic over savgol_window_s: a smoothing "
                    "differentiator, a departure from SPEC for noisy data; "
                    "estune.analysis.differentiate)")
    savgol_window_s: float = setting(
        0.01, gt=0, kind="scalar", range=(1e-3, 0.1), scale="log",
        description="savitzky_golay: window length in seconds")
    savgol_order: int = setting(3, ge=1, le=6, kind="count", range=(1, 6), scale="linear",
                                description="savitzky_golay: polynomial order")

    def model_kwargs(self) -> dict[str, Any]:
        """The options the model's regressor takes (only those off their defaults, so models
        without them keep working)."""
        kwargs: dict[str, Any] = {}
        if self.acceleration != "central_difference":
            kwargs["acceleration"] = self.acceleration
        if self.differentiator != "central_difference":
            kwargs.update(differentiator=self.differentiator,
                          savgol_window_s=self.savgol_window_s, savgol_order=self.savgol_order)
        return kwargs

    def half_width(self, dt: float) -> int:
        """Samples on each side that one regressor row is computed from."""
        return stencil_half_width(self.differentiator, dt, self.savgol_window_s,
                                  self.savgol_order)


class _LSBase(EstimatorConfig):
    regressor: RegressorOptions = setting(
        kind="options", default_factory=RegressorOptions,
        description="how the model builds its regressor (forwarded to the model)")


class LSConfig(_LSBase):
    """Batch least squares: Θ = lstsq(Φ, F) on column-scaled Φ (final estimate repeated)."""

    estimator: Literal["ls"] = "ls"
    scale_columns: bool = setting(True, kind="flag", description=(
        "divide each column of Φ by its norm before solving (conditioning: M1 ≈ 1e4, M2 ≈ "
        "1e2)"))
    rcond: float | None = setting(
        None, gt=0, kind="scalar", range=(1e-16, 1e-2), scale="log",
        description="relative cut-off of small singular values passed to lstsq (None = "
                    "machine default)")
    instrument: Literal["none", "lagged_regressor"] = setting(
        "none", kind="choice",
        description="none: ordinary least squares. lagged_regressor: instrumental variables, "
                    "Θ solves Wᵀ(ΦΘ − F) = 0 with W_k = (Φ_{k−m} + Φ_{k+m})/2, rows built from "
                    "samples that share no noise with row k. Consistent when the noise is "
                    "white and in Φ (errors in variables, e.g. differentiated noisy "
                    "velocities), where least squares is biased.")
    instrument_lag: int | None = setting(
        None, ge=1, kind="count", range=(1, 50), scale="linear",
        description="m in samples; None = 2h + 1 with h the regressor's stencil half-width "
                    "(the least that keeps the instrument's samples apart from the row's)")


class RLSConfig(_LSBase):
    """Recursive least squares / Kalman parameter estimator (SPEC §2), one update per sample."""

    estimator: Literal["rls"] = "rls"
    P0: float | MatrixSpec = setting(
        1e3, kind="covariance", dim="parameters", scale="log", definite="positive",
        description="initial parameter covariance: a scalar (times I), a diagonal or a full "
                    "matrix")
    R1: float | MatrixSpec = setting(
        0.0, kind="covariance", dim="parameters", scale="log", definite="semidefinite",
        description="parameter random-walk covariance added per update (0 = constant "
                    "parameters)")
    theta0: list[float] | None = setting(None, kind="vector", dim="parameters",
                                         description="initial estimate Θ0 (None = zeros)")

    @field_validator("theta0")
    @classmethod
    def _theta0(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and not all(np.isfinite(v)):
            raise ValueError("theta0: must be finite")
        return v


CONFIGS: dict[str, type[EstimatorConfig]] = {"ls": LSConfig, "rls": RLSConfig}
# both identify the parameters of a model that builds a linear regression
CAPABILITIES = {name: Capabilities(quick=True, requires=("regressor",)) for name in CONFIGS}


# ---- shared pieces ---------------------------------------------------------------------------
class _Regression:
    """Φ and F split per sample, with the samples each row pair belongs to."""

    def __init__(self, model: Any, dataset: Any, opts: RegressorOptions) -> None:
        for attr in ("regressor", "parameter_names"):
            if not hasattr(model, attr):
                raise ValueError(f"model: {getattr(model, 'name', model)!r} has no "
                                 f"identification regressor ({attr})")
        Phi, F = model.regressor(dataset, **opts.model_kwargs())
        self.names = list(model.parameter_names)
        self.n_eq = int(getattr(model, "regressor_rows_per_sample", 1))
        Phi = np.asarray(Phi, dtype=float)
        F = np.asarray(F, dtype=float).reshape(-1)
        if Phi.ndim != 2 or Phi.shape[1] != len(self.names) or Phi.shape[0] != F.size:
            raise ValueError(f"model: regressor shapes Phi {Phi.shape}, F {F.shape} do not "
                             f"match {len(self.names)} parameters")
        if Phi.shape[0] % self.n_eq:
            raise ValueError("model: regressor rows are not a multiple of rows per sample")
        n = Phi.shape[0] // self.n_eq
        self.T = int(dataset.T)
        if hasattr(model, "regressor_sample_index"):
            self.index = np.asarray(model.regressor_sample_index(self.T), dtype=int)
        else:
            self.index = np.arange(n)
        if self.index.size != n:
            raise ValueError("model: regressor sample index does not match its rows")
        self.Phi = Phi.reshape(n, self.n_eq, len(self.names))
        self.F = F.reshape(n, self.n_eq)
        self.finite = np.all(np.isfinite(self.Phi), axis=(1, 2)) & np.all(np.isfinite(self.F),
                                                                          axis=1)
        signals = tuple(getattr(model, "regressor_step_signals", ()))
        dt = float(getattr(dataset, "dt", 1.0) or 1.0)
        self.half_width = opts.half_width(dt)
        self.used = self.finite & ~_near_steps(model, dataset, self.index, signals, opts,
                                               self.half_width)

    def status(self) -> np.ndarray:
        st = np.zeros(self.T, dtype=np.int64)
        st[self.index[~self.finite]] |= int(Status.NONFINITE)
        return st


def _near_steps(model: Any, dataset: Any, index: np.ndarray, signals: tuple[str, ...],
                opts: RegressorOptions, half_width: int = 1) -> np.ndarray:
    """Samples of ``index`` within ``exclude_force_steps_s`` of a step in one of the measured
    ``signals`` (the model's ``regressor_step_signals``, e.g. the ground forces), the
    distance widened by a differentiator stencil longer than the central difference's."""
    out = np.zeros(index.size, dtype=bool)
    if opts.exclude_force_steps_s <= 0:
        return out
    if not signals:
        raise ValueError("regressor.exclude_force_steps_s: the model names no signals to look "
                         "for steps in (regressor_step_signals)")
    from estune.data.binding import select

    t = np.asarray(dataset.t, dtype=float)
    steps = np.zeros(t.size - 1, dtype=bool)
    forces = select(model, dataset, "outputs", signals)  # by name, e.g. Fz and Fb
    for j in range(len(signals)):
        f = forces[:, j]
        peak = np.nanmax(np.abs(f)) if np.any(np.isfinite(f)) else 0.0
        if peak > 0:
            steps |= np.abs(np.diff(f)) > opts.step_fraction * peak
    if not steps.any():
        return out
    t_step = 0.5 * (t[:-1] + t[1:])[steps]
    dist = np.min(np.abs(t[index][:, None] - t_step[None, :]), axis=1)
    reach = opts.exclude_force_steps_s + (half_width - 0.5) * dataset.dt
    return np.asarray(dist <= reach)


def _errors(names: list[str], theta: np.ndarray, dataset: Any) -> dict[str, float] | None:
    true = (getattr(dataset, "meta", None) or {}).get("true_params")
    if not isinstance(true, dict) or not all(n in true for n in names):
        return None
    return {n: float(100.0 * (theta[i] - true[n]) / true[n]) if true[n] else float("nan")
            for i, n in enumerate(names)}


def _extra(reg: _Regression, theta: np.ndarray, dataset: Any, **more: Any) -> dict[str, Any]:
    extra: dict[str, Any] = {
        "theta": {n: float(theta[i]) for i, n in enumerate(reg.names)},
        "samples_used": int(reg.used.sum()),
        "samples_nonfinite": int((~reg.finite).sum()),
        "samples_excluded": int((reg.finite & ~reg.used).sum()),
    }
    err = _errors(reg.names, theta, dataset)
    if err is not None:
        extra["error_pct"] = err
        extra["true_params"] = {n: float(dataset.meta["true_params"][n]) for n in reg.names}
    extra.update(more)
    return extra


# ---- batch least squares ---------------------------------------------------------------------
def _run_ls(reg: _Regression, dataset: Any, config: LSConfig) -> Trace:
    t0 = time.perf_counter()
    if config.instrument == "lagged_regressor":
        rows, W = _lagged_instruments(reg, config)
        A = reg.Phi[rows].reshape(-1, len(reg.names))
        y = reg.F[rows].reshape(-1)
    else:
        rows, W = reg.used, None
        A = reg.Phi[rows].reshape(-1, len(reg.names))
        y = reg.F[rows].reshape(-1)
    if A.shape[0] < A.shape[1]:
        raise ValueError(f"dataset: {A.shape[0]} usable regressor rows for "
                         f"{A.shape[1]} parameters")
    scale = np.linalg.norm(A, axis=0) if config.scale_columns else np.ones(A.shape[1])
    scale[scale == 0] = 1.0
    As = A / scale
    if W is None:
        sol, _, rank, sv = np.linalg.lstsq(As, y, rcond=config.rcond)
        # covariance factor from the SVD of the scaled matrix: S⁻¹ V Σ⁻² Vᵀ S⁻¹
        _, s, Vt = np.linalg.svd(As, full_matrices=False)
        cov_unit = (Vt.T / s**2) @ Vt
    else:
        Ws = W / scale
        WA = Ws.T @ As
        sol, _, rank, sv = np.linalg.lstsq(WA, Ws.T @ y, rcond=config.rcond)
        # IV covariance factor: (WᵀA)⁻¹ WᵀW (AᵀW)⁻¹ (solved, not inverted)
        left = np.linalg.lstsq(WA, Ws.T, rcond=config.rcond)[0]
        cov_unit = left @ left.T
    theta = sol / scale
    resid = y - A @ theta
    dof = max(A.shape[0] - A.shape[1], 1)
    sigma2 = float(resid @ resid / dof)
    std = np.sqrt(np.clip(sigma2 * np.diag(cov_unit), 0.0, None)) / scale
    wall = time.perf_counter() - t0
    x_hat = np.tile(theta, (reg.T, 1))
    more: dict[str, Any] = {}
    if W is not None:
        more["instrument_lag"] = _lag(reg, config)
        more["samples_used"] = int(rows.sum())
    return Trace(
        estimator="ls", state_names=list(reg.names), x_hat=x_hat,
        x_std=np.tile(std, (reg.T, 1)), status=reg.status(),
        time_per_sample_s=wall / max(int(reg.used.sum()), 1), setup_s=0.0,
        extra=_extra(reg, theta, dataset, rank=int(rank),
                     condition_number=float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"),
                     residual_rms=float(np.sqrt(np.mean(resid**2))),
                     std_error={n: float(std[i]) for i, n in enumerate(reg.names)},
                     estimator_kind="instrumental variables" if W is not None
                     else "least squares",
                     x_hat_kind="final batch estimate repeated at every sample", **more))


def _lag(reg: _Regression, config: LSConfig) -> int:
    least = 2 * reg.half_width + 1
    lag = least if config.instrument_lag is None else int(config.instrument_lag)
    if lag < least:
        raise ValueError(f"instrument_lag: must be at least {least} samples (2h + 1 for a "
                         f"stencil of ±{reg.half_width}), got {lag}")
    return lag


def _lagged_instruments(reg: _Regression, config: LSConfig) -> tuple[np.ndarray, np.ndarray]:
    """Rows j that have usable rows at j ± m, and the instruments (Φ_{j−m} + Φ_{j+m})/2."""
    m = _lag(reg, config)
    n = reg.used.size
    if np.any(np.diff(reg.index) != 1):
        raise ValueError("instrument: lagged instruments need regressor rows of consecutive "
                         "samples")
    j = np.arange(n)
    ok = reg.used & (j - m >= 0) & (j + m < n)
    ok[ok] &= reg.used[j[ok] - m] & reg.used[j[ok] + m]
    sel = j[ok]
    W = 0.5 * (reg.Phi[sel - m] + reg.Phi[sel + m]).reshape(-1, len(reg.names))
    return ok, W


# ---- recursive least squares -----------------------------------------------------------------
def _run_rls(reg: _Regression, dataset: Any, config: RLSConfig, x0: np.ndarray | None) -> Trace:
    n = len(reg.names)
    P = as_matrix(config.P0, n, "P0")
    R1 = as_matrix(config.R1, n, "R1")
    if config.theta0 is not None:
        if len(config.theta0) != n:
            raise ValueError(f"theta0: expected {n} values ({reg.names}), "
                             f"got {len(config.theta0)}")
        theta = np.asarray(config.theta0, dtype=float)
    elif x0 is not None and np.asarray(x0).size == n:
        theta = np.asarray(x0, dtype=float).copy()
    else:
        theta = np.zeros(n)  # x0 of the model's states (the runner's default) is not Θ0
    x_hat = np.empty((reg.T, n))
    x_std = np.empty((reg.T, n))
    status = reg.status()
    eye = np.eye(reg.n_eq)
    row_of = np.full(reg.T, -1)
    row_of[reg.index] = np.arange(reg.index.size)
    t0 = time.perf_counter()
    for k in range(reg.T):
        j = row_of[k]
        if j >= 0 and reg.used[j]:
            Phi, F = reg.Phi[j], reg.F[j]
            PPhiT = P @ Phi.T
            S = eye + Phi @ PPhiT
            try:
                K = np.linalg.solve(S, PPhiT.T).T  # S symmetric: K = P Φᵀ S⁻¹
            except np.linalg.LinAlgError:
                status[k] |= int(Status.SINGULAR_S)
            else:
                theta = theta + K @ (F - Phi @ theta)
                P = P - K @ PPhiT.T + R1
                P = 0.5 * (P + P.T)  # keep the round-off from making P unsymmetric
        x_hat[k] = theta
        x_std[k] = np.sqrt(np.clip(np.diag(P), 0.0, None))
    wall = time.perf_counter() - t0
    return Trace(
        estimator="rls", state_names=list(reg.names), x_hat=x_hat, x_std=x_std, status=status,
        time_per_sample_s=wall / reg.T, setup_s=0.0,
        extra=_extra(reg, theta, dataset, x_hat_kind="running estimate after each sample",
                     x_std_note="sqrt(diag P): unit-variance equation errors, not calibrated"))


def run(model: Any, dataset: Any, config: EstimatorConfig, x0: np.ndarray | None = None
        ) -> Trace:
    """Identify the model's linear-in-parameters regressor on ``dataset`` (``ls`` or ``rls``)."""
    if not isinstance(config, LSConfig | RLSConfig):
        raise ValueError(f"estimator: least_squares runs 'ls' or 'rls', not "
                         f"{config.estimator!r}")
    t_setup = time.perf_counter()
    reg = _Regression(model, dataset, config.regressor)
    setup = time.perf_counter() - t_setup
    trace = _run_ls(reg, dataset, config) if isinstance(config, LSConfig) else \
        _run_rls(reg, dataset, config, x0)
    trace.setup_s = setup
    return trace
