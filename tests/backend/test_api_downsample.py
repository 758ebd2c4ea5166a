"""The trace downsamplers against brute-force definitions."""

from __future__ import annotations

import numpy as np
from estune.downsample import lttb, minmax
from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=60, deadline=None)
@given(T=st.integers(2, 400), width=st.integers(2, 120), seed=st.integers(0, 1000))
def test_minmax_matches_bucket_loop(T: int, width: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.arange(T) * 0.1
    Y = rng.normal(size=(T, 2))
    Y[rng.random(T) < 0.05, 0] = np.nan
    tb, mean, lo, hi = minmax(t, Y, width)
    if T <= width:
        assert np.array_equal(tb, t)
        return
    edges = np.linspace(0, T, width + 1).round().astype(int)
    assert len(tb) == width
    for b in range(width):
        seg = Y[edges[b]:edges[b + 1]]
        for k in range(2):
            col = seg[:, k][np.isfinite(seg[:, k])]
            if col.size == 0:
                assert np.isnan(mean[b, k])
                continue
            assert np.isclose(mean[b, k], col.mean())
            assert lo[b, k] == col.min() and hi[b, k] == col.max()


def test_lttb_keeps_endpoints_and_a_spike() -> None:
    t = np.arange(1000.0)
    y = np.zeros(1000)
    y[503] = 10.0
    idx = lttb(t, y, 50)
    assert len(idx) == 50 and idx[0] == 0 and idx[-1] == 999
    assert np.all(np.diff(idx) > 0)
    assert 503 in idx
