"""Extended Kalman filter, compiled: one symbolic step looped by CasADi over the whole record.

Predict ``x⁻ = F(x̂, u_prev)``, ``P⁻ = A P Aᵀ + Q`` with ``A = ∂F/∂x`` by CasADi's automatic
differentiation of the model's discrete transition; clip x⁻ to the state bounds; update with
``H = ∂h/∂x`` at x⁻: ``S = H P⁻ Hᵀ + R``, ``K = P⁻ Hᵀ S⁻¹`` (through the Cholesky factor of S),
``x̂ = x⁻ + K ν`` clipped again, and the Joseph form ``(I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ`` (default)
or the simple form ``P⁻ − K S Kᵀ``, symmetrised. The thesis (eq. 4-11) writes H at the previous
estimate; like every standard EKF (and filterpy) we linearise h at the prediction.
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
import numpy as np

from .base import Status, Trace
from .kalman import (
    FilterConfig,
    all_finite,
    clip,
    finish_step,
    gain_and_nis,
    measurement_mask,
    run_filter,
    split_data,
    step_function,
    step_symbols,
)


class Config(FilterConfig):
    """Extended Kalman filter (Jacobians by automatic differentiation, compiled loop)."""

    estimator: Literal["ekf"] = "ekf"


def build_step(model: Any, covariance_update: str) -> ca.Function:
    """The symbolic EKF step (see ``kalman`` for its signature)."""
    s = step_symbols(model, 0)
    x, P, Q, R = s["x"], s["P"], s["Q"], s["R"]
    u_prev, u, z, predict = split_data(s["d"], model.nu, model.nz)
    xs, us = model.symbols
    jac_F = ca.Function("jac_F", [xs, us], [model.F(xs, us), ca.jacobian(model.F(xs, us), xs)])
    jac_H = ca.Function("jac_H", [xs, us], [model.H(xs, us), ca.jacobian(model.H(xs, us), xs)])

    # predict (skipped on the first sample, whose prior is x0, P0)
    x_f, A = jac_F(x, u_prev)
    P_f = A @ P @ A.T + Q
    pred_ok = all_finite(x_f, P_f)
    use_pred = ca.logic_and(predict, pred_ok)
    x_p = ca.if_else(use_pred, x_f, x)
    P_p = ca.if_else(use_pred, P_f, P)
    x_p, clipped = clip(x_p, s["lb"], s["ub"])

    # update, with missing channels masked out
    z_hat, Hj = jac_H(x_p, u)
    mask, Rm, any_meas, any_missing = measurement_mask(z, R)
    Hm = ca.diag(mask) @ Hj
    innov = ca.if_else(mask, z - z_hat, 0)
    PHt = P_p @ Hm.T
    S = Hm @ PHt + Rm
    K, nis, S_ok = gain_and_nis(PHt, S, innov)
    x_u = x_p + K @ innov
    if covariance_update == "joseph":
        I_KH = ca.SX.eye(model.nx) - K @ Hm
        P_u = I_KH @ P_p @ I_KH.T + K @ Rm @ K.T
    else:
        P_u = P_p - K @ S @ K.T
    flags = {Status.CLIPPED: clipped,
             Status.NONFINITE: ca.logic_and(predict, 1 - pred_ok)}
    x_n, P_n, y = finish_step(model, x_prior=x_p, P_prior=P_p, x_post=x_u, P_post=P_u,
                              S_ok=S_ok, innov=z - z_hat, nis=nis, z=z, u=u, any_meas=any_meas,
                              any_missing=any_missing, lb=s["lb"], ub=s["ub"],
                              floor=s["floor"], flags=flags)
    return step_function(s, x_n, P_n, y)


def run(model: Any, dataset: Any, config: Config, x0: np.ndarray | None = None) -> Trace:
    """Filter one record; see the module docstring for the algorithm."""
    return run_batch(model, [dataset], config, [x0])[0]


def run_batch(model: Any, datasets: list[Any], config: Config,
              x0s: list[np.ndarray | None]) -> list[Trace]:
    """Monte Carlo: the compiled loop mapped over realisations of equal length."""
    return run_filter("ekf", model, datasets, config, x0s,
                      lambda: build_step(model, config.covariance_update),
                      {"covariance_update": config.covariance_update}, np.zeros(1))
