"""Unscented Kalman filter, compiled: one symbolic step looped by CasADi over the whole record.

Sigma points ``x ± sqrt(c)·(columns of L)`` with ``L Lᵀ = P`` (Cholesky of the symmetrised P):

- ``"julier"`` (thesis, eq. 4-20 … 4-35): ``c = n + κ``, weights ``1/(2c)`` and a centre point
  of weight ``κ/c``; the thesis uses κ = 0, i.e. 2n equal-weight points (no centre point).
- ``"merwe"`` (scaled): ``λ = α²(n + κ) − n``, ``c = n + λ``, ``Wm0 = λ/c``,
  ``Wc0 = λ/c + 1 − α² + β``, the others ``1/(2c)``.

Predict: propagate the points of (x̂, P) through F, mean and covariance ``+ Q``, clip the mean;
update: draw new points from the prediction (thesis step 5; filterpy does the same), pass them
through **h** (the thesis's step 6 writes f: erratum), ``S = P_z + R``, ``K = P_xz S⁻¹``,
``x̂ = x̄ + K ν`` clipped, ``P = P̄ − K S Kᵀ`` symmetrised. The Joseph form needs a measurement
Jacobian the UKF does not have, so ``covariance_update`` only accepts "symmetrised" here.
A covariance whose Cholesky factorisation fails is repaired to its floored diagonal (NOT_PD).
State bounds act as in the EKF: they clip the estimate after predict and after update, never
the points fed to h. The EKF linearises h at the clipped prediction, i.e. uses h's extension
beyond the bounds; the UKF likewise passes sigma points that lie outside the bounds through h
unclipped (clipping them would bias z̄ and P_xz: on a linear model the UKF would no longer be
the Kalman filter, ``tests/backend/test_bounds_in_h.py``). Models must therefore define h a
little outside their bounds (the battery OCV extends smoothly beyond SOC [0, 1]).
α, β, κ are inputs of the compiled step: changing them does not recompile (except switching
Julier's κ between 0 and non-zero, which adds or removes the centre point).
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
import numpy as np

from .base import Status, Trace
from .capabilities import Capabilities
from .fields import setting
from .kalman import (
    FilterConfig,
    all_finite,
    chol_checked,
    clip,
    finish_step,
    gain_and_nis,
    measurement_mask,
    run_filter,
    split_data,
    step_covariances,
    step_function,
    step_symbols,
    symmetrise,
)


class Config(FilterConfig):
    """Unscented Kalman filter (Julier or scaled Merwe sigma points, compiled loop)."""

    estimator: Literal["ukf"] = "ukf"
    covariance_update: Literal["symmetrised"] = setting(  # type: ignore[assignment]
        "symmetrised", kind="choice", advanced=True,
        description="covariance update: the UKF's is the symmetrised form only")
    sigma_points: Literal["julier", "merwe"] = setting(
        "julier", kind="choice",
        description="sigma-point set: Julier (κ only) or the scaled Merwe set (α, β, κ)")
    alpha: float = setting(0.1, gt=0, kind="scalar", range=(1e-3, 1.0), scale="log",
                           description="Merwe spread α (0 < α ≤ 1 typical)")
    beta: float = setting(2.0, kind="scalar", range=(0.0, 4.0), scale="linear",
                          description="Merwe prior-knowledge β (2 is optimal for Gaussians)")
    kappa: float = setting(0.0, kind="scalar", range=(-2.0, 5.0), scale="linear",
                           description="secondary scaling κ (thesis: 0); n + κ must be > 0")


CAPABILITIES = Capabilities(quick=True, cost_per_sample_s=5e-6, export_targets=("c",))


def weights(config: Config, n: int) -> tuple[float, float, float, float]:
    """(c, Wm0, Wc0, Wi): sigma points x ± sqrt(c)·L columns, centre weights and the others."""
    if config.sigma_points == "julier":
        c = n + config.kappa
        w0 = config.kappa / c if c > 0 else 0.0
        wm0, wc0 = w0, w0
    else:
        lam = config.alpha ** 2 * (n + config.kappa) - n
        c = n + lam
        wm0 = lam / c if c > 0 else 0.0
        wc0 = wm0 + 1 - config.alpha ** 2 + config.beta
    if not c > 0:
        raise ValueError(f"kappa: the sigma-point scale n + λ = {c:g} must be positive "
                         f"(n = {n})")
    return c, wm0, wc0, 1.0 / (2 * c)


def has_centre(config: Config) -> bool:
    return config.sigma_points == "merwe" or config.kappa != 0


def _points(x: ca.SX, P: ca.SX, c: ca.SX, floor: ca.SX,
            centre: bool) -> tuple[list[ca.SX], ca.SX, ca.SX]:
    """Sigma points of (x, P); P is symmetrised and, if not PD, repaired to its floored diagonal.
    Returns (points, P used, 1 when repaired)."""
    Ps = symmetrise(P)
    U, ok = chol_checked(Ps)
    U_rep = ca.diag(ca.sqrt(ca.fmax(ca.fabs(ca.diag(Ps)), floor)))
    U = ca.if_else(ok, U, U_rep)
    P_used = ca.if_else(ok, Ps, U_rep @ U_rep)
    L = ca.sqrt(c) * U.T
    n = x.shape[0]
    pts = [x] if centre else []
    pts += [x + L[:, i] for i in range(n)] + [x - L[:, i] for i in range(n)]
    return pts, P_used, 1 - ok


def _weighted(pts: list[ca.SX], wm0: ca.SX, wi: ca.SX, centre: bool) -> list[ca.SX]:
    return [wm0 if (centre and i == 0) else wi for i in range(len(pts))]


def build_step(model: Any, centre: bool, structure: dict[str, bool] | None = None) -> ca.Function:
    """The symbolic UKF step (see ``kalman`` for its signature); theta = (c, Wm0, Wc0, Wi);
    ``structure``: ``kalman.step_covariances``."""
    s = step_symbols(model, 4)
    x, floor = s["x"], s["floor"]
    P, Q, R = step_covariances(s, structure)
    c, wm0, wc0, wi = (s["theta"][i] for i in range(4))
    u_prev, u, z, predict = split_data(s["d"], model.nu, model.nz)

    # predict (skipped on the first sample, whose prior is x0, P0)
    pts, _, npd1 = _points(x, P, c, floor, centre)
    wm = _weighted(pts, wm0, wi, centre)
    wc = _weighted(pts, wc0, wi, centre)
    fx = [model.F(p, u_prev) for p in pts]
    x_f = sum((w * f for w, f in zip(wm, fx, strict=True)), ca.SX.zeros(model.nx))
    P_f = sum(((w * (f - x_f)) @ (f - x_f).T for w, f in zip(wc, fx, strict=True)),
              ca.SX.zeros(model.nx, model.nx)) + Q
    pred_ok = all_finite(x_f, P_f)
    use_pred = ca.logic_and(predict, pred_ok)
    x_p = ca.if_else(use_pred, x_f, x)
    P_p = ca.if_else(use_pred, P_f, P)
    x_p, clipped = clip(x_p, s["lb"], s["ub"])

    # update: new points around the prediction, through h; missing channels held constant
    pts2, P_p, npd2 = _points(x_p, P_p, c, floor, centre)
    mask, Rm, any_meas, any_missing = measurement_mask(z, R)
    hz = [ca.if_else(mask, model.H(p, u), 0) for p in pts2]
    z_hat = sum((w * h for w, h in zip(wm, hz, strict=True)), ca.SX.zeros(model.nz))
    Pz = sum(((w * (h - z_hat)) @ (h - z_hat).T for w, h in zip(wc, hz, strict=True)),
             ca.SX.zeros(model.nz, model.nz)) + Rm
    Pxz = sum(((w * (p - x_p)) @ (h - z_hat).T for w, p, h in zip(wc, pts2, hz, strict=True)),
              ca.SX.zeros(model.nx, model.nz))
    innov = ca.if_else(mask, z - z_hat, 0)
    K, nis, S_ok = gain_and_nis(Pxz, Pz, innov)
    x_u = x_p + K @ innov
    P_u = P_p - K @ Pz @ K.T
    flags = {Status.CLIPPED: clipped, Status.NOT_PD: ca.logic_or(npd1, npd2),
             Status.NONFINITE: ca.logic_and(predict, 1 - pred_ok)}
    x_n, P_n, y = finish_step(model, x_prior=x_p, P_prior=P_p, x_post=x_u, P_post=P_u,
                              S_ok=S_ok, innov=z - z_hat, nis=nis, z=z, u=u, any_meas=any_meas,
                              any_missing=any_missing, lb=s["lb"], ub=s["ub"], floor=floor,
                              flags=flags)
    return step_function(s, x_n, P_n, y)


def run(model: Any, dataset: Any, config: Config, x0: np.ndarray | None = None) -> Trace:
    """Filter one record; see the module docstring for the algorithm."""
    return run_batch(model, [dataset], config, [x0])[0]


def run_batch(model: Any, datasets: list[Any], config: Config,
              x0s: list[np.ndarray | None]) -> list[Trace]:
    """Monte Carlo: the compiled loop mapped over realisations of equal length."""
    theta = np.array(weights(config, model.nx))
    centre = has_centre(config)
    return run_filter("ukf", model, datasets, config, x0s,
                      lambda st: build_step(model, centre, st),
                      {"centre_point": centre}, theta)
