"""The same EKF and UKF run step by step through filterpy, the reference our compiled filters
must agree with (tests and ``make bench`` use it; it is slow on purpose: plain Python).

What is compared, exactly:
- EKF: ``filterpy.kalman.ExtendedKalmanFilter`` with ``predict_x`` replaced by the model's
  discrete transition F, and ``F``/``H`` Jacobians evaluated from CasADi AD of the same model.
  filterpy's update uses the Joseph form; for ``covariance_update="symmetrised"`` the posterior
  covariance is replaced by ``sym(P⁻ − K S Kᵀ)`` from filterpy's own K and S.
- UKF: ``filterpy.kalman.UnscentedKalmanFilter`` with ``JulierSigmaPoints(n, κ)`` (κ = 0: the
  thesis's 2n equal-weight points; filterpy adds a centre point of weight 0) or
  ``MerweScaledSigmaPoints(n, α, β, κ)``. filterpy 2 redraws the update's sigma points from the
  prediction, as the thesis does.
- Both: the first sample is an update of (x0, P0) with z[0]; afterwards predict with u[k-1],
  update with z[k] and u[k]; the estimate is clipped to the state bounds after predict and
  update when ``clip_to_bounds`` (for the UKF the update's sigma points are redrawn around the
  clipped prediction); a sample whose measurement is all NaN skips the update.
  Partially missing measurements are not supported here.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from ..data.binding import bind
from .base import KalmanConfig, Trace, as_matrix, initial_state


def _functions(model: Any) -> tuple[ca.Function, ca.Function]:
    xs, us = model.symbols
    jac_F = ca.Function("jac_F", [xs, us], [model.F(xs, us), ca.jacobian(model.F(xs, us), xs)])
    jac_H = ca.Function("jac_H", [xs, us], [model.H(xs, us), ca.jacobian(model.H(xs, us), xs)])
    return jac_F, jac_H


def _setup(model: Any, dataset: Any, config: KalmanConfig, x0: np.ndarray | None) -> dict:
    b = bind(model, dataset)
    U, Z = b.U, b.Z
    lb, ub = ((model.x_lower, model.x_upper) if config.clip_to_bounds
              else (np.full(model.nx, -np.inf), np.full(model.nx, np.inf)))
    return {"U": U, "Z": Z, "lb": lb, "ub": ub, "x0": initial_state(model, dataset, config, x0),
            "P0": as_matrix(config.P0, model.nx, "P0"), "Q": as_matrix(config.Q, model.nx, "Q"),
            "R": as_matrix(config.R, model.nz, "R")}


class _Recorder:
    """The per-sample outputs of a filterpy run and the clock between samples."""

    def __init__(self, nz: int) -> None:
        self.nz = nz
        self.xs: list[np.ndarray] = []
        self.stds: list[np.ndarray] = []
        self.innovs: list[np.ndarray] = []
        self.nis: list[float] = []
        self.stamps = [time.perf_counter()]

    def no_update(self) -> None:
        self.innovs.append(np.full(self.nz, np.nan))
        self.nis.append(np.nan)

    def updated(self, kf: Any) -> None:
        self.innovs.append(np.asarray(kf.y, float).ravel())
        self.nis.append(float(kf.y @ kf.SI @ kf.y))

    def end_sample(self, kf: Any) -> None:
        self.xs.append(kf.x.copy())
        self.stds.append(np.sqrt(np.diag(kf.P)))
        self.stamps.append(time.perf_counter())

    def trace(self, name: str, model: Any, P: np.ndarray) -> Trace:
        dt = np.diff(np.asarray(self.stamps))
        return Trace(estimator=f"filterpy-{name}", state_names=model.state_names(),
                     x_hat=np.array(self.xs), x_std=np.array(self.stds),
                     innovations=np.array(self.innovs), nis=np.array(self.nis),
                     sample_time_s=dt, time_per_sample_s=float(dt.mean()),
                     extra={"P_final": P})


def filterpy_ekf(model: Any, dataset: Any, config: KalmanConfig,
                 x0: np.ndarray | None = None) -> Trace:
    """Run filterpy's ExtendedKalmanFilter with our model's F, h and AD Jacobians."""
    from filterpy.kalman import ExtendedKalmanFilter

    jac_F, jac_H = _functions(model)
    s = _setup(model, dataset, config, x0)
    nz = model.nz

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(jac_F(x, u)[0]).ravel()

    class _EKF(ExtendedKalmanFilter):  # type: ignore[misc]
        def predict_x(self, u: Any = 0) -> None:
            self.x: np.ndarray = f(self.x, u)

    kf = _EKF(model.nx, nz)
    kf.x, kf.P, kf.Q, kf.R = s["x0"].copy(), s["P0"].copy(), s["Q"], s["R"]
    rec = _Recorder(nz)
    for k in range(s["U"].shape[0]):
        if k > 0:
            kf.F = np.asarray(jac_F(kf.x, s["U"][k - 1])[1])
            kf.predict(u=s["U"][k - 1])
            kf.x = np.clip(kf.x, s["lb"], s["ub"])
        z, u = s["Z"][k], s["U"][k]
        if np.all(np.isnan(z)):
            rec.no_update()
        else:
            P_prior = kf.P.copy()
            kf.update(z, lambda x, u=u: np.asarray(jac_H(x, u)[1]),
                      lambda x, u=u: np.asarray(jac_H(x, u)[0]).ravel())
            if config.covariance_update == "symmetrised":
                P = P_prior - kf.K @ kf.S @ kf.K.T
                kf.P = (P + P.T) / 2
            rec.updated(kf)
        kf.x = np.clip(kf.x, s["lb"], s["ub"])
        rec.end_sample(kf)
    return rec.trace("ekf", model, kf.P)


def filterpy_ukf(model: Any, dataset: Any, config: Any, x0: np.ndarray | None = None) -> Trace:
    """Run filterpy's UnscentedKalmanFilter with the sigma points of ``config``."""
    from filterpy.kalman import JulierSigmaPoints, MerweScaledSigmaPoints, UnscentedKalmanFilter

    jac_F, jac_H = _functions(model)
    s = _setup(model, dataset, config, x0)
    n, nz = model.nx, model.nz
    if config.sigma_points == "julier":
        points = JulierSigmaPoints(n, kappa=config.kappa)
    else:
        points = MerweScaledSigmaPoints(n, alpha=config.alpha, beta=config.beta,
                                        kappa=config.kappa)

    def fx(x: np.ndarray, dt: float, u: np.ndarray) -> np.ndarray:
        return np.asarray(jac_F(x, u)[0]).ravel()

    def hx(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.asarray(jac_H(x, u)[0]).ravel()

    kf = UnscentedKalmanFilter(dim_x=n, dim_z=nz, dt=model.Ts, hx=hx, fx=fx, points=points)
    kf.x, kf.P, kf.Q, kf.R = s["x0"].copy(), s["P0"].copy(), s["Q"], s["R"]
    rec = _Recorder(nz)
    for k in range(s["U"].shape[0]):
        if k > 0:
            kf.predict(u=s["U"][k - 1])
        kf.x = np.clip(kf.x, s["lb"], s["ub"])
        kf.sigmas_f = points.sigma_points(kf.x, kf.P)
        z = s["Z"][k]
        if np.all(np.isnan(z)):
            rec.no_update()
        else:
            kf.update(z, u=s["U"][k])
            rec.updated(kf)
        kf.x = np.clip(kf.x, s["lb"], s["ub"])
        rec.end_sample(kf)
    return rec.trace("ukf", model, kf.P)


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max over columns of max_k |a − b| / max_k |b| (each signal relative to its own size)."""
    a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} vs {b.shape}")
    ok = np.isfinite(a) & np.isfinite(b)
    if not np.array_equal(ok, np.isfinite(a) | np.isfinite(b)):
        return float("inf")  # NaN in one and not the other
    diff = np.where(ok, np.abs(a - b), 0.0).max(axis=0)
    scale = np.where(ok, np.abs(b), 0.0).max(axis=0)
    return float(np.max(diff / np.maximum(scale, 1e-300)))
