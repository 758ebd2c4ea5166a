"""Reference signals: the stepped speed of the quarter-car comparison (thesis Fig. 10.5) and
the ISO 3888-1 double lane change path with its derived heading, yaw-rate and body-velocity
references (thesis §10.3.2)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def stepped(t: np.ndarray, steps: Sequence[tuple[float, float]]) -> np.ndarray:
    """Piecewise-constant signal: ``steps`` = [(t_0, value_0), (t_1, value_1), ...] with
    increasing times; the first value also holds before t_0."""
    if not steps:
        raise ValueError("steps: give at least one (time, value) pair")
    times = np.array([s[0] for s in steps], dtype=float)
    if np.any(np.diff(times) <= 0):
        raise ValueError("steps: times must increase")
    vals = np.array([s[1] for s in steps], dtype=float)
    idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
    return vals[np.clip(idx, 0, len(vals) - 1)]
