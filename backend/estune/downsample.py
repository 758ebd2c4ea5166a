"""Downsampling of traces to a plot's width.

``minmax``: the samples are cut into ``width`` equal buckets; each bucket gives its mean, min
and max, so spikes survive as an envelope and every channel shares one time axis.
``lttb``: Largest-Triangle-Three-Buckets picks ``width`` real samples per channel that keep the
visual shape of a line.
"""

from __future__ import annotations

import numpy as np


def bucket_edges(T: int, width: int) -> np.ndarray:
    return np.linspace(0, T, width + 1).round().astype(np.int64)


def minmax(t: np.ndarray, Y: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray, np.ndarray]:
    """Bucket (T,) times and (T, k) values into ``width`` buckets.

    Returns ``(t_bucket, mean, lo, hi)``; t_bucket is each bucket's mid time. NaN samples are
    ignored inside a bucket; an all-NaN bucket gives NaN. When T <= width nothing is merged.
    """
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(len(t), -1)
    n = len(t)
    if n <= width:
        return t, Y, Y, Y
    edges = bucket_edges(n, width)
    starts, ends = edges[:-1], edges[1:]
    finite = np.isfinite(Y)
    Y0 = np.where(finite, Y, 0.0)
    count = np.add.reduceat(finite.astype(np.int64), starts, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.add.reduceat(Y0, starts, axis=0) / count
    lo = np.fmin.reduceat(np.where(finite, Y, np.nan), starts, axis=0)
    hi = np.fmax.reduceat(np.where(finite, Y, np.nan), starts, axis=0)
    mean[count == 0] = np.nan
    t_mid = 0.5 * (t[starts] + t[ends - 1])
    return t_mid, mean, lo, hi


def lttb(t: np.ndarray, y: np.ndarray, width: int) -> np.ndarray:
    """Indices of ``width`` samples chosen by Largest-Triangle-Three-Buckets (NaN-tolerant:
    NaN samples are never chosen unless a bucket has nothing else)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    T = len(t)
    if width >= T or width < 3:
        return np.arange(T) if width >= T else np.linspace(0, T - 1, max(width, 1)).astype(int)
    yy = np.where(np.isfinite(y), y, np.nan)
    edges = np.linspace(1, T - 1, width - 1).astype(np.int64)  # width-2 inner buckets
    out = np.empty(width, dtype=np.int64)
    out[0], out[-1] = 0, T - 1
    a = 0
    for i in range(width - 2):
        lo, hi = edges[i], max(edges[i + 1], edges[i] + 1)
        nlo, nhi = edges[i + 1], (edges[i + 2] if i + 2 < len(edges) else T)
        nhi = max(nhi, nlo + 1)
        avg_t = t[nlo:nhi].mean()
        nxt = yy[nlo:nhi]
        avg_y = np.nanmean(nxt) if np.isfinite(nxt).any() else 0.0
        ya = yy[a] if np.isfinite(yy[a]) else 0.0
        seg_t, seg_y = t[lo:hi], yy[lo:hi]
        area = np.abs((t[a] - avg_t) * (seg_y - ya) - (t[a] - seg_t) * (avg_y - ya))
        area = np.where(np.isfinite(area), area, -1.0)
        a = int(lo + int(np.argmax(area)))
        out[i + 1] = a
    return out
