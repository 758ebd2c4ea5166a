"""NMPC real-time iteration (issue 17 #3): ``solver: sqp_rti`` takes one Gauss–Newton SQP step
per sample. On a linear system with a quadratic cost that one QP is the whole problem (the
LQR input); in closed loop on the quarter car it tracks about as well as the converged IPOPT
NMPC."""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg
from estune.control.nmpc import NMPC, NMPCConfig, NMPCController, PathConstraint

A = np.array([[1.0, 0.1], [0.0, 0.98]])
B = np.array([[0.005], [0.1]])
Qm = np.diag([10.0, 1.0])
Rm = np.array([[0.5]])


def test_one_rti_step_is_the_lqr_input_on_a_linear_system() -> None:
    P = scipy.linalg.solve_discrete_are(A, B, Qm, Rm)
    K = np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A)
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    F = ca.Function("F", [x, u], [ca.DM(A) @ x + ca.DM(B) @ u])
    h = ca.Function("h", [x, u], [x])
    inf = np.full(2, np.inf)
    cfg = NMPCConfig(N=5, Q=Qm.tolist(), R=Rm.tolist(), Q_N=(P - Qm).tolist(), solver="sqp_rti")
    mpc = NMPC(F, h, cfg, u_lower=np.array([-np.inf]), u_upper=np.array([np.inf]),
               x_lower=-inf, x_upper=inf)
    for x0 in ([1.0, 0.0], [-0.3, 2.0]):
        sol = mpc.solve(np.array(x0), np.zeros(2))
        assert sol.success, sol.status
        assert sol.iterations == 1
        np.testing.assert_allclose(sol.u0, -K @ np.array(x0), rtol=1e-8, atol=1e-10)


def test_rti_tracks_the_quarter_car_reference_like_ipopt() -> None:
    from estune.control.references import stepped
    from estune.control.static_relation import StableBranch
    from estune.models import get_model

    model = get_model("quarter_car", {"tyre": "magic_formula"})

    def ref(t: np.ndarray) -> np.ndarray:
        return stepped(t, [(0.0, 20.0), (0.5, 25.0)])[:, None]

    br = StableBranch(model.friction)
    xs, us = model.symbols
    c = ca.Function("slip", [xs, us], [model.derived(xs, us)["slip"]])
    rmse = {}
    for solver in ("sqp_rti", "ipopt"):
        mpc = NMPC.from_model(model, NMPCConfig(N=10, Q=1e4, R=0.0, S=1e-3, solver=solver),
                              outputs=["v"], constraints=[PathConstraint(
                                  c, np.array([br.lam_min]), np.array([br.lam_max]))])
        ctl = NMPCController(mpc, ref, model.Ts)
        x = np.array([20.0, 20.0 / model.p.r])
        err = []
        for k in range(150):
            t = k * model.Ts
            u, sig = ctl(k, t, x)
            assert sig["mpc_ok"] == 1.0
            err.append(x[0] - float(ref(np.array([t]))[0, 0]))
            x = np.asarray(model.F(x, u)).ravel()
        rmse[solver] = float(np.sqrt(np.mean(np.square(err))))
    assert rmse["sqp_rti"] < 1.2 * rmse["ipopt"], rmse
