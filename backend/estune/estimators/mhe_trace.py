"""The ``Trace`` of an MHE run from its estimates, shared by every solver path (``mhe_gn``,
``mhe_nlp``): innovations and residuals in one batched evaluation each, flags, the solver's
description in ``extra``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..models.base import Model
from .base import Status, Trace

if TYPE_CHECKING:
    from .mhe import Config

#: how each solver path computes ``Trace.x_std`` (see ``mhe_uncertainty``)
STD_METHOD = {
    "gn": "condensed Gauss–Newton Hessian of the last iteration: M_N H⁻¹ M_Nᵀ",
    **{s: "Kalman recursion along the solved window (last-state block of the GN KKT inverse)"
       for s in ("ipopt", "sqp", "fatrop")},
}


def finish_trace(model: Model, cfg: Config, U: np.ndarray, Z: np.ndarray, X: np.ndarray,
                 x0: np.ndarray, status: np.ndarray, iterations: np.ndarray,
                 sample_time: np.ndarray | None, total_s: float, setup_s: float,
                 extra: dict[str, Any], x_std: np.ndarray | None = None,
                 gated: np.ndarray | None = None) -> Trace:
    """Innovations and residuals (one batched evaluation each), flags for missing data and
    gated outliers (``gated``: per sample, True when a channel failed the gate)."""
    T = X.shape[0]
    X_before = np.vstack([x0[None, :], X[:-1]])
    U_before = np.vstack([np.zeros((1, model.nu)), U[:-1]])
    X_pred = np.asarray(model.F.map(T)(X_before.T, U_before.T)).T
    X_pred[0] = x0
    Z_pred = np.asarray(model.H.map(T)(X_pred.T, U.T)).T
    Z_hat = np.asarray(model.H.map(T)(X.T, U.T)).T
    status = status.copy()
    status[~np.all(np.isfinite(Z), axis=1)] |= int(Status.MISSING_MEASUREMENT)
    if gated is not None:
        status[gated] |= int(Status.OUTLIER)
    return Trace(estimator="mhe", state_names=model.state_names(), x_hat=X, x_std=x_std,
                 innovations=Z - Z_pred, residuals=Z - Z_hat, status=status,
                 iterations=iterations, sample_time_s=sample_time,
                 time_per_sample_s=total_s / T, setup_s=setup_s,
                 extra={"solver": cfg.solver, "formulation": cfg.formulation, "N": cfg.N,
                        "arrival": cfg.arrival, "x_std": STD_METHOD[cfg.solver], **extra})
