"""The HMPC's static relation (SPEC §3, thesis eqs. 10-2, 10-3): body forces → wheel commands.

Per wheel, the desired body-frame forces (F_x^d, F_y^d) are produced by a wheel-frame
longitudinal force F_wx and a steering angle δ, with the lateral tyre force a function of δ:

    F_wx cos δ − F_wy(δ) sin δ = F_x^d
    F_wx sin δ + F_wy(δ) cos δ = F_y^d,       F_wy(δ) = −(Cα* (β − δ + S_Hy) + S_Vy) F_z

(the plus in the second row is the SPEC's erratum of the thesis's eq. 10-2: the rotation of
eq. 3-19). Rotating back, F_wx = F_x^d cos δ + F_y^d sin δ and δ solves the scalar equation
−F_x^d sin δ + F_y^d cos δ − F_wy(δ) = 0, strictly decreasing in δ whenever Cα* F_z exceeds
the force magnitude (always, for real tyres), so Newton's method finds its unique root.
The wheel force is then turned into a slip on the **stable branch** of the friction curve,
λ ∈ [λmin, λmax] between the curve's minimum and maximum, and into the wheel-speed reference
ω^d = v_wx (1 + λ^d) / r.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from estune.models.tyres import LateralTyreParams, lateral_force


class StableBranch:
    """Inverse of a friction curve μ(λ) on its stable (monotone) branch [λmin, λmax].

    The peak λmax > 0 and the trough λmin < 0 are found numerically (dense grid, then a
    bounded scalar search); the inverse interpolates a dense monotone table of the branch
    (4001 points: the interpolation error in λ is below 1e-8 away from the peak)."""

    def __init__(self, mu: Callable[[Any], Any], lam_range: tuple[float, float] = (-0.6, 0.6),
                 points: int = 4001) -> None:
        lo, hi = lam_range
        if not lo < 0 < hi:
            raise ValueError("lam_range: must contain 0")
        self.mu = mu
        grid = np.linspace(lo, hi, 12001)
        vals = np.asarray(mu(grid), dtype=float)
        self.lam_max = self._refine(grid, vals, maximise=True)
        self.lam_min = self._refine(grid, vals, maximise=False)
        self.mu_max = float(mu(self.lam_max))
        self.mu_min = float(mu(self.lam_min))
        lam = np.linspace(self.lam_min, self.lam_max, points)
        m = np.asarray(mu(lam), dtype=float)
        if not np.all(np.diff(m) > 0):
            raise ValueError("mu: the curve is not strictly increasing between its trough "
                             "and its peak")
        self._lam, self._mu = lam, m

    def _refine(self, grid: np.ndarray, vals: np.ndarray, maximise: bool) -> float:
        side = grid > 0 if maximise else grid < 0
        g, v = grid[side], vals[side]
        j = int(np.argmax(v) if maximise else np.argmin(v))
        a, b = g[max(j - 1, 0)], g[min(j + 1, len(g) - 1)]
        sgn = -1.0 if maximise else 1.0
        res = minimize_scalar(lambda x: sgn * float(self.mu(x)), bounds=(a, b),
                              method="bounded", options={"xatol": 1e-10})
        return float(res.x)

    def __call__(self, mu_d: Any) -> Any:
        """λ^d with μ(λ^d) = μ^d, saturated at the branch ends (λmin, λmax)."""
        out = np.interp(np.clip(mu_d, self.mu_min, self.mu_max), self._mu, self._lam)
        return float(out) if np.ndim(out) == 0 else out


def wheel_commands(Fx_d: Any, Fy_d: Any, beta: Any, F_z: Any,
                   lat: LateralTyreParams | None = None, iters: int = 20,
                   tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """(F_wx, δ) producing body forces (F_x^d, F_y^d) at wheel attack angle β and load F_z.

    Vectorised over equal-shape arrays; Newton's method from the small-angle solution."""
    p = lat or LateralTyreParams()
    Fx, Fy, b, fz = np.broadcast_arrays(*(np.asarray(a, dtype=float)
                                          for a in (Fx_d, Fy_d, beta, F_z)))
    c = p.C_alpha * fz
    if np.any(c <= np.hypot(Fx, Fy)):
        raise ValueError("F_z: cornering stiffness Cα* F_z must exceed the force magnitude")
    # F_wy(δ) = c (δ − β − S_Hy) − S_Vy F_z
    delta = b + p.S_Hy + (Fy + p.S_Vy * fz) / c
    for _ in range(iters):
        s, co = np.sin(delta), np.cos(delta)
        g = -Fx * s + Fy * co - (c * (delta - b - p.S_Hy) - p.S_Vy * fz)
        dg = -Fx * co - Fy * s - c
        step = g / dg
        delta = delta - step
        if np.all(np.abs(step) < tol):
            break
    F_wx = Fx * np.cos(delta) + Fy * np.sin(delta)
    return F_wx, delta


def body_forces(F_wx: Any, delta: Any, beta: Any, F_z: Any,
                lat: LateralTyreParams | None = None) -> tuple[Any, Any]:
    """Forward relation: body-frame (F_x, F_y) of a wheel with force F_wx, steer δ (eq. 3-18/19,
    lateral force of eq. 3-10 at α = β − δ)."""
    p = lat or LateralTyreParams()
    F_wy = lateral_force(np.asarray(beta) - np.asarray(delta), F_z, p)
    c, s = np.cos(delta), np.sin(delta)
    return F_wx * c - F_wy * s, F_wx * s + F_wy * c


def wheel_speed_reference(F_wx: Any, F_z: Any, v_wx: Any, r: float,
                          branch: StableBranch) -> tuple[Any, Any]:
    """(ω^d, λ^d): slip on the stable branch for μ^d = F_wx / F_z, ω^d = v_wx (1 + λ^d) / r."""
    lam = branch(np.asarray(F_wx, dtype=float) / np.asarray(F_z, dtype=float))
    return np.asarray(v_wx) * (1 + lam) / r, lam
