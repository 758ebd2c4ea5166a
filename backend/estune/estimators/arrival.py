"""Arrival cost of the moving-horizon estimator.

The arrival term ``‖x̂_{k−N} − x̄_{k−N}‖²_P`` summarises the data that left the window.

- ``arrival: fixed`` (the thesis): the prior is the prediction ``x̄_{k−N} = F(x̂_{k−N−1|k−1},
  u_{k−N−1})`` from the first state of the previous window (its smoothed estimate), weighted
  by the fixed ρ or P.
- ``arrival: ekf``: the weight ``P = Π⁻¹`` from an EKF covariance recursion along the samples
  that leave the window (one update with the measurement that just left, one prediction per
  sample, Jacobians at the MHE's smoothed estimate of that sample); the prior mean as with
  ``fixed`` (the prediction from the previous window's smoothed estimate). That counts the
  window's data twice (in the prior mean and again in the window): not the Kalman filter for a
  linear model, and its x_std is optimistic.
- ``arrival: ekf_filtered``: prior mean and weight both carried by that EKF (the update also
  moves the mean, linearised about the smoothed estimate), so ``x̄`` and ``Π`` are the
  filter's prediction of sample k−N from z_0 … z_{k−N−1} and no measurement counts twice.
  For a linear model with Gaussian noise (Q = R⁻¹, ``arrival_Q`` the process noise, exact
  dynamics or W = arrival_Q⁻¹) the MHE estimate and its covariance are the Kalman filter's
  (``tests/backend/test_mhe_uncertainty.py``); its x_std covers the truth ≈ 95 % of the time
  on the simulated battery with ``arrival_Q`` sized to the parameter drift.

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


def ekf_arrival_step(fns: ModelFunctions, Qa: Any, Ra: Any, Pi: Any, xa: Any,
                     x: Any, u: Any, m: Any, z: Any) -> tuple[Any, Any, Any]:
    """One EKF update of the prior ``(xa, Π)`` of sample j with its measurement z (mask ``m``:
    1 = present), then one prediction to sample j+1, linearised at the smoothed estimate
    ``x`` of sample j.

    Returns ``(Π_next, P_next, x̄_next)`` where ``P_next = Π_next⁻¹`` is the new arrival
    weight. Masked channels get zero rows in the output Jacobian, so they carry no
    information.
    """
    nx = fns.nx
    h, C0 = fns.HC(x, u)
    C = C0 * ca.repmat(m, 1, nx)
    S = C @ Pi @ C.T + Ra
    K = Pi @ C.T @ ca.inv(S)
    ImKC = ca.DM.eye(nx) - K @ C
    Pu = ImKC @ Pi @ ImKC.T + K @ Ra @ K.T  # Joseph form: stays PD with rounding
    x_up = xa + K @ (m * (z - h) - C @ (xa - x))  # innovation linearised about x
    x_next, A = fns.FA(x, u)
    x_bar = x_next + A @ (x_up - x)
    Pn = A @ Pu @ A.T + Qa
    Pn = 0.5 * (Pn + Pn.T)
    return Pn, scaled_inverse(Pn, fns.d), x_bar


def window_prior(fns: ModelFunctions, win: WindowSymbols, X_prev: Any, Pi: Any,
                 x0: Any, P0: Any, ekf: bool, Qa: Any = None, Ra: Any = None,
                 xa: Any = None, smoothed_mean: bool = True) -> tuple[Any, Any, Any, Any]:
    """Warm start, arrival prior and arrival weight of the window at sample k, from the
    previous window's solution ``X_prev`` (nx×(N+1)) and, for the EKF arrival, the previous
    window's prior ``(xa, Π)``.

    Returns ``(X_guess, x_bar, P, Π_next)``: the previous solution shifted by one slot with
    the model prediction appended; the arrival prior (see the module docstring; the initial
    estimate ``x0`` while the window grows); the arrival weight, fixed ``P0`` or the EKF
    recursion's inverse covariance. ``x_bar`` is also the ``xa`` of the next sample.
    """
    N = win.N
    last = transition(fns, X_prev[:, N], win.U[:, N - 1], win.act[N - 1]) if N > 0 \
        else X_prev[:, N]
    X_guess = ca.horzcat(X_prev[:, 1:], last) if N > 0 else last
    first = X_prev[:, 0]
    smoothed = win.shift * fns.F(first, win.u_prev) + (1 - win.shift) * x0
    if not ekf:
        return X_guess, smoothed, P0, Pi
    assert Qa is not None and Ra is not None and xa is not None
    nx, nu, nz = fns.nx, fns.nu, fns.nz
    sPi, sxa, sx, su, sm, sz = (ca.SX.sym("Pi", nx, nx), ca.SX.sym("xa", nx),
                                ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("m", nz),
                                ca.SX.sym("z", nz))
    sQa, sRa = ca.SX.sym("Qa", nx, nx), ca.SX.sym("Ra", nz, nz)
    step = ca.Function("mhe_ekf_arrival", [sPi, sxa, sx, su, sm, sz, sQa, sRa],
                       list(ekf_arrival_step(fns, sQa, sRa, sPi, sxa, sx, su, sm, sz)),
                       {"cse": True})
    Pi_up, P_up, xb_up = step(Pi, xa, first, win.u_prev, win.m_prev, win.z_prev, Qa, Ra)
    Pi_next = win.shift * Pi_up + (1 - win.shift) * Pi
    P = win.shift * P_up + (1 - win.shift) * P0
    x_bar = smoothed if smoothed_mean else win.shift * xb_up + (1 - win.shift) * x0
    return X_guess, x_bar, P, Pi_next
