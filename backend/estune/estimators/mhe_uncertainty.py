"""Uncertainty of the MHE estimate and the outlier gate built on it (every solver path).

**Standard deviation (``Trace.x_std``).** The covariance of the current estimate x̂_k (the last
window slot) is the last-state block of the inverse of the window's Gauss–Newton KKT matrix
(``JᵀWJ`` with the arrival weight P, the measurement weight Q and, with process-noise terms,
their weight W; dynamics as constraints), linearised at the window's solution. That block is
computed without forming the KKT matrix, by the equivalent Kalman-filter recursion along the
window: start from the arrival covariance P⁻¹ at slot 0, update with each slot's masked
output Jacobian and Q⁻¹, predict with the slot's transition Jacobian (plus W⁻¹ with noise
terms). The ``gn`` path has the condensed Hessian H of its last iteration at hand and uses
``M_N H⁻¹ M_Nᵀ`` (M_N = ∂x_N/∂x_0), the same block for exact dynamics. For a linear model
with Gaussian noise, Q = R⁻¹ and ``arrival: ekf`` this is the Kalman filter's covariance.
The weights are read as inverse covariances; with other weights x_std is only a relative
measure. Active bounds are ignored (the unconstrained covariance).

**Outlier gate (``outlier_gate``).** Before sample k enters the window, each channel's squared
innovation against the prediction from x̂_{k−1} is normalised by its variance
``S = C (A P_{k−1} Aᵀ + Q_p) Cᵀ + Q⁻¹`` (P_{k−1} the covariance above, Q_p the process noise:
``arrival_Q``, else W⁻¹, else 0). A channel with ``ν²/S_ii > outlier_gate`` (a χ²(1) quantile,
e.g. 10.8 for 0.1 %) is treated as missing in every window that holds the sample, and the
sample is flagged ``OUTLIER``.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .arrival import scaled_inverse
from .mhe_problem import ModelFunctions, WindowSymbols


def gate_function(fns: ModelFunctions) -> ca.Function:
    """``(x_prev, u_prev, act, P_prev, z, u, m, R, Qp, gate) -> (keep, P_pred, S_diag, nu)``.

    The prediction of sample k from x̂_{k−1} with u_{k−1} (identity when ``act`` is 0: the
    first sample), the output with sample k's own input u,
    its covariance, and per channel: keep = 1 unless the normalised squared innovation of a
    present channel (mask m) exceeds ``gate``. ``gate = inf`` turns the gate off."""
    nx, nu, nz = fns.nx, fns.nu, fns.nz
    x, u, uz = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("uz", nu)
    act = ca.SX.sym("act")
    Pp = ca.SX.sym("P", nx, nx)
    z, m = ca.SX.sym("z", nz), ca.SX.sym("m", nz)
    R, Qp = ca.SX.sym("R", nz, nz), ca.SX.sym("Qp", nx, nx)
    gate = ca.SX.sym("gate")
    x_next, A_s = fns.FA(x, u)
    A = act * A_s + (1 - act) * ca.DM.eye(nx)
    x_pred = act * x_next + (1 - act) * x
    P_pred = A @ Pp @ A.T + act * Qp
    P_pred = 0.5 * (P_pred + P_pred.T)
    z_hat, C = fns.HC(x_pred, uz)
    S = ca.diag(C @ P_pred @ C.T + R)
    nu_ = m * (z - z_hat)
    keep = ca.if_else(nu_**2 <= gate * S, 1, 0)
    keep = m * keep + (1 - m)  # missing channels are not outliers
    return ca.Function("mhe_gate", [x, u, act, Pp, z, uz, m, R, Qp, gate],
                       [keep, P_pred, S, nu_], {"cse": True})


def gated_row(win: WindowSymbols, hist: Any, keep: Any) -> Any:
    """The window row with the gate applied: slot masks times the keep flags of their samples.
    ``hist`` (nz×(N+1)) holds the flags of samples k−N−1 … k−1, ``keep`` those of sample k."""
    N = win.N
    flags = ca.horzcat(hist[:, 1:], keep) if N > 0 else keep
    M = win.M * flags
    Zf = ca.reshape(win.Z, -1, 1)
    Uf = ca.reshape(win.U, -1, 1)
    return ca.vertcat(Zf, ca.reshape(M, -1, 1), Uf, win.act, win.u_prev,
                      win.m_prev * hist[:, 0], win.z_prev, win.shift)


def window_covariance(fns: ModelFunctions, N: int) -> ca.Function:
    """``(X, row, P, R, Wi) -> Σ_N``: the covariance of the last window state by the Kalman
    recursion along the solved window X (see the module docstring). ``Wi`` = W⁻¹ (zeros for
    exact dynamics); padding slots are the identity with no noise."""
    nx, nz = fns.nx, fns.nz
    win = WindowSymbols(N, nx, fns.nu, nz)
    X = ca.SX.sym("X", nx, N + 1)
    P = ca.SX.sym("P", nx, nx)
    R = ca.SX.sym("R", nz, nz)
    Wi = ca.SX.sym("Wi", nx, nx)
    Sig = scaled_inverse(P, fns.d)
    eye = ca.DM.eye(nx)
    for s in range(N + 1):
        C = fns.C(X[:, s], win.U[:, s]) * ca.repmat(win.M[:, s], 1, nx)
        Sm = C @ Sig @ C.T + R
        K = Sig @ C.T @ ca.inv(Sm)
        ImKC = eye - K @ C
        Sig = ImKC @ Sig @ ImKC.T + K @ R @ K.T  # Joseph form
        if s < N:
            a = win.act[s]
            A = a * fns.A(X[:, s], win.U[:, s]) + (1 - a) * eye
            Sig = A @ Sig @ A.T + a * Wi
        Sig = 0.5 * (Sig + Sig.T)
    return ca.Function("mhe_window_cov", [X, win.vec, P, R, Wi], [Sig], {"cse": True})


def std_of(cov: np.ndarray) -> np.ndarray:
    """Standard deviations from covariance diagonals (negative rounding noise → 0)."""
    return np.sqrt(np.maximum(np.asarray(cov), 0.0))


def mask_sample(rows: np.ndarray, k: int, keep: np.ndarray, N: int, nz: int,
                nu: int) -> None:
    """Treat the gated channels of sample k as missing in every window row that holds it
    (windows k … k+N at slot N − (j − k), and window k+N+1 as the sample leaving it)."""
    drop = np.flatnonzero(np.asarray(keep).ravel() < 0.5)
    if drop.size == 0:
        return
    T = rows.shape[0]
    m_off = nz * (N + 1)
    for j in range(k, min(k + N + 1, T)):
        s = N - (j - k)
        rows[j, m_off + s * nz + drop] = 0.0
    j = k + N + 1
    if j < T:
        prev_off = 2 * nz * (N + 1) + nu * (N + 1) + N + nu
        rows[j, prev_off + drop] = 0.0
