"""NMPC against the unconstrained LQR solution on a linear system, bounds, warm start."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from estune.control.nmpc import NMPC, NMPCConfig, PathConstraint
from pydantic import ValidationError

# discretised double integrator with a little damping, Ts = 0.1
A = np.array([[1.0, 0.1], [0.0, 0.98]])
B = np.array([[0.005], [0.1]])
Qm = np.diag([10.0, 1.0])
Rm = np.array([[0.5]])


def _linear(config: NMPCConfig, **kw: object) -> NMPC:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    F = ca.Function("F", [x, u], [ca.DM(A) @ x + ca.DM(B) @ u])
    h = ca.Function("h", [x, u], [x])
    inf = np.full(2, np.inf)
    return NMPC(F, h, config, u_lower=np.array([-np.inf]), u_upper=np.array([np.inf]),
                x_lower=-inf, x_upper=inf, **kw)  # type: ignore[arg-type]


def _lqr() -> tuple[np.ndarray, np.ndarray]:
    P = scipy.linalg.solve_discrete_are(A, B, Qm, Rm)
    K = np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A)
    return P, K


@pytest.mark.parametrize("solver", ["ipopt", "sqpmethod"])
def test_first_input_equals_lqr_with_riccati_terminal_cost(solver: str) -> None:
    # Σ_{k=1}^{N} x'Qx + u'Ru + x_N'(P − Q)x_N = infinite-horizon LQR cost minus x0'Qx0,
    # so the first input is exactly −K x0 for any N.
    P, K = _lqr()
    cfg = NMPCConfig(N=5, Q=Qm.tolist(), R=Rm.tolist(), Q_N=(P - Qm).tolist(), solver=solver,
                     tol=1e-10)
    mpc = _linear(cfg)
    for x0 in ([1.0, 0.0], [-0.3, 2.0]):
        sol = mpc.solve(np.array(x0), np.zeros(2))
        assert sol.success, sol.status
        np.testing.assert_allclose(sol.u0, -K @ np.array(x0), rtol=1e-6, atol=1e-8)
        # the whole predicted input sequence follows the LQR feedback
        np.testing.assert_allclose(sol.U[1], -K @ sol.X[1], rtol=1e-6, atol=1e-8)


def test_long_horizon_without_terminal_cost_approaches_lqr() -> None:
    _, K = _lqr()
    x0 = np.array([1.0, -0.5])
    gaps = []
    for N in (3, 60):
        mpc = _linear(NMPCConfig(N=N, Q=Qm.tolist(), R=Rm.tolist(), tol=1e-10))
        gaps.append(float(np.abs(mpc.solve(x0, np.zeros(2)).u0 + K @ x0)[0]))
    assert gaps[1] < 1e-6 < gaps[0]


def test_input_bound_is_respected_and_active() -> None:
    mpc = _linear(NMPCConfig(N=10, Q=Qm.tolist(), R=Rm.tolist(), u_lower=[-0.5],
                             u_upper=[0.5]))
    sol = mpc.solve(np.array([5.0, 0.0]), np.zeros(2))
    assert sol.success
    assert np.all(sol.U <= 0.5 + 1e-7) and np.all(sol.U >= -0.5 - 1e-7)
    assert sol.u0[0] == pytest.approx(-0.5, abs=1e-6)


def test_path_constraint_bounds_predicted_speed() -> None:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    c = ca.Function("c", [x, u], [x[1]])
    mpc = _linear(NMPCConfig(N=15, Q=[10.0, 0.0], R=0.01),
                  constraints=[PathConstraint(c, np.array([-0.2]), np.array([0.2]))])
    sol = mpc.solve(np.array([2.0, 0.0]), np.zeros(2))
    assert sol.success
    assert np.abs(sol.X[:, 1]).max() <= 0.2 + 1e-6
    assert np.abs(sol.X[:, 1]).max() > 0.19  # the constraint is what limits the speed


def test_input_increment_weight_uses_previous_input() -> None:
    cfg = NMPCConfig(N=5, Q=[1.0, 0.0], R=0.0, S=100.0, solver="sqpmethod")
    mpc = _linear(cfg)
    a = mpc.solve(np.array([1.0, 0.0]), np.zeros(2), u_prev=np.array([0.0])).u0[0]
    mpc.reset()
    b = mpc.solve(np.array([1.0, 0.0]), np.zeros(2), u_prev=np.array([-3.0])).u0[0]
    assert b < a - 1.0  # a heavy Δu weight keeps u0 near the previous input


def test_tracks_reference_trajectory_and_warm_start_reduces_iterations() -> None:
    mpc = _linear(NMPCConfig(N=20, Q=[100.0, 0.0], R=1e-3, solver="ipopt"))
    x = np.zeros(2)
    iters = []
    for _ in range(30):
        sol = mpc.solve(x, np.array([1.0, 0.0]))
        iters.append(sol.iterations)
        x = A @ x + B @ sol.u0
    assert x[0] == pytest.approx(1.0, abs=0.05)
    assert np.mean(iters[5:]) < iters[0]


def test_config_errors_name_the_field() -> None:
    with pytest.raises(ValidationError, match="R"):
        NMPCConfig(R=-1.0)
    with pytest.raises(ValueError, match="Q: diagonal has 3 entries"):
        _linear(NMPCConfig(Q=[1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="u_lower: must not exceed"):
        _linear(NMPCConfig(u_lower=[1.0], u_upper=[0.0]))
    with pytest.raises(ValueError, match="r: expected"):
        _linear(NMPCConfig(N=3)).solve(np.zeros(2), np.zeros(5))
