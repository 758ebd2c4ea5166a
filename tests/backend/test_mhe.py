"""Moving-horizon estimator: reductions, agreement between solver paths, failure handling."""

from __future__ import annotations

import numpy as np
import pytest
from estune.estimators import Status, mhe, parse_config
from mhe_toys import tank_data
from pydantic import ValidationError

BASE = {"N": 8, "rho": [1.0, 0.1], "Q": 1e4, "x0": [1.2, 0.4], "jit": False}


def _run(data, **kw):
    m, d = data
    return mhe.run(m, d, mhe.Config(**{**BASE, **kw}))


@pytest.fixture(scope="module")
def noisy():
    return tank_data(150, noise=0.01, seed=3)


@pytest.fixture(scope="module")
def clean():
    return tank_data(150, noise=0.0)


def test_registry_parses_mhe_config():
    cfg = parse_config({"estimator": "mhe", "N": 5, "solver": "gn"})
    assert isinstance(cfg, mhe.Config) and cfg.N == 5


@pytest.mark.parametrize("solver", ["gn", "ipopt"])
def test_huge_arrival_weight_gives_model_prediction(noisy, solver):
    m, d = noisy
    tr = _run(noisy, rho=None, P=[1e16, 1e16], solver=solver)
    pred = m.simulate(np.array(BASE["x0"]), d.U)
    assert np.max(np.abs(tr.x_hat - pred)) < 1e-5
    assert tr.failed_samples == 0


@pytest.mark.parametrize("solver", ["gn", "ipopt", "sqp"])
def test_noiseless_data_recovers_the_true_state(clean, solver):
    _, d = clean
    tr = _run(clean, rho=[1e-6, 1e-6], solver=solver)
    err = np.abs(tr.x_hat - d.X)[20:]
    assert np.max(err[:, 0]) < 1e-5 and np.max(err[:, 1]) < 1e-4
    # before convergence the estimate is off: the test is not trivially satisfied
    assert np.abs(tr.x_hat[0] - d.X[0]).max() > 1e-2


def test_formulations_agree(noisy):
    ms = _run(noisy, formulation="multiple_shooting", solver="ipopt")
    ss = _run(noisy, formulation="single_shooting", solver="ipopt")
    assert ms.failed_samples == 0 and ss.failed_samples == 0
    np.testing.assert_allclose(ms.x_hat, ss.x_hat, atol=1e-6, rtol=0)


def _assert_paths_agree(gn, ip):
    """Agreement to solver tolerance. IPOPT's interior point stays ~1e-4 off along the nearly
    flat direction of the first, one-sample window (barrier term); every later window agrees
    to ~1e-8 or better."""
    ok = (gn.status == 0) & (ip.status == 0)
    assert ok.mean() > 0.9
    diff = np.abs(gn.x_hat[ok] - ip.x_hat[ok]).max(axis=1)
    assert diff.max() < 1e-3
    assert np.quantile(diff, 0.98) < 1e-7


@pytest.mark.parametrize("formulation", ["multiple_shooting", "single_shooting"])
def test_fast_path_agrees_with_ipopt(noisy, formulation):
    gn = _run(noisy, solver="gn", formulation=formulation, max_iter=8)
    ip = _run(noisy, solver="ipopt", formulation=formulation)
    _assert_paths_agree(gn, ip)
    assert gn.iterations is not None and gn.iterations.max() <= 8


STRUCTURED = [{"solver": "fatrop"}, {"solver": "sqp", "qpsol": "hpipm"}]


@pytest.mark.parametrize("kw", STRUCTURED, ids=["fatrop", "sqp-hpipm"])
@pytest.mark.parametrize("noise_terms", [False, True], ids=["exact", "process-noise"])
def test_structured_solvers_agree_with_ipopt_on_the_toy(noisy, kw, noise_terms):
    extra = {"process_weight": [1e4, 1e4]} if noise_terms else {}
    fast = _run(noisy, **kw, **extra)
    ip = _run(noisy, solver="ipopt", **extra)
    _assert_paths_agree(fast, ip)
    assert fast.extra["return_status"] and fast.iterations is not None
    assert fast.iterations.max() > 0


@pytest.mark.parametrize("kw", STRUCTURED, ids=["fatrop", "sqp-hpipm"])
def test_structured_solvers_agree_with_ipopt_on_the_battery(kw):
    """Thesis tuning (weak arrival on four states). The growing first windows are rank
    deficient (flat directions: solvers stop at different points of a flat valley); from the
    full window on, the solutions agree to solver tolerance."""
    pytest.importorskip("estune.models.battery")
    from estune.data.simulate import simulate
    from estune.models import get_model

    d = simulate("battery-soc", seed=0, noise=0.0003, duration=10.0 * 149)
    m = get_model("battery")
    base = {"N": 20, "rho": [1e-8, 10.0, 1e-8, 1e-8, 1e-8], "x0": [0.0, 0.9, 0.05, 0.05, 500.0]}
    ip = mhe.run(m, d, mhe.Config(**base, solver="ipopt"))
    fast = mhe.run(m, d, mhe.Config(**base, **kw))
    full = np.arange(d.T) >= 2 * base["N"]
    ok = full & (ip.status == 0) & (fast.status == 0)
    assert ok.sum() > 0.95 * full.sum()
    rel = np.abs(fast.x_hat[ok] - ip.x_hat[ok]) / m.x_nominal
    assert np.quantile(rel.max(axis=1), 0.98) < 1e-6
    assert np.abs(fast.x_hat[ok, 1] - ip.x_hat[ok, 1]).max() < 1e-5  # SOC


def test_ekf_arrival_agrees_between_paths(noisy):
    kw = {"arrival": "ekf", "arrival_Q": [1e-6, 1e-6]}
    gn = _run(noisy, solver="gn", max_iter=8, **kw)
    ip = _run(noisy, solver="ipopt", **kw)
    _assert_paths_agree(gn, ip)
    fixed = _run(noisy, solver="gn", max_iter=8)
    assert np.abs(fixed.x_hat - gn.x_hat).max() > 1e-6  # the option changes the estimate


def test_stiff_process_weight_equals_exact_dynamics(noisy):
    exact = _run(noisy, solver="ipopt")
    soft = _run(noisy, solver="ipopt", process_weight=[1e10, 1e10])
    np.testing.assert_allclose(soft.x_hat, exact.x_hat, atol=1e-4, rtol=0)
    loose = _run(noisy, solver="ipopt", process_weight=[1e2, 1e2])
    assert np.abs(loose.x_hat - exact.x_hat).max() > 1e-3


@pytest.mark.parametrize("solver", ["gn", "ipopt"])
def test_nan_measurement_is_masked_and_flagged(noisy, solver):
    m, d = noisy
    bad = d.slice()
    bad.Z = bad.Z.copy()
    bad.Z[60, 0] = np.nan
    tr = mhe.run(m, bad, mhe.Config(**{**BASE, "solver": solver}))
    assert tr.status[60] & Status.MISSING_MEASUREMENT
    assert np.all(np.isfinite(tr.x_hat))
    assert np.count_nonzero(tr.status & Status.MISSING_MEASUREMENT) == 1


def test_outlier_run_recovers_within_the_window(noisy):
    m, d = noisy
    cfg = mhe.Config(**{**BASE, "solver": "gn", "max_iter": 8})
    clean_tr = mhe.run(m, d, cfg)
    bad = d.slice()
    bad.Z = bad.Z.copy()
    bad.Z[60, 0] += 5.0
    tr = mhe.run(m, bad, cfg)
    dev = np.abs(tr.x_hat - clean_tr.x_hat).max(axis=1)
    assert dev[60] > 1e-2  # the outlier does move the estimate
    N = cfg.N
    assert dev[60 + N + 1:].max() < 0.1 * dev[60:60 + N + 1].max()


def test_failed_solve_falls_back_to_prediction_and_run_continues(noisy):
    m, d = noisy
    tr = _run(noisy, solver="ipopt", max_iter=1, tol=1e-14)
    assert np.count_nonzero(tr.status & Status.SOLVER_FAILED) > 0
    assert np.all(np.isfinite(tr.x_hat))
    k = int(np.flatnonzero(tr.status & Status.SOLVER_FAILED)[-1])
    if k > 0:
        pred = np.asarray(m.F(tr.x_hat[k - 1], d.U[k - 1])).ravel()
        np.testing.assert_allclose(tr.x_hat[k], np.clip(pred, m.x_lower, m.x_upper),
                                   atol=1e-9)


def test_trace_fields(noisy):
    tr = _run(noisy, solver="gn")
    m, d = noisy
    assert tr.x_hat.shape == (d.T, m.nx)
    assert tr.innovations is not None and tr.innovations.shape == (d.T, m.nz)
    assert tr.residuals is not None and tr.sample_time_s is not None
    assert tr.time_per_sample_s > 0 and tr.setup_s >= 0
    assert tr.to_dict()["samples"] == d.T


def test_batch_matches_single_runs():
    runs = [tank_data(80, noise=0.01, seed=s) for s in range(3)]
    m = runs[0][0]
    cfg = mhe.Config(**{**BASE, "solver": "gn"})
    batch = mhe.run_batch(m, [d for _, d in runs], cfg, [None, None, None])
    for (_, d), tb in zip(runs, batch, strict=True):
        np.testing.assert_allclose(tb.x_hat, mhe.run(m, d, cfg).x_hat, atol=1e-12)


def test_batch_gives_each_realisation_its_own_x0():
    """Each realisation of a batch starts from its own x0 at every sample of its window's
    build-up (an nx × R x0 was repmat'ed over the samples: realisation r read x0[k mod R])."""
    runs = [tank_data(80, noise=0.01, seed=s) for s in range(3)]
    m = runs[0][0]
    cfg = mhe.Config(**{**BASE, "solver": "gn"})
    x0s = [np.asarray(m.x_nominal, float) * f for f in (0.7, 1.0, 1.3)]
    batch = mhe.run_batch(m, [d for _, d in runs], cfg, x0s)
    for (_, d), x0, tb in zip(runs, x0s, batch, strict=True):
        np.testing.assert_array_equal(tb.x_hat, mhe.run(m, d, cfg, x0=x0).x_hat)


def test_jit_path_matches_vm(noisy):
    a = _run(noisy, solver="gn", jit=True)
    b = _run(noisy, solver="gn", jit=False)
    np.testing.assert_allclose(a.x_hat, b.x_hat, atol=1e-9)


@pytest.mark.parametrize(("bad", "field"), [
    ({"rho": 1.0, "P": [1, 1]}, "rho"),
    ({"arrival": "ekf"}, "arrival_Q"),
    ({"solver": "gn", "process_weight": [1, 1]}, "process_weight"),
    ({"solver": "fatrop", "formulation": "single_shooting"}, "formulation"),
    ({"solver": "sqp", "qpsol": "hpipm", "formulation": "single_shooting"}, "formulation"),
    ({"solver": "ipopt", "qpsol": "hpipm"}, "qpsol"),
    ({"solver": "sqp", "qpsol": "osqp"}, "qpsol"),
    ({"N": 0}, "N"),
    ({"rho": -1.0}, "rho"),
    ({"Q": [[1, 2], [0, 1]]}, "Q"),
])
def test_bad_config_names_the_field(bad, field):
    with pytest.raises(ValidationError, match=field):
        mhe.Config(**bad)


def test_weight_size_mismatch_names_the_field(noisy):
    m, d = noisy
    with pytest.raises(ValueError, match="rho"):
        mhe.run(m, d, mhe.Config(rho=[1.0, 2.0, 3.0], jit=False))


@pytest.mark.parametrize("name", ["ev_longitudinal", "battery"])
def test_gn_transition_jacobian_matches_ad_of_the_step(name):
    """The gn path's combined step+Jacobian (RK4 variational equations for continuous
    models) equals the model step and CasADi's AD of it at a random point."""
    import casadi as ca
    from estune.estimators.mhe_problem import ModelFunctions
    from estune.models import get_model

    m = get_model(name)
    fns = ModelFunctions(m)
    x, u = m.symbols
    ad = ca.Function("ad", [x, u], [m.F(x, u), ca.jacobian(m.F(x, u), x)])
    rng = np.random.default_rng(0)
    xv = np.abs(m.x_nominal) * (1 + 0.2 * rng.standard_normal(m.nx)) + 0.1
    uv = rng.uniform(0.5, 2.0, m.nu)
    x_next, A = (np.asarray(v) for v in fns.FA(xv, uv))
    x_ref, A_ref = (np.asarray(v) for v in ad(xv, uv))
    np.testing.assert_allclose(x_next, x_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(A, A_ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(A_ref)))
    np.testing.assert_allclose(np.asarray(fns.A(xv, uv)), A_ref, rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(A_ref)))
