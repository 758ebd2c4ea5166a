"""Arrival cost of the moving-horizon estimator.

The arrival term ``‖x̂_{k−N} − x⁺_{k−N}‖²_P`` summarises the data that left the window. The
prior is the prediction ``x⁺_{k−N} = F(x̂_{k−N−1|k−1}, u_{k−N−1})`` from the first state of the
previous window. Its weight is either fixed (the thesis's ρ or P) or, with ``arrival: ekf``,
the inverse of a covariance Π carried along by one EKF update (with the measurement that just
left the window) and one EKF prediction per sample, evaluated at the MHE's own smoothed
estimate of that sample.

Everything here is symbolic so that the compiled Gauss–Newton path can inline it and the
NLP path can call it as one compiled function per sample.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .mhe_problem import ModelFunctions, WindowSymbols, transition


def scaled_inverse(A: Any, d: np.ndarray) -> Any:
    """inv(A) for a symmetric PD matrix whose entries span many decades: invert the matrix
    scaled by the nominal values ``d`` (D⁻¹ A D⁻¹) and scale back."""
    Dinv = ca.diag(1.0 / d)
    As = Dinv @ A @ Dinv
    As = 0.5 * (As + As.T)
    return Dinv @ ca.inv(As) @ Dinv


def ekf_arrival_step(fns: ModelFunctions, Qa: Any, Ra: Any, Pi: Any,
                     x: Any, u: Any, m: Any) -> tuple[Any, Any]:
    """One EKF covariance update with the measurement that leaves the window (mask ``m``:
    1 = present) at the smoothed estimate ``x`` of that sample, then one prediction. The
    covariance recursion does not need the measured value itself.

    Returns ``(Π_next, P_next)`` where ``P_next = Π_next⁻¹`` is the new arrival weight. Masked
    channels get zero rows in the output Jacobian, so they carry no information.
    """
    nx = fns.nx
    C = fns.C(x, u) * ca.repmat(m, 1, nx)
    S = C @ Pi @ C.T + Ra
    K = Pi @ C.T @ ca.inv(S)
    ImKC = ca.DM.eye(nx) - K @ C
    Pu = ImKC @ Pi @ ImKC.T + K @ Ra @ K.T  # Joseph form: stays PD with rounding
    A = fns.A(x, u)
    Pn = A @ Pu @ A.T + Qa
    Pn = 0.5 * (Pn + Pn.T)
    return Pn, scaled_inverse(Pn, fns.d)


def window_prior(fns: ModelFunctions, win: WindowSymbols, X_prev: Any, Pi: Any,
                 x0: Any, P0: Any, ekf: bool, Qa: Any = None,
                 Ra: Any = None) -> tuple[Any, Any, Any, Any]:
    """Warm start, arrival prior and arrival weight of the window at sample k, from the
    previous window's solution ``X_prev`` (nx×(N+1)).

    Returns ``(X_guess, x_bar, P, Π_next)``: the previous solution shifted by one slot with
    the model prediction appended; ``x̄ = F(x̂_{k−N−1|k−1}, u_{k−N−1})`` once the window
    slides (the initial estimate ``x0`` while it grows); the arrival weight, fixed ``P0`` or
    the EKF recursion's inverse covariance.
    """
    N = win.N
    last = transition(fns, X_prev[:, N], win.U[:, N - 1], win.act[N - 1]) if N > 0 \
        else X_prev[:, N]
    X_guess = ca.horzcat(X_prev[:, 1:], last) if N > 0 else last
    first = X_prev[:, 0]
    x_bar = win.shift * fns.F(first, win.u_prev) + (1 - win.shift) * x0
    if not ekf:
        return X_guess, x_bar, P0, Pi
    assert Qa is not None and Ra is not None
    nx, nu, nz = fns.nx, fns.nu, fns.nz
    sPi, sx, su, sm = (ca.SX.sym("Pi", nx, nx), ca.SX.sym("x", nx), ca.SX.sym("u", nu),
                       ca.SX.sym("m", nz))
    sQa, sRa = ca.SX.sym("Qa", nx, nx), ca.SX.sym("Ra", nz, nz)
    step = ca.Function("mhe_ekf_arrival", [sPi, sx, su, sm, sQa, sRa],
                       list(ekf_arrival_step(fns, sQa, sRa, sPi, sx, su, sm)))
    Pi_up, P_up = step(Pi, first, win.u_prev, win.m_prev, Qa, Ra)
    Pi_next = win.shift * Pi_up + (1 - win.shift) * Pi
    P = win.shift * P_up + (1 - win.shift) * P0
    return X_guess, x_bar, P, Pi_next
