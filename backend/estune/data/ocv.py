"""OCV(SOC) fits: a power series in the scaled variable s = 2·SOC − 1, and its exact
conversion to and from a power series in SOC (``ocv_basis: soc`` of the battery model).

The coefficients are ascending ``numpy.polynomial`` coefficients in ``s`` — the convention of
``BatteryThevenin.Params.ocv_coeffs``. Fitting in ``s`` (on [−1, 1]) keeps the least-squares
problem well conditioned up to order 12 or so. Points are split into fit and held-out groups
(whole tests, not single points, so the held-out RMS measures a new test of the same cell).
"""

from __future__ import annotations

from math import comb
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly


def ocv_eval(coeffs: list[float] | np.ndarray, soc: np.ndarray | float,
             basis: str = "centered") -> np.ndarray:
    """OCV [V] at ``soc`` for ascending coefficients in ``s = 2 SOC − 1`` (``basis="soc"``:
    in SOC)."""
    soc = np.asarray(soc, dtype=float)
    x = soc if basis == "soc" else 2.0 * soc - 1.0
    return npoly.polyval(x, np.asarray(coeffs, dtype=float))


def soc_to_centered(coeffs: list[float] | np.ndarray) -> np.ndarray:
    """Coefficients in s = 2 SOC − 1 of the polynomial Σ a_k SOC^k (ascending, exact up to
    rounding): SOC^k = ((s + 1)/2)^k = 2^−k Σ_j C(k, j) s^j."""
    a = np.asarray(coeffs, dtype=float)
    c = np.zeros_like(a)
    for k, ak in enumerate(a):
        for j in range(k + 1):
            c[j] += ak * comb(k, j) / 2.0 ** k
    return c


def centered_to_soc(coeffs: list[float] | np.ndarray) -> np.ndarray:
    """The inverse of :func:`soc_to_centered`: s^k = (2 SOC − 1)^k expanded in SOC."""
    c = np.asarray(coeffs, dtype=float)
    a = np.zeros_like(c)
    for k, ck in enumerate(c):
        for j in range(k + 1):
            a[j] += ck * comb(k, j) * 2.0 ** j * (-1.0) ** (k - j)
    return a


def fit_polynomial(soc: np.ndarray, ocv: np.ndarray, order: int) -> np.ndarray:
    """Least-squares coefficients (ascending, in s) of an order-``order`` power series."""
    soc = np.asarray(soc, dtype=float)
    if order < 1 or order >= len(soc):
        raise ValueError(f"order: must be between 1 and {len(soc) - 1} for {len(soc)} points")
    return np.asarray(npoly.polyfit(2.0 * soc - 1.0, np.asarray(ocv, dtype=float), order))


def is_monotone(coeffs: np.ndarray, lo: float = 0.0, hi: float = 1.0, n: int = 401) -> bool:
    """Whether OCV is non-decreasing in SOC on [lo, hi] (checked on a fine grid)."""
    grid = np.linspace(lo, hi, n)
    return bool(np.all(np.diff(ocv_eval(coeffs, grid)) >= -1e-6))


def fit_ocv(soc: np.ndarray, ocv: np.ndarray, groups: np.ndarray, order: int = 9,
            holdout_every: int = 4) -> dict[str, Any]:
    """Fit OCV(SOC) on all groups but every ``holdout_every``-th, report both RMS values,
    then refit on every point for the stored coefficients.

    ``groups`` labels each point with its test (e.g. the pulsed-load test it came from).
    """
    soc = np.asarray(soc, dtype=float)
    ocv = np.asarray(ocv, dtype=float)
    groups = np.asarray(groups)
    ids = np.unique(groups)
    held = ids[1::holdout_every] if len(ids) >= 2 else ids[:0]
    test = np.isin(groups, held)
    c_fit = fit_polynomial(soc[~test], ocv[~test], order)
    res_fit = ocv_eval(c_fit, soc[~test]) - ocv[~test]
    res_test = ocv_eval(c_fit, soc[test]) - ocv[test] if test.any() else np.array([np.nan])
    coeffs = fit_polynomial(soc, ocv, order)
    res_all = ocv_eval(coeffs, soc) - ocv
    return {
        "coeffs": coeffs.tolist(),
        "variable": "s = 2*SOC - 1 (ascending numpy.polynomial coefficients)",
        "order": order,
        "points": int(len(soc)),
        "groups": int(len(ids)),
        "held_out_groups": [g.item() if hasattr(g, "item") else g for g in held],
        "rms_fit_v": float(np.sqrt(np.mean(res_fit ** 2))),
        "rms_holdout_v": float(np.sqrt(np.mean(res_test ** 2))),
        "max_abs_holdout_v": float(np.max(np.abs(res_test))),
        "rms_all_v": float(np.sqrt(np.mean(res_all ** 2))),
        "monotone": is_monotone(coeffs),
        "ocv_at_soc0_v": float(ocv_eval(coeffs, 0.0)),
        "ocv_at_soc1_v": float(ocv_eval(coeffs, 1.0)),
    }
