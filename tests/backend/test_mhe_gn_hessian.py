"""NLP MHE with a Gauss–Newton Lagrangian Hessian (issue 17 #2): the same windows' solutions
as the exact-Hessian IPOPT path, to solver tolerance, on the toy tank and the EV friction
problem (10 RK4 sub-steps, where the exact Hessian is the expensive part)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.estimators import mhe
from estune.estimators.mhe_nlp import gauss_newton_hessian
from mhe_toys import tank_data

BASE = {"N": 8, "rho": [1.0, 0.1], "Q": 1e4, "x0": [1.2, 0.4], "jit": False}


@pytest.fixture(scope="module")
def noisy():
    return tank_data(150, noise=0.01, seed=3)


@pytest.fixture(scope="module")
def ipopt_exact(noisy):
    m, d = noisy
    return mhe.run(m, d, mhe.Config(**BASE, solver="ipopt"))


def _agree(fast, ref, tol=1e-7):
    ok = (fast.status == 0) & (ref.status == 0)
    assert ok.mean() > 0.9
    diff = np.abs(fast.x_hat[ok] - ref.x_hat[ok]).max(axis=1)
    assert diff.max() < 1e-3  # the first, one-sample window's flat direction (see test_mhe)
    assert np.quantile(diff, 0.98) < tol


@pytest.mark.parametrize("kw", [{"solver": "sqp"}, {"solver": "sqp", "qpsol": "hpipm"},
                                {"solver": "ipopt"},
                                {"solver": "sqp", "process_weight": [1e4, 1e4]}],
                         ids=["sqp-qrqp", "sqp-hpipm", "ipopt", "sqp-process-noise"])
def test_gauss_newton_hessian_reaches_the_exact_hessians_solution(noisy, ipopt_exact, kw):
    m, d = noisy
    ref = ipopt_exact
    if "process_weight" in kw:
        ref = mhe.run(m, d, mhe.Config(**BASE, solver="ipopt",
                                       process_weight=kw["process_weight"]))
    fast = mhe.run(m, d, mhe.Config(**BASE, **kw, hessian="gauss_newton"))
    _agree(fast, ref)
    assert "cpu_per_sample_s" in fast.extra


def test_the_hessian_is_two_jt_w_j():
    """On a linear residual the Gauss–Newton Hessian is the exact one."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 0)
    A = ca.DM([[1.0, 2.0, 0.0], [0.0, 1.0, -1.0]])
    W = ca.DM([[2.0, 0.5], [0.5, 1.0]])
    r = A @ x - 1
    hf = gauss_newton_hessian(x, p, ca.SX(0, 1), 2.0, [(r, W)], triangle=False)
    f = ca.bilin(W, r, r)  # = 2/2 · rᵀWr
    exact = ca.Function("h", [x], [ca.hessian(f, x)[0]])
    np.testing.assert_allclose(np.asarray(hf(np.ones(3), [], 1.0, [])),
                               np.asarray(exact(np.ones(3))), rtol=1e-14)
    tri = gauss_newton_hessian(x, p, ca.SX(0, 1), 1.0, [(r, W)], triangle=True)
    assert ca.Sparsity.is_triu(tri.sparsity_out(0))


def test_ev_sqp_with_gauss_newton_hessian_agrees_with_ipopt():
    """The EV friction problem as benchmarks/mhe_bench.py runs it, first 25 samples."""
    from estune.data.simulate import simulate
    from estune.models import get_model

    ds = simulate("ev-friction", seed=0, noise=0.01, duration=0.05, substeps=10,
                  mu_profile_kind="ramp", mu_dry=1.0, mu_wet=0.5, ramp_time=1.0,
                  noise_channels=["v"])
    model = get_model("ev_longitudinal", Ts=0.002, substeps=10)
    x0 = np.array([0.8, 2.5, 2.5, 2.5, 2.5, 0.7])
    base = {"N": 10, "P": [1.0] * 5 + [100.0], "Q": [0.1, 1.0, 1.0, 1.0, 1.0]}
    ref = mhe.run(model, ds, mhe.Config(**base, solver="ipopt"), x0=x0)
    gn = mhe.run(model, ds, mhe.Config(**base, solver="sqp", hessian="gauss_newton"), x0=x0)
    assert gn.failed_samples == 0 and ref.failed_samples == 0
    rel = np.abs(gn.x_hat - ref.x_hat) / np.abs(ref.x_hat).max(axis=0)
    assert rel.max() < 1e-6
