"""Tyre–road friction (SPEC §1.1): slip, Magic Formula, the EV's p(λ) shape, Burckhardt, linear
lateral force, aligning moment, rolling resistance and a lookup-table tyre.

Every function works on CasADi expressions (SX/MX/DM) and on numpy arrays or floats alike, so a
model declares its dynamics once and the same formula is evaluated numerically in tests and
plots. Parameter sets are small pydantic classes with the thesis's defaults.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def _is_casadi(*args: Any) -> bool:
    return any(isinstance(a, _CASADI_TYPES) for a in args)


def _lib(*args: Any) -> Any:
    """The math module for these operands: casadi for symbolic/DM values, else numpy."""
    return ca if _is_casadi(*args) else np


class TyreParams(BaseModel):
    """Base of the parameter sets below: unknown fields are an error."""

    model_config = ConfigDict(extra="forbid")


# ---- slip with a low-speed guard ---------------------------------------------------------------
class SlipGuard(TyreParams):
    """Low-speed guard of the slip denominator.

    The denominator is ``smooth_max(v, v_min)`` with
    ``smooth_max(a, b) = (a + b + sqrt((a - b)^2 + eps^2)) / 2``: it is infinitely
    differentiable, never below ``v_min``, equal to ``v_min + eps/2`` at ``v = v_min`` and within
    ``eps^2 / (4 (v - v_min))`` of ``v`` above it (2.8e-5 m/s at 1 m/s with the defaults).
    ``eps = 0`` gives the hard ``max(v, v_min)``.
    """

    v_min: float = Field(default=0.1, gt=0, description="floor of the slip denominator [m/s]")
    eps: float = Field(default=0.01, ge=0, description="smoothing width of the floor [m/s]")


def guarded_speed(v: Any, guard: SlipGuard | None = None) -> Any:
    """``v`` floored smoothly at ``guard.v_min`` (see :class:`SlipGuard`); never zero."""
    g = guard or SlipGuard()
    lib = _lib(v)
    if g.eps == 0:
        return lib.fmax(v, g.v_min)
    return 0.5 * (v + g.v_min + lib.sqrt((v - g.v_min) ** 2 + g.eps**2))


def slip(omega: Any, v: Any, r: float, guard: SlipGuard | None = None) -> Any:
    """Longitudinal slip ``λ = (ω r − v) / v_g`` with ``v_g = guarded_speed(v)``.

    Traction > 0, braking < 0; finite for every ``v`` including 0 and negative values.
    """
    return (omega * r - v) / guarded_speed(v, guard)


def sideslip_angle(v_wx: Any, v_wy: Any, delta: Any, guard: SlipGuard | None = None) -> Any:
    """Tyre sideslip ``α = β − δ`` with ``β = atan(v_wy / v_wx)``; ``v_wx`` is floored like the
    slip denominator so that a stopped wheel gives a finite angle."""
    lib = _lib(v_wx, v_wy, delta)
    return lib.arctan(v_wy / guarded_speed(v_wx, guard)) - delta


# ---- longitudinal friction curves --------------------------------------------------------------
class MagicFormulaParams(TyreParams):
    """Pacejka Magic Formula for μx(λ). Defaults: thesis Table 10.1 (82 kPa, highest load)."""

    A: float = Field(default=2.1815, description="peak factor")
    B: float = Field(default=1.7245, description="shape factor")
    C: float = Field(default=11.6041, description="stiffness factor")
    D: float = Field(default=0.4738, description="curvature factor")
    S_H: float = Field(default=0.0034, description="horizontal shift of slip")
    S_V: float = Field(default=-0.2145, description="vertical shift of friction")


def magic_formula(lam: Any, p: MagicFormulaParams | None = None) -> Any:
    """``μx = A sin(B atan(C λ* − D (C λ* − atan(C λ*)))) + S_V`` with ``λ* = λ + S_H``."""
    p = p or MagicFormulaParams()
    lib = _lib(lam)
    cl = p.C * (lam + p.S_H)
    return p.A * lib.sin(p.B * lib.arctan(cl - p.D * (cl - lib.arctan(cl)))) + p.S_V


class EVShapeParams(TyreParams):
    """The EV model's normalised friction shape p(λ) (thesis Table 8.1)."""

    C2: float = Field(default=2.5, description="shape factor")
    C3: float = Field(default=6.0, description="stiffness factor")
    C4: float = Field(default=1.0, description="curvature factor")


def ev_shape(lam: Any, p: EVShapeParams | None = None) -> Any:
    """``p(λ) = sin(C2 atan(C3 λ − C4 (C3 λ − atan(C3 λ))))``; odd, p(0) = 0, p'(0) = C2 C3."""
    p = p or EVShapeParams()
    lib = _lib(lam)
    cl = p.C3 * lam
    # (1 − C4) cl + C4 atan(cl) = cl − C4 (cl − atan(cl)), without the cancellation and, at
    # the default C4 = 1, with no operation beyond atan(cl)
    return lib.sin(p.C2 * lib.arctan((1 - p.C4) * cl + p.C4 * lib.arctan(cl)))


# Burckhardt (1993) surfaces as tabulated by Kiencke & Nielsen, "Automotive Control Systems".
BURCKHARDT_SURFACES: dict[str, tuple[float, float, float]] = {
    "dry_asphalt": (1.2801, 23.99, 0.52),
    "wet_asphalt": (0.857, 33.822, 0.347),
    "dry_concrete": (1.1973, 25.168, 0.5373),
    "dry_cobblestone": (1.3713, 6.4565, 0.6691),
    "wet_cobblestone": (0.4004, 33.708, 0.1204),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}


class BurckhardtParams(TyreParams):
    """Burckhardt friction curve. Defaults: dry asphalt (thesis §7, SPEC §1.1)."""

    theta1: float = Field(default=1.2801, description="friction level")
    theta2: float = Field(default=23.99, description="rise rate")
    theta3: float = Field(default=0.52, description="linear decay beyond the peak")
    lam_sat: float = Field(default=1.0, gt=0,
                           description="|λ| beyond which μ is held at μ(±lam_sat)")

    @classmethod
    def surface(cls, name: str) -> BurckhardtParams:
        """Literature parameters of a named surface (``BURCKHARDT_SURFACES``)."""
        if name not in BURCKHARDT_SURFACES:
            raise ValueError(f"surface: unknown Burckhardt surface {name!r}; "
                             f"known: {sorted(BURCKHARDT_SURFACES)}")
        t1, t2, t3 = BURCKHARDT_SURFACES[name]
        return cls(theta1=t1, theta2=t2, theta3=t3, lam_sat=1.0)


def burckhardt(lam: Any, p: BurckhardtParams | None = None) -> Any:
    """``μ(λ) = θ1 (1 − exp(−θ2 λ)) − θ3 λ`` for 0 ≤ λ ≤ lam_sat, extended as an odd function
    (``μ(−λ) = −μ(λ)``) so braking gives the mirrored force instead of the exponential blow-up
    of the raw formula (the extension is C¹ at λ = 0), and held constant beyond |λ| = lam_sat.

    Burckhardt's curve is fitted on slip in [0, 1]; with the traction slip (ωr − v)/v, λ grows
    without bound when a wheel spins up from rest, and the linear term would turn the friction
    negative for λ > 2.5 (dry asphalt) and drive the simulation unstable, hence the hold."""
    p = p or BurckhardtParams()
    if not _is_casadi(lam):
        a = np.minimum(np.abs(lam), p.lam_sat)
        return np.sign(lam) * (p.theta1 * (1 - np.exp(-p.theta2 * a)) - p.theta3 * a)
    a = ca.fmin(ca.fmax(lam, -p.lam_sat), p.lam_sat)
    # branch on the sign instead of sign(λ)·f(|λ|): AD of the latter gives slope 0 at λ = 0
    rise = ca.if_else(a >= 0, 1 - ca.exp(-p.theta2 * a), ca.exp(p.theta2 * a) - 1)
    return p.theta1 * rise - p.theta3 * a


def burckhardt_peak(p: BurckhardtParams | None = None) -> tuple[float, float]:
    """Closed-form peak ``(λmax, μmax)`` of the Burckhardt curve for λ ≥ 0; ``lam_sat`` when
    the curve still rises there (e.g. ice, θ3 = 0)."""
    p = p or BurckhardtParams()
    lam = p.lam_sat
    if p.theta3 > 0:
        lam = min(lam, float(np.log(p.theta1 * p.theta2 / p.theta3) / p.theta2))
    return lam, float(burckhardt(lam, p))


# ---- lateral force, aligning moment, rolling resistance ----------------------------------------
class LateralTyreParams(TyreParams):
    """Linear (small-angle) lateral tyre model. Defaults: thesis Table 10.1."""

    C_alpha: float = Field(default=33.7928,
                           description="normalised cornering stiffness Cα* [1/rad]")
    S_Hy: float = Field(default=-0.0056, description="horizontal shift of sideslip [rad]")
    S_Vy: float = Field(default=-0.0756, description="vertical shift of normalised lateral force")
    a_y: float = Field(default=0.0143, description="pneumatic trail: M_z = a_y F_y [m]")


def lateral_force(alpha: Any, F_z: Any, p: LateralTyreParams | None = None) -> Any:
    """``F_y = −(Cα* (α + S_Hy) + S_Vy) F_z`` [N]."""
    p = p or LateralTyreParams()
    return -(p.C_alpha * (alpha + p.S_Hy) + p.S_Vy) * F_z


def aligning_moment(F_y: Any, p: LateralTyreParams | None = None) -> Any:
    """``M_z = a_y F_y`` [N m]."""
    p = p or LateralTyreParams()
    return p.a_y * F_y


def rolling_resistance_moment(F_z: Any, r: float, f_R: float = 0.01) -> Any:
    """``M_y = f_R r F_z`` [N m]: the moment opposing wheel spin."""
    return f_R * r * F_z


# ---- lookup-table tyre -------------------------------------------------------------------------
class LookupTableTyre:
    """Tyre forces interpolated on a grid of (λ, α, F_z) with ``casadi.interpolant``.

    ``Fx``, ``Fy``, ``Mz`` are arrays of shape ``(len(lam), len(alpha), len(Fz))``. The result is
    a CasADi function, so it sits in the same SX/MX graphs as the formula tyres and is
    differentiable (piecewise-linear for ``"linear"``, C² for ``"bspline"``, which needs at least
    four grid points per axis). Outside the grid, values are extrapolated by the interpolant.
    """

    def __init__(self, lam: Sequence[float] | np.ndarray, alpha: Sequence[float] | np.ndarray,
                 Fz: Sequence[float] | np.ndarray,
                 Fx: np.ndarray, Fy: np.ndarray, Mz: np.ndarray,
                 method: Literal["linear", "bspline"] = "linear") -> None:
        grid = [np.asarray(g, dtype=float) for g in (lam, alpha, Fz)]
        shape = tuple(len(g) for g in grid)
        for gname, g in zip(("lam", "alpha", "Fz"), grid, strict=True):
            if g.ndim != 1 or len(g) < 2 or not np.all(np.diff(g) > 0):
                raise ValueError(f"{gname}: grid must be 1-D, strictly increasing, ≥ 2 points")
        if method not in ("linear", "bspline"):
            raise ValueError(f"method: must be 'linear' or 'bspline', got {method!r}")
        if method == "bspline" and min(shape) < 4:
            raise ValueError("method: 'bspline' needs at least 4 grid points on every axis")
        tables = {}
        for fname, arr in (("Fx", Fx), ("Fy", Fy), ("Mz", Mz)):
            a = np.asarray(arr, dtype=float)
            if a.shape != shape:
                raise ValueError(f"{fname}: shape {a.shape} does not match the grid {shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{fname}: contains non-finite values")
            # casadi wants the first grid dimension to vary fastest (Fortran order)
            tables[fname] = ca.interpolant(f"tyre_{fname}", method, [g.tolist() for g in grid],
                                           a.ravel(order="F").tolist())
        self.grid = grid
        self.method = method
        self._tables = tables

    @classmethod
    def from_samples(cls, lam: np.ndarray, alpha: np.ndarray, Fz: np.ndarray,
                     Fx: np.ndarray, Fy: np.ndarray, Mz: np.ndarray, *,
                     lam_grid: Sequence[float], alpha_grid: Sequence[float],
                     fz_grid: Sequence[float],
                     method: Literal["linear", "bspline"] = "linear") -> LookupTableTyre:
        """Grid scattered test-rig samples, then build the table.

        Grid values are linear (Delaunay) interpolants of the samples in coordinates scaled
        to the grid's extent, and the nearest sample outside the samples' convex hull (test
        data cover only some slip-angle and load planes; the table says so by being flat
        there, not by extrapolating)."""
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

        pts = np.column_stack([np.asarray(a, dtype=float).ravel() for a in (lam, alpha, Fz)])
        n = pts.shape[0]
        vals = {}
        for fname, arr in (("Fx", Fx), ("Fy", Fy), ("Mz", Mz)):
            a = np.asarray(arr, dtype=float).ravel()
            if a.size != n:
                raise ValueError(f"{fname}: {a.size} samples, expected {n}")
            vals[fname] = a
        keep = np.all(np.isfinite(pts), axis=1)
        for a in vals.values():
            keep &= np.isfinite(a)
        if keep.sum() < 4:
            raise ValueError("lam/alpha/Fz: need at least 4 finite samples")
        grids = [np.asarray(g, dtype=float) for g in (lam_grid, alpha_grid, fz_grid)]
        lo = np.array([g.min() for g in grids])
        span = np.array([max(g.max() - g.min(), 1e-12) for g in grids])
        P = (pts[keep] - lo) / span
        G = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, 3)
        Q = (G - lo) / span
        shape = tuple(len(g) for g in grids)
        V = np.column_stack([vals[k][keep] for k in ("Fx", "Fy", "Mz")])
        lin = LinearNDInterpolator(P, V)(Q)  # one triangulation for the three channels
        near = NearestNDInterpolator(P, V)(Q)
        out = np.where(np.isfinite(lin), lin, near)
        tables = {k: out[:, j].reshape(shape) for j, k in enumerate(("Fx", "Fy", "Mz"))}
        return cls(grids[0], grids[1], grids[2], tables["Fx"], tables["Fy"], tables["Mz"],
                   method=method)

    def __call__(self, lam: Any, alpha: Any, F_z: Any) -> tuple[Any, Any, Any]:
        """``(F_x, F_y, M_z)``: scalar CasADi expressions (SX/MX) give expressions, floats give
        floats, equal-length numpy arrays give arrays (evaluated point by point)."""
        if not _is_casadi(lam, alpha, F_z):
            pts = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lam, alpha, F_z)))
            shape = pts[0].shape
            flat = np.vstack([a.ravel() for a in pts])
            vals = [np.asarray(self._tables[k].map(flat.shape[1])(flat)).reshape(shape)
                    for k in ("Fx", "Fy", "Mz")]
            if not shape:
                return float(vals[0]), float(vals[1]), float(vals[2])
            return vals[0], vals[1], vals[2]
        arg = ca.vertcat(lam, alpha, F_z)
        fx, fy, mz = (self._tables[k](arg) for k in ("Fx", "Fy", "Mz"))
        return fx, fy, mz

    def function(self) -> ca.Function:
        """``tyre(lam, alpha, Fz) -> (Fx, Fy, Mz)`` as one CasADi function."""
        lam, alpha, fz = ca.SX.sym("lam"), ca.SX.sym("alpha"), ca.SX.sym("Fz")
        fx, fy, mz = self(lam, alpha, fz)
        return ca.Function("lookup_tyre", [lam, alpha, fz], [fx, fy, mz],
                           ["lam", "alpha", "Fz"], ["Fx", "Fy", "Mz"])
