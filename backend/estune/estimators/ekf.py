"""Extended Kalman filter, compiled: one symbolic step looped by CasADi over the whole record.

Predict ``x⁻ = F(x̂, u_prev)``, ``P⁻ = A P Aᵀ + Q`` with ``A = ∂F/∂x``; clip x⁻ to the state
bounds; update with
``H = ∂h/∂x`` at x⁻: ``S = H P⁻ Hᵀ + R``, ``K = P⁻ Hᵀ S⁻¹`` (through the Cholesky factor of S),
``x̂ = x⁻ + K ν`` clipped again (bounds clip estimates only, never inside h: see ``ukf``),
and the Joseph form ``(I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ`` (default)
or the simple form ``P⁻ − K S Kᵀ``, symmetrised. The thesis (eq. 4-11) writes H at the previous
estimate; like every standard EKF (and filterpy) we linearise h at the prediction.

``A`` for a continuous model (the base class's RK4 transition) is propagated through the RK4
sub-steps with the state: the variational equations discretised by the same RK4, i.e. the exact
chain rule through the stages, ``dk_s = J(x_s) (Φ + c_s dk_{s-1})`` and
``Φ ← Φ + h/6 (dk_1 + 2 dk_2 + 2 dk_3 + dk_4)`` with ``J = ∂f/∂x`` of the continuous
dynamics. This is the Jacobian of the RK4 map (equal to CasADi's AD of the unrolled transition
up to rounding) at about two thirds of the operations, because each stage's tyre/slip terms
feed f and J once. Discrete models, and models that override ``F``, use AD of ``F``.
The symmetric products ``A P Aᵀ``, ``(I − KH) P (I − KH)ᵀ`` and ``K R Kᵀ`` are formed on one
triangle and mirrored.
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
import numpy as np

from ..models.base import Model
from .base import Status, Trace
from .capabilities import Capabilities
from .kalman import (
    FilterConfig,
    all_finite,
    clip,
    finish_step,
    gain_and_nis,
    measurement_mask,
    run_filter,
    split_data,
    step_covariances,
    step_function,
    step_symbols,
    symmetric_product,
)


class Config(FilterConfig):
    """Extended Kalman filter (Jacobians by automatic differentiation, compiled loop)."""

    estimator: Literal["ekf"] = "ekf"


# ~1.5 µs/sample on the battery (benchmarks/results.md): an order of magnitude for planning
CAPABILITIES = Capabilities(quick=True, cost_per_sample_s=2e-6, export_targets=("c",))


def uses_base_rk4(model: Any) -> bool:
    """True when ``model.F`` is the base class's RK4 integration of ``model.rhs``."""
    return bool(model.continuous) and type(model).F is Model.F


def transition_and_jacobian(model: Any, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(F(x, u), ∂F/∂x)``: by RK4 variational equations for the base RK4 transition (see the
    module docstring), else by automatic differentiation of ``model.F``."""
    if not uses_base_rk4(model):
        xs, us = model.symbols
        Fx = model.F(xs, us)
        x_next, A = ca.Function("jac_F", [xs, us], [Fx, ca.jacobian(Fx, xs)])(x, u)
        return x_next, A
    xs, us = model.symbols
    f = model.rhs(xs, us)
    stage = ca.Function("stage", [xs, us], [f, ca.jacobian(f, xs)])
    # the same stage points, in the same order, as Model.F
    h = model.Ts / model.substeps
    xk, Phi = x, ca.SX.eye(model.nx)
    for _ in range(model.substeps):
        k1, J1 = stage(xk, u)
        d1 = J1 @ Phi
        k2, J2 = stage(xk + h / 2 * k1, u)
        d2 = J2 @ (Phi + h / 2 * d1)
        k3, J3 = stage(xk + h / 2 * k2, u)
        d3 = J3 @ (Phi + h / 2 * d2)
        k4, J4 = stage(xk + h * k3, u)
        d4 = J4 @ (Phi + h * d3)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Phi = Phi + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
    return xk, Phi


def build_step(model: Any, covariance_update: str,
               structure: dict[str, bool] | None = None) -> ca.Function:
    """The symbolic EKF step (see ``kalman`` for its signature; ``structure``:
    ``kalman.step_covariances``)."""
    s = step_symbols(model, 0)
    x = s["x"]
    P, Q, R = step_covariances(s, structure)
    u_prev, u, z, predict = split_data(s["d"], model.nu, model.nz)
    xs, us = model.symbols
    jac_H = ca.Function("jac_H", [xs, us], [model.H(xs, us), ca.jacobian(model.H(xs, us), xs)])

    # predict (skipped on the first sample, whose prior is x0, P0)
    x_f, A = transition_and_jacobian(model, x, u_prev)
    P_f = symmetric_product(A, P) + Q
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
        P_u = symmetric_product(I_KH, P_p) + symmetric_product(K, Rm)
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
                      lambda st: build_step(model, config.covariance_update, st),
                      {"covariance_update": config.covariance_update}, np.zeros(1))
