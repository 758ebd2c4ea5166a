"""Metrics checked against values computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from estune.analysis import metrics as m


def test_rmse_t_by_hand() -> None:
    # 2 realisations, 2 samples, 2 components
    e = np.array([[[3.0, 4.0], [1.0, 0.0]],
                  [[0.0, 0.0], [1.0, 0.0]]])
    # k=0: ||e||^2 = 25 and 0 -> sqrt(12.5); k=1: 1 and 1 -> 1
    np.testing.assert_allclose(m.rmse_t(e), [math.sqrt(12.5), 1.0])
    assert m.rmse_time_mean(m.rmse_t(e)) == pytest.approx((math.sqrt(12.5) + 1) / 2)
    # conventional RMSE: sqrt((25 + 1 + 0 + 1) / 4)
    assert m.rmse(e) == pytest.approx(math.sqrt(27 / 4))
    assert m.rmse_total is m.rmse  # the version-1 name


def test_rmse_t_scalar_shapes() -> None:
    # (R, T) = two realisations of a scalar error
    e = np.array([[1.0, -2.0], [3.0, 2.0]])
    np.testing.assert_allclose(m.rmse_t(e), [math.sqrt(5.0), 2.0])
    # one realisation (T,) gives |e|
    np.testing.assert_allclose(m.rmse_t(np.array([-1.0, 2.0])), [1.0, 2.0])
    with pytest.raises(ValueError, match="errors"):
        m.rmse_t(np.zeros((1, 1, 1, 1)))


def test_armse_thesis_last_s_plus_one() -> None:
    r = np.array([10.0, 5.0, 1.0, 2.0, 3.0])
    assert m.armse_thesis(r, 2) == pytest.approx(2.0)  # mean(1, 2, 3)
    assert m.armse_thesis(r, 0) == pytest.approx(3.0)
    assert m.armse_thesis(r, 100) == pytest.approx(4.2)  # all samples
    with pytest.raises(ValueError, match="S"):
        m.armse_thesis(r, -1)


def test_conventional_armse_last_s_plus_one() -> None:
    e = np.array([10.0, -5.0, 1.0, -2.0, 3.0])
    assert m.armse(e, 2) == pytest.approx(math.sqrt((1 + 4 + 9) / 3))
    assert m.armse(e, 0) == pytest.approx(3.0)
    assert m.armse(e, 100) == pytest.approx(m.rmse(e))  # all samples
    # over realisations: sqrt of the mean over realisations and the last S+1 samples
    E = np.array([[9.0, 1.0, -3.0], [9.0, 2.0, 2.0]])
    assert m.armse(E, 1) == pytest.approx(math.sqrt((1 + 9 + 4 + 4) / 4))
    # an RMSE(t) curve in place of the errors gives the same number
    assert m.armse(m.rmse_t(E), 1) == pytest.approx(m.armse(E, 1))
    with pytest.raises(ValueError, match="S"):
        m.armse(e, -1)


def test_mean_std() -> None:
    mean, std, n = m.mean_std([1.0, 3.0, float("nan")])
    assert (mean, n) == (2.0, 2)
    assert std == pytest.approx(math.sqrt(2.0))  # sample std of (1, 3)
    assert m.mean_std([5.0]) == (5.0, 0.0, 1)
    assert m.mean_std([])[2] == 0


def test_r2_raw_and_floored() -> None:
    x = np.array([1.0, 2.0, 3.0])
    raw, fl = m.r2(x, np.array([1.0, 2.0, 4.0]))
    # SSE = 1, SST = 2
    assert raw == pytest.approx(0.5) and fl == pytest.approx(0.5)
    raw, fl = m.r2(x, np.array([3.0, 3.0, 0.0]))
    # SSE = 4 + 1 + 9 = 14 -> 1 - 7 = -6, floored to 0
    assert raw == pytest.approx(-6.0) and fl == 0.0
    assert m.r2(np.ones(3), np.ones(3)) == (1.0, 1.0)
    assert all(math.isnan(v) for v in m.r2(np.ones(3), np.zeros(3)))
    with pytest.raises(ValueError, match="x_hat"):
        m.r2(x, np.ones(2))


def test_residual_rmse_skips_missing() -> None:
    r = np.array([[3.0, 1.0], [float("nan"), -1.0], [4.0, 1.0], [0.0, -1.0]])
    np.testing.assert_allclose(m.residual_rmse(r), [math.sqrt(25 / 3), 1.0])


def test_nis_band_chi_square() -> None:
    from scipy.stats import chi2

    lo, hi = chi2.ppf(0.025, 1), chi2.ppf(0.975, 1)  # about 0.00098 and 5.02
    nis = np.array([0.5, 1.0, 6.0, 0.0001, float("nan")])
    s = m.nis_stats(nis, dof=1)
    assert s.samples == 4
    assert s.mean == pytest.approx((0.5 + 1.0 + 6.0 + 0.0001) / 4)
    assert s.fraction_in_band == pytest.approx(0.5)  # 0.5 and 1.0 inside
    assert s.band == pytest.approx((lo, hi))
    assert s.mean_band == pytest.approx((chi2.ppf(0.025, 4) / 4, chi2.ppf(0.975, 4) / 4))


def test_nis_of_true_gaussian_is_consistent() -> None:
    rng = np.random.default_rng(1)
    nis = np.sum(rng.standard_normal((4000, 2)) ** 2, axis=1)
    s = m.nis_stats(nis, dof=2)
    assert s.fraction_in_band == pytest.approx(0.95, abs=0.015)
    assert s.mean == pytest.approx(2.0, abs=0.15)


def test_autocorrelation_by_hand() -> None:
    x = np.array([1.0, -1.0, 1.0, -1.0])
    # mean 0, sum d^2 = 4; lag 1: 3 products of -1 -> -3/4; lag 2: 2 products of +1 -> 2/4
    np.testing.assert_allclose(m.autocorrelation(x, 2), [-0.75, 0.5])


def test_whiteness_separates_white_from_coloured() -> None:
    rng = np.random.default_rng(0)
    white = rng.standard_normal(2000)
    coloured = np.convolve(white, np.ones(10) / 10, mode="same")  # strongly correlated
    w = m.whiteness(np.column_stack([white, coloured]), max_lag=8)
    assert w[0] >= 0.75
    assert w[1] == 0.0  # a 10-sample moving average is correlated up to lag 9


def test_to_db() -> None:
    np.testing.assert_allclose(m.to_db(np.array([1.0, 0.1, 10.0])), [0.0, -20.0, 20.0])
