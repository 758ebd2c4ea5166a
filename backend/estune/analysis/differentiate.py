"""Numerical time derivatives of sampled signals for identification regressors.

``central_difference`` is SPEC §1.6's ``(v_{k+1} − v_{k−1}) / (2Δt)``. ``savitzky_golay`` fits
a polynomial of ``order`` to a window of ``window_s`` seconds around each sample and takes its
slope: a smoothing differentiator whose noise gain falls as the window holds more samples,
which is what makes a higher sampling rate pay off (central differences do the opposite).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

Differentiator = Literal["central_difference", "savitzky_golay"]
DIFFERENTIATORS: tuple[str, ...] = ("central_difference", "savitzky_golay")


def stencil_half_width(method: str, dt: float, window_s: float = 0.01, order: int = 3) -> int:
    """Samples on each side of k that the derivative at k uses (1 for central differences)."""
    if method == "central_difference":
        return 1
    if method != "savitzky_golay":
        raise ValueError(f"differentiator: must be one of {list(DIFFERENTIATORS)}, "
                         f"got {method!r}")
    if not np.isfinite(window_s) or window_s <= 0:
        raise ValueError(f"savgol_window_s: must be a positive number, got {window_s!r}")
    if not 1 <= int(order) <= 6:
        raise ValueError(f"savgol_order: must be 1 … 6, got {order!r}")
    # the window must hold more points than the polynomial has coefficients
    return max(int(round(window_s / dt / 2)), (int(order) + 2) // 2)


def derivative(v: np.ndarray, dt: float, method: str = "central_difference",
               window_s: float = 0.01, order: int = 3) -> np.ndarray:
    """d v / dt at every sample (NaN where the stencil leaves the record, central differences
    only; a non-finite value spoils the derivatives whose stencil covers it)."""
    v = np.asarray(v, dtype=float)
    h = stencil_half_width(method, dt, window_s, order)
    out = np.full(v.shape, np.nan)
    if method == "central_difference":
        out[1:-1] = (v[2:] - v[:-2]) / (2 * dt)
        return out
    from scipy.signal import savgol_filter

    if v.size < 2 * h + 1:
        raise ValueError(f"savgol_window_s: {2 * h + 1} samples needed, the record has {v.size}")
    # polynomial fits at the ends need finite data; otherwise NaN spreads over each window
    mode = "interp" if np.all(np.isfinite(v)) else "nearest"
    return np.asarray(savgol_filter(v, 2 * h + 1, int(order), deriv=1, delta=dt, mode=mode))
