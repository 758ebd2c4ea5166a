"""MHE x_std (window Gauss–Newton covariance) and the outlier gate, on every solver path."""

from __future__ import annotations

import numpy as np
import pytest
from estune.estimators import Status, ekf, mhe
from mhe_toys import linear_data, tank_data

SOLVERS = {"gn": {"solver": "gn"}, "ipopt": {"solver": "ipopt"}, "sqp": {"solver": "sqp"},
           "sqp-hpipm": {"solver": "sqp", "qpsol": "hpipm"}, "fatrop": {"solver": "fatrop"}}
P0 = [0.5, 0.5, 1.0]
R = [0.01, 0.01]


@pytest.fixture(scope="module")
def linear():
    return linear_data(120, noise=0.1)


def _kalman(data, Qp):
    m, d = data
    cfg = ekf.Config(P0=P0, Q=Qp, R=R, x0=[0.0, 0.0, 0.0], clip_to_bounds=False)
    return ekf.run(m, d, cfg)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_mhe_with_ekf_arrival_is_the_kalman_filter_on_a_linear_gaussian_model(linear, name):
    """Exact dynamics, Q = R⁻¹, P = P0⁻¹, ``arrival: ekf_filtered``, no process noise: the MHE
    estimate and its standard deviation are the Kalman filter's."""
    m, d = linear
    kf = _kalman(linear, [0.0, 0.0, 0.0])
    cfg = mhe.Config(N=6, P=[1 / v for v in P0], Q=[1 / v for v in R], arrival="ekf_filtered",
                     arrival_Q=[0.0, 0.0, 0.0], x0=[0.0, 0.0, 0.0], jit=False,
                     **SOLVERS[name])
    tr = mhe.run(m, d, cfg)
    assert tr.failed_samples == 0 and tr.x_std is not None
    np.testing.assert_allclose(tr.x_hat, kf.x_hat, atol=1e-7, rtol=0)
    np.testing.assert_allclose(tr.x_std, kf.x_std, rtol=1e-6)
    assert tr.x_std[0, 0] > 10 * tr.x_std[-1, 0]  # the data shrink it: not a constant


@pytest.mark.parametrize("name", ["ipopt", "sqp-hpipm", "fatrop"])
def test_with_process_noise_terms_too(linear, name):
    """Process-noise terms weighted by W = Qp⁻¹ in the window and Qp in the EKF arrival:
    again the Kalman filter with process noise Qp."""
    m, d = linear
    Qp = [1e-3, 1e-3, 1e-4]
    kf = _kalman(linear, Qp)
    cfg = mhe.Config(N=6, P=[1 / v for v in P0], Q=[1 / v for v in R], arrival="ekf_filtered",
                     arrival_Q=Qp, process_weight=[1 / v for v in Qp], x0=[0.0, 0.0, 0.0],
                     **SOLVERS[name])
    tr = mhe.run(m, d, cfg)
    assert tr.failed_samples == 0
    np.testing.assert_allclose(tr.x_hat, kf.x_hat, atol=1e-6, rtol=0)
    np.testing.assert_allclose(tr.x_std, kf.x_std, rtol=1e-6)


def test_smoothed_prior_mean_is_not_the_kalman_filter(linear):
    """``ekf`` (prior mean from the previous window's smoothed estimate) counts the
    window's data twice: a different estimate, so the test above can fail."""
    m, d = linear
    kf = _kalman(linear, [0.0, 0.0, 0.0])
    cfg = mhe.Config(N=6, P=[1 / v for v in P0], Q=[1 / v for v in R],
                     arrival="ekf", arrival_Q=[0.0, 0.0, 0.0], x0=[0.0, 0.0, 0.0],
                     solver="gn", jit=False)
    assert np.abs(mhe.run(m, d, cfg).x_hat - kf.x_hat).max() > 1e-3


def _battery_mhe(**over):
    """The simulated 3 000-sample T9.2 battery record (drifting R_s, R_p, C_p), its measurement
    noise σ and the noise-matched Gauss–Newton MHE with EKF arrival (process noise sized to the
    drift); ``over`` adds Config fields."""
    pytest.importorskip("estune.models.battery")
    from estune.data.simulate import simulate
    from estune.models import get_model

    d = simulate("battery-soc", seed=2, noise=0.0003, duration=10.0 * 2999)
    m = get_model("battery")
    sigma = d.provenance["noise_std"]["U_t"]
    cfg = mhe.Config(N=20, P=[1e4, 1e4, 1e4, 1e4, 1e-6], Q=[1 / sigma**2], arrival="ekf_filtered",
                     arrival_Q=[1e-8, 1e-11, 1e-8, 1e-8, 1.0], solver="gn",
                     x0=[0.0, 0.9, 0.05, 0.05, 500.0], **over)
    return m, d, sigma, cfg


def test_two_sigma_bands_cover_the_battery_truth():
    """Simulated T9.2 battery record (drifting R_s, R_p, C_p), the noise-matched MHE with EKF
    arrival (process noise sized to the drift): the ±2σ band holds the truth ≈ 95 % of the
    time for every state."""
    m, d, _, cfg = _battery_mhe()
    tr = mhe.run(m, d, cfg)
    assert tr.x_std is not None and tr.failed_samples <= 5
    inside = np.abs(tr.x_hat - d.X)[100:] <= 2 * tr.x_std[100:]
    coverage = inside.mean(axis=0)
    assert np.all(coverage > 0.9), coverage
    assert 0.93 < coverage.mean() < 0.995, coverage


def test_batch_gives_the_single_run_std():
    runs = [tank_data(60, noise=0.01, seed=s) for s in range(2)]
    m = runs[0][0]
    cfg = mhe.Config(N=5, rho=[1.0, 0.1], Q=1e4, x0=[1.2, 0.4], solver="gn", jit=False,
                     outlier_gate=25.0)
    batch = mhe.run_batch(m, [d for _, d in runs], cfg, [None, None])
    for (_, d), tb in zip(runs, batch, strict=True):
        np.testing.assert_allclose(tb.x_std, mhe.run(m, d, cfg).x_std, rtol=1e-12)


# --- outlier gate and NaN measurements ---------------------------------------------------

BASE = {"N": 8, "rho": [1.0, 0.1], "Q": 1e4, "x0": [1.2, 0.4], "jit": False}
SIGMA = 0.01  # the toy's measurement noise (Q = 1/σ²)


@pytest.fixture(scope="module")
def tank():
    return tank_data(150, noise=SIGMA, seed=3)


def _corrupt(d, nan_at=None, outlier_at=None, sigma=SIGMA):
    """A copy of ``d`` with NaN at sample ``nan_at`` and a 100σ outlier at ``outlier_at`` in
    the first measurement."""
    bad = d.slice()
    bad.Z = bad.Z.copy()
    if nan_at is not None:
        bad.Z[nan_at, 0] = np.nan
    if outlier_at is not None:
        bad.Z[outlier_at, 0] += 100 * sigma
    return bad


@pytest.mark.parametrize("name", list(SOLVERS))
def test_nan_and_100_sigma_outlier_are_flagged_and_the_run_recovers(tank, name):
    m, d = tank
    cfg = mhe.Config(**BASE, **SOLVERS[name], outlier_gate=25.0)
    clean = mhe.run(m, d, cfg)
    assert not np.any(clean.status & Status.OUTLIER)  # no false alarm on clean data
    k_nan, k_out, N = 40, 80, cfg.N
    tr = mhe.run(m, _corrupt(d, k_nan, k_out), cfg)
    assert tr.status[k_nan] & Status.MISSING_MEASUREMENT
    assert np.flatnonzero(tr.status & Status.OUTLIER).tolist() == [k_out]
    assert not np.any(tr.status & Status.SOLVER_FAILED)  # missing data is not a failed solve
    assert np.all(np.isfinite(tr.x_hat)) and np.all(np.isfinite(tr.x_std))
    err_clean = np.abs(clean.x_hat - d.X)
    err = np.abs(tr.x_hat - d.X)
    after = slice(k_out + N + 1, None)
    # back within N samples: no worse than the clean run's error (plus 1 % of its scale)
    assert np.all(err[after] <= err_clean[after] + 0.01 * err_clean[20:].max(axis=0))


@pytest.mark.parametrize("name", ["gn", "sqp"])
def test_without_the_gate_the_outlier_pulls_the_estimate(tank, name):
    m, d = tank
    cfg = mhe.Config(**BASE, **SOLVERS[name])
    clean = mhe.run(m, d, cfg)
    tr = mhe.run(m, _corrupt(d, outlier_at=80), cfg)
    assert not np.any(tr.status & Status.OUTLIER)
    gated = mhe.run(m, _corrupt(d, outlier_at=80), cfg.model_copy(update={"outlier_gate": 25.0}))
    dev = np.abs(tr.x_hat - clean.x_hat)[80:90].max()
    dev_gated = np.abs(gated.x_hat - clean.x_hat)[80:90].max()
    assert dev > 0.1 and dev_gated < 0.05 * dev


def test_battery_3000_samples_with_nan_and_outlier(tmp_path):
    """Issue 3: a 3 000-sample battery run with a NaN measurement and a 100σ outlier
    completes, flags both samples and is back on the clean run within N samples."""
    m, d, sigma, cfg = _battery_mhe(outlier_gate=25.0)
    clean = mhe.run(m, d, cfg)
    tr = mhe.run(m, _corrupt(d, nan_at=150, outlier_at=1500, sigma=sigma), cfg)
    assert tr.T == 3000 and np.all(np.isfinite(tr.x_hat))
    assert tr.status[150] & Status.MISSING_MEASUREMENT
    assert tr.status[1500] & Status.OUTLIER
    assert np.count_nonzero(tr.status & Status.OUTLIER) == 1
    N = cfg.N
    # a dropped sample leaves the window after N + 1 samples: the estimate differs from the
    # clean run by much less than its own uncertainty from then on
    after = slice(1500 + N + 1, None)
    dev = np.abs(tr.x_hat - clean.x_hat)[after]
    assert np.all(dev <= 0.1 * clean.x_std[after])
