"""Resampling of non-uniformly sampled records onto a uniform grid.

Two rules, chosen per channel:

* ``linear``: the value at each grid point, linearly interpolated (voltages, speeds, forces).
* ``mean``: the average over the interval ``[t_k, t_k + dt)`` of the piecewise-linear signal,
  computed from its running integral, so the charge ``sum(i_k dt)`` of a current is conserved.
  This matches the discrete models, where ``u_k`` acts over the sample that follows ``t_k``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

Method = Literal["linear", "mean"]


def is_uniform(t: np.ndarray, rtol: float = 1e-6) -> bool:
    """Whether ``t`` is strictly increasing with a constant step (same test as ``Dataset``)."""
    if len(t) < 2:
        return True
    d = np.diff(t)
    return bool(np.all(d > 0) and np.max(np.abs(d - d.mean())) <= rtol * max(1.0, abs(d.mean())))


def uniform_grid(t0: float, t1: float, dt: float) -> np.ndarray:
    """``t0, t0 + dt, ...`` up to and including ``t1`` (within a tiny tolerance)."""
    if not dt > 0:
        raise ValueError("dt: must be positive")
    span = (t1 - t0) / dt
    if not np.isfinite(span):
        raise ValueError(f"dt: {dt} s over [{t0}, {t1}] gives no finite grid")
    n = int(np.floor(span + 1e-9)) + 1
    from estune.data import limits  # the size is checked before the grid exists

    limits.check_grid(n, dt)
    return t0 + dt * np.arange(n)


def resample_linear(t: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    return np.interp(grid, t, y)


def running_integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Cumulative trapezoidal integral of ``y`` over ``t`` (0 at ``t[0]``)."""
    out = np.zeros(len(t))
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def resample_mean(t: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Average of the piecewise-linear ``y`` over ``[g_k, g_k + dt)`` (the last interval is cut
    at the end of the record; a zero-length interval takes the point value)."""
    if len(grid) < 2:
        return np.interp(grid, t, y)
    dt = float(grid[1] - grid[0])
    Q = running_integral(t, y)
    lo = np.clip(grid, t[0], t[-1])
    hi = np.clip(grid + dt, t[0], t[-1])
    width = hi - lo
    avg = np.interp(grid, t, y)
    ok = width > 1e-12 * dt
    avg[ok] = (np.interp(hi[ok], t, Q) - np.interp(lo[ok], t, Q)) / width[ok]
    return avg


def resample(t: np.ndarray, Y: np.ndarray, grid: np.ndarray,
             methods: Method | Sequence[Method] = "linear") -> np.ndarray:
    """Resample the columns of ``Y`` (T×n) from ``t`` onto ``grid`` with one method per column."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    ms = [methods] * Y.shape[1] if isinstance(methods, str) else list(methods)
    if len(ms) != Y.shape[1]:
        raise ValueError(f"methods: {len(ms)} methods for {Y.shape[1]} columns")
    out = np.empty((len(grid), Y.shape[1]))
    for j, m in enumerate(ms):
        if m == "linear":
            out[:, j] = resample_linear(t, Y[:, j], grid)
        elif m == "mean":
            out[:, j] = resample_mean(t, Y[:, j], grid)
        else:
            raise ValueError(f"methods: unknown resampling method {m!r} (linear or mean)")
    return out
