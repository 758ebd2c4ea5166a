"""Window layout and model functions shared by every MHE solver path.

A window at sample k has N+1 *slots*; slot s holds sample ``j = k − N + s``. Before the window
is full (k < N) the slots with j < 0 are inactive: their measurements are masked and their
transition is the identity, so the arrival prior at slot 0 lands on sample 0 unchanged. This
gives the growing window of the thesis with ONE problem of fixed size, built once.

Per-sample window data is one flat row (the "static" parameters), in this order:
``Z (nz×(N+1)), M (nz×(N+1)), U (nu×(N+1)), active (N), u_prev (nu), m_prev (nz), z_prev (nz),
shift (1)``.
``u_prev``/``m_prev``/``z_prev`` belong to the sample that just left the window (k − N − 1)
(the EKF arrival updates its prior with that measurement); ``shift`` is
1 once there is such a sample (k ≥ N + 1), which switches the arrival prior from the initial
estimate to the prediction from the previous window.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from ..models.base import Model


@dataclass
class ModelFunctions:
    """The model's discrete functions and their Jacobians, plus scaling and bounds."""

    model: Model

    @property
    def nx(self) -> int:
        return self.model.nx

    @property
    def nu(self) -> int:
        return self.model.nu

    @property
    def nz(self) -> int:
        return self.model.nz

    @cached_property
    def F(self) -> ca.Function:
        return self.model.F

    @cached_property
    def H(self) -> ca.Function:
        return self.model.H

    @cached_property
    def FA(self) -> ca.Function:
        """``(x, u) -> (F(x, u), ∂F/∂x)`` in one call. For the base RK4 transition the
        Jacobian comes from the RK4 variational equations (``ekf.transition_and_jacobian``),
        which with common subexpressions merged takes about half the operations of AD of the
        unrolled sub-steps plus a separate F (EV model, 10 sub-steps: 17.6k vs 35k)."""
        from .ekf import transition_and_jacobian

        x, u = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu)
        x_next, A = transition_and_jacobian(self.model, x, u)
        return ca.Function("FA", [x, u], [x_next, A], {"cse": True})

    @cached_property
    def A(self) -> ca.Function:
        x, u = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu)
        return ca.Function("A", [x, u], [self.FA(x, u)[1]], {"cse": True})

    @cached_property
    def HC(self) -> ca.Function:
        """``(x, u) -> (h(x, u), ∂h/∂x)`` in one call."""
        x, u = self.model.symbols
        h = self.model.H(x, u)
        return ca.Function("HC", [x, u], [h, ca.jacobian(h, x)], {"cse": True})

    @cached_property
    def C(self) -> ca.Function:
        x, u = self.model.symbols
        return ca.Function("C", [x, u], [ca.jacobian(self.model.H(x, u), x)])

    @cached_property
    def d(self) -> np.ndarray:
        """Nominal magnitudes of the states: the scaling of every solver path."""
        d = np.abs(self.model.x_nominal)
        return np.where(d > 0, d, 1.0)

    @property
    def lower(self) -> np.ndarray:
        return self.model.x_lower

    @property
    def upper(self) -> np.ndarray:
        return self.model.x_upper


class WindowSymbols:
    """One symbolic window data row (see the module docstring for the layout) and named views
    into it. ``sym`` is ``ca.SX`` (inlined expressions) or ``ca.MX`` (graphs of calls);
    ``row`` gives views into an existing expression instead of a new symbol."""

    def __init__(self, N: int, nx: int, nu: int, nz: int, sym: Any = ca.SX,
                 row: Any = None) -> None:
        self.N, self.nx, self.nu, self.nz = N, nx, nu, nz
        size = 2 * nz * (N + 1) + nu * (N + 1) + N + nu + 2 * nz + 1
        self.row = sym.sym("row", size) if row is None else row
        o = 0

        def take(n: int) -> Any:
            nonlocal o
            v = self.row[o:o + n]
            o += n
            return v

        self.Z = ca.reshape(take(nz * (N + 1)), nz, N + 1)
        self.M = ca.reshape(take(nz * (N + 1)), nz, N + 1)
        self.U = ca.reshape(take(nu * (N + 1)), nu, N + 1)
        self.act = take(N)
        self.u_prev = take(nu)
        self.m_prev = take(nz)
        self.z_prev = take(nz)
        self.shift = take(1)

    @property
    def vec(self) -> Any:
        return self.row

    @property
    def size(self) -> int:
        return int(self.row.numel())


def transition(fns: ModelFunctions, x: ca.SX, u: ca.SX, active: ca.SX) -> ca.SX:
    """Slot transition: the model step when active, the identity for padding slots."""
    return active * fns.F(x, u) + (1 - active) * x


def measurement_error(fns: ModelFunctions, w: ca.SX, s: int, win: WindowSymbols) -> ca.SX:
    """Masked output error ``m ⊙ (z − h(w, u))`` of slot s."""
    return win.M[:, s] * (win.Z[:, s] - fns.H(w, win.U[:, s]))


def window_rows(U: np.ndarray, Z: np.ndarray, N: int) -> np.ndarray:
    """The static parameter row of every sample's window, shape (T, size).

    NaN/Inf measurements are masked (value 0, mask 0); samples before the record are inactive.
    """
    T, nu = U.shape
    nz = Z.shape[1]
    mask = np.isfinite(Z).astype(float)
    Zc = np.where(mask > 0, Z, 0.0)
    pad = N + 1
    Up = np.vstack([np.zeros((pad, nu)), U])
    Zp = np.vstack([np.zeros((pad, nz)), Zc])
    Mp = np.vstack([np.zeros((pad, nz)), mask])
    # padded row r holds sample r - pad; window k needs samples k-N-1 .. k = rows k .. k+N+1
    idx = np.arange(T)[:, None] + np.arange(N + 2)[None, :]
    Uw, Zw, Mw = Up[idx], Zp[idx], Mp[idx]  # (T, N+2, n)
    sample = np.arange(T)[:, None] - N - 1 + np.arange(N + 2)[None, :]
    act = (sample[:, 1:N + 1] >= 0).astype(float)  # transition slot s -> s+1 uses u of slot s
    shift = (sample[:, 0] >= 0).astype(float)[:, None]
    return np.hstack([
        Zw[:, 1:].reshape(T, -1), Mw[:, 1:].reshape(T, -1), Uw[:, 1:].reshape(T, -1), act,
        Uw[:, 0], Mw[:, 0], Zw[:, 0], shift,
    ])
