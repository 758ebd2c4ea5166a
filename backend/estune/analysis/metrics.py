"""Estimation metrics (SPEC §4, thesis eqs. 4-46 to 4-48).

Conventions used throughout:

* ``errors`` of a Monte Carlo study have shape ``(R, T, n)``: R realisations, T samples and n
  error components (a single variable may be given as ``(R, T)``; one realisation as ``(T,)``
  or ``(T, n)`` is accepted where noted).
* Conventional (results key ``rmse``/``armse``): :func:`rmse` = ``sqrt(mean_{k,j}
  ||e_{k,j}||^2)`` over the record, :func:`armse` the same over the last ``S + 1`` samples.
* The thesis's (keys ``rmse_thesis``/``armse_thesis``, and ``*_mc`` over realisations):
  ``RMSE_k = sqrt(mean_j ||e_{k,j}||^2)`` is a curve over time (eq. 4-46, :func:`rmse_t`);
  its "RMSE of the whole period" is the time mean of that curve (:func:`rmse_time_mean`), so
  for one realisation the mean of ``||e_k||``; its ARMSE is the mean of ``RMSE_k`` over the
  last ``S + 1`` samples (eq. 4-47, :func:`armse_thesis`).

NaN propagates: a sample an estimator could not produce makes the metric NaN rather than
silently better.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _as_rtn(errors: np.ndarray) -> np.ndarray:
    """Shape errors as (R, T, n). (T,) is one scalar realisation; (R, T) is R scalar ones."""
    e = np.asarray(errors, dtype=float)
    if e.ndim == 1:
        return e.reshape(1, -1, 1)
    if e.ndim == 2:
        return e[:, :, None]
    if e.ndim == 3:
        return e
    raise ValueError(f"errors: expected 1 to 3 dimensions (R, T, n), got shape {e.shape}")


def rmse_t(errors: np.ndarray) -> np.ndarray:
    """RMSE over realisations at each time step: ``sqrt(mean_j ||e_{k,j}||^2)``, shape (T,).

    ``errors`` is (R, T, n) or (R, T) (R realisations of a scalar error)."""
    e = _as_rtn(errors)
    return np.sqrt(np.mean(np.sum(e**2, axis=2), axis=0))


def rmse_time_mean(rmse_curve: np.ndarray) -> float:
    """The thesis's RMSE of a whole run: the time mean of the RMSE(t) curve."""
    return float(np.mean(np.asarray(rmse_curve, dtype=float)))


def rmse(errors: np.ndarray) -> float:
    """Conventional RMSE ``sqrt(mean over realisations and time of ||e||^2)``."""
    e = _as_rtn(errors)
    return float(np.sqrt(np.mean(np.sum(e**2, axis=2))))


#: the version-1 name of :func:`rmse`
rmse_total = rmse


def armse(errors: np.ndarray, S: int) -> float:
    """Conventional asymptotic RMSE: :func:`rmse` over the last ``S + 1`` samples (all if
    fewer). Given an RMSE(t) curve instead of errors it gives the same number (the curve's
    squares are the mean squared errors at each time)."""
    if S < 0:
        raise ValueError("S: must be >= 0")
    e = _as_rtn(errors)
    if e.shape[1] == 0:
        raise ValueError("errors: empty")
    return rmse(e[:, -(S + 1):, :])


def armse_thesis(rmse_curve: np.ndarray, S: int) -> float:
    """The thesis's ARMSE (eq. 4-47): mean of RMSE(t) over the last ``S + 1`` samples (all if
    fewer)."""
    r = np.asarray(rmse_curve, dtype=float).reshape(-1)
    if S < 0:
        raise ValueError("S: must be >= 0")
    if r.size == 0:
        raise ValueError("rmse_curve: empty")
    return float(np.mean(r[-(S + 1):]))


def mean_std(values: np.ndarray | list[float]) -> tuple[float, float, int]:
    """Mean, sample standard deviation (ddof = 1; 0 for a single value) and count of the
    finite values. All NaN gives (nan, nan, 0)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return math.nan, math.nan, 0
    std = float(np.std(v, ddof=1)) if n > 1 else 0.0
    return float(np.mean(v)), std, n


def r2(x: np.ndarray, x_hat: np.ndarray) -> tuple[float, float]:
    """Coefficient of determination ``1 - sum ||e||^2 / sum ||x - mean(x)||^2`` (eq. 4-48).

    Returns ``(raw, floored)`` where ``floored = max(raw, 0)`` as the thesis reports it. A
    constant truth makes R² undefined: NaN, unless the estimate matches it exactly (1.0)."""
    xa = np.asarray(x, dtype=float)
    xh = np.asarray(x_hat, dtype=float)
    if xa.shape != xh.shape:
        raise ValueError(f"x_hat: shape {xh.shape} differs from x {xa.shape}")
    if xa.ndim == 1:
        xa, xh = xa[:, None], xh[:, None]
    sse = float(np.sum((xa - xh) ** 2))
    sst = float(np.sum((xa - xa.mean(axis=0)) ** 2))
    if not math.isfinite(sse):
        return math.nan, math.nan
    # a constant truth: R² is only defined (as 1) for an exact estimate
    raw = (1.0 if sse == 0.0 else math.nan) if sst == 0.0 else 1.0 - sse / sst
    return raw, (max(raw, 0.0) if math.isfinite(raw) else math.nan)


def residual_rmse(residuals: np.ndarray) -> np.ndarray:
    """RMSE of each output channel of ``residuals`` (T, nz); missing samples (NaN) skipped."""
    r = np.asarray(residuals, dtype=float)
    if r.ndim == 1:
        r = r[:, None]
    out = np.full(r.shape[1], math.nan)
    for i in range(r.shape[1]):
        col = r[:, i][np.isfinite(r[:, i])]
        if col.size:
            out[i] = float(np.sqrt(np.mean(col**2)))
    return out


@dataclass(frozen=True)
class NISStats:
    """Consistency of the normalised innovation squared against chi-square(dof)."""

    mean: float
    #: fraction of samples whose NIS lies inside the two-sided 95 % chi-square(dof) band
    fraction_in_band: float
    band: tuple[float, float]
    #: 95 % band of the time mean of T independent NIS values: chi2(T*dof)/T
    mean_band: tuple[float, float]
    samples: int


def nis_stats(nis: np.ndarray, dof: int, confidence: float = 0.95) -> NISStats:
    """Mean NIS and the fraction of samples inside the chi-square ``confidence`` band
    (NaN samples, e.g. skipped updates, are left out)."""
    from scipy.stats import chi2

    if dof < 1:
        raise ValueError("dof: must be >= 1")
    v = np.asarray(nis, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    a = (1.0 - confidence) / 2.0
    lo, hi = float(chi2.ppf(a, dof)), float(chi2.ppf(1 - a, dof))
    if v.size == 0:
        return NISStats(math.nan, math.nan, (lo, hi), (math.nan, math.nan), 0)
    n = v.size
    mlo, mhi = float(chi2.ppf(a, n * dof)) / n, float(chi2.ppf(1 - a, n * dof)) / n
    inside = float(np.mean((v >= lo) & (v <= hi)))
    return NISStats(float(np.mean(v)), inside, (lo, hi), (mlo, mhi), int(n))


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Normalised sample autocorrelation ``rho(tau)`` for tau = 1..max_lag of a 1-D series:
    ``sum_k (x_k - m)(x_{k+tau} - m) / sum_k (x_k - m)^2``."""
    v = np.asarray(x, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    T = v.size
    if T < 2:
        raise ValueError("x: need at least 2 finite samples for an autocorrelation")
    max_lag = min(max_lag, T - 1)
    d = v - v.mean()
    den = float(np.dot(d, d))
    if den == 0.0:
        return np.zeros(max_lag)
    return np.array([float(np.dot(d[:-tau], d[tau:])) / den for tau in range(1, max_lag + 1)])


def whiteness(innovations: np.ndarray, max_lag: int | None = None) -> np.ndarray:
    """Per output channel, the fraction of autocorrelation lags 1..max_lag inside the white-noise
    band ±1.96/sqrt(T) (about 0.95 for a white sequence). ``max_lag`` defaults to
    min(20, T // 4)."""
    r = np.asarray(innovations, dtype=float)
    if r.ndim == 1:
        r = r[:, None]
    out = np.full(r.shape[1], math.nan)
    for i in range(r.shape[1]):
        col = r[:, i][np.isfinite(r[:, i])]
        T = col.size
        if T < 4:
            continue
        lags = max_lag if max_lag is not None else max(1, min(20, T // 4))
        rho = autocorrelation(col, lags)
        out[i] = float(np.mean(np.abs(rho) <= 1.96 / math.sqrt(T)))
    return out


def to_db(values: np.ndarray) -> np.ndarray:
    """20 log10 of an RMSE curve, as the thesis plots it (zeros give -inf)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.asarray(values, dtype=float))
