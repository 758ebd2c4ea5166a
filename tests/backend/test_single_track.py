"""Single-track model: AD Jacobian against finite differences, straight-line coasting,
a constant-steer circle, lookup-table tyres and parameter errors."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.control.closed_loop import simulate_closed_loop
from estune.control.pid import PID, PIDConfig
from estune.models import get_model
from estune.models.single_track import SingleTrack
from estune.models.tyres import LookupTableTyre, MagicFormulaParams, magic_formula


def _state(v: float = 15.0, lam: float = 0.02) -> np.ndarray:
    w = v * (1 + lam) / 0.3
    return np.array([v, 0.3, 0.1, w, 0.02, 0.1, w * 0.99, -0.01, -0.05, 5.0, 1.0, 0.2])


def _fd_check(m: SingleTrack, x0: np.ndarray, u0: np.ndarray) -> None:
    x, u = m.symbols
    f = m.f_cont
    J = ca.Function("J", [x, u], [ca.jacobian(m.rhs(x, u), x), ca.jacobian(m.rhs(x, u), u)])
    Ax, Au = (np.array(a) for a in J(x0, u0))
    for M, z0, is_x in ((Ax, x0, True), (Au, u0, False)):
        for j in range(z0.size):
            h = 1e-6 * max(1.0, abs(z0[j]))
            zp, zm = z0.copy(), z0.copy()
            zp[j] += h
            zm[j] -= h
            fp = np.array(f(zp, u0) if is_x else f(x0, zp)).ravel()
            fm = np.array(f(zm, u0) if is_x else f(x0, zm)).ravel()
            np.testing.assert_allclose(M[:, j], (fp - fm) / (2 * h), rtol=1e-5,
                                       atol=1e-4 * max(1.0, np.abs(M[:, j]).max()))


def test_jacobian_matches_finite_differences_magic_formula() -> None:
    m = get_model("single_track")
    _fd_check(m, _state(), np.array([200.0, 10.0, -150.0, -5.0]))  # type: ignore[arg-type]


def _smooth_table() -> LookupTableTyre:
    lam = np.linspace(-0.2, 0.2, 9)
    alpha = np.deg2rad(np.linspace(-10, 10, 9))
    fz = np.array([1000.0, 2000.0, 3000.0, 4000.0])
    L, A, Z = np.meshgrid(lam, alpha, fz, indexing="ij")
    mu = magic_formula(L, MagicFormulaParams())
    return LookupTableTyre(lam, alpha, fz, mu * Z, 20.0 * A * Z, -0.03 * 20.0 * A * Z,
                           method="bspline")


def test_jacobian_matches_finite_differences_lookup_table() -> None:
    m = SingleTrack({"tyre": "lookup_table"}, tyre_table=_smooth_table())
    _fd_check(m, _state(), np.array([200.0, 10.0, -150.0, -5.0]))


def test_lookup_table_signs_follow_the_rig_axes() -> None:
    # table in SAE axes: F_y,SAE = 20 α_SAE F_z; the model's F_y (thesis axes) = −F_y,SAE(−α)
    m = SingleTrack({"tyre": "lookup_table"}, tyre_table=_smooth_table())
    fx, fy, mz = m.tyre_forces(ca.DM(0.05), ca.DM(0.02), 8000.0)
    assert float(fy) == pytest.approx(20.0 * 0.02 * 8000.0, rel=1e-3)
    assert float(mz) == pytest.approx(0.03 * 20.0 * 0.02 * 8000.0, rel=1e-3)
    assert float(fx) == pytest.approx(float(magic_formula(0.05)) * 8000.0, rel=1e-3)


def test_straight_line_coast_decelerates_by_drag_and_rolling_resistance() -> None:
    m = get_model("single_track")
    v0 = 15.0
    x0 = np.array([v0, 0, 0, v0 / 0.3, 0, 0, v0 / 0.3, 0, 0, 0, 0, 0])
    X = m.simulate(x0, np.zeros((3001, 4)))
    v = X[:, 0]
    assert np.all(np.diff(v[100:]) < 0)
    p = m.p  # type: ignore[attr-defined]
    decel = (v[1000] - v[2000]) / 1.0
    expected = p.c_aer * v[1500] ** 2 / p.m + p.f_R * p.g  # drag + rolling (through the wheels)
    assert decel == pytest.approx(expected, rel=0.1)
    assert abs(X[-1, 10]) < 0.1 and abs(X[-1, 11]) < 0.01  # stays (almost) straight
    assert X[-1, 9] == pytest.approx(np.trapezoid(v, dx=m.Ts), rel=1e-3)


class _SteerHold:
    """PD steering loops holding δ1, δ2; traction torque balancing rolling resistance."""

    def __init__(self, d1: float, Ts: float) -> None:
        cfg = PIDConfig(kp=3000.0, ki=3000.0, kd=60.0, u_min=-500, u_max=500)
        self.pids = (PID(cfg, Ts), PID(cfg, Ts))
        self.d1 = d1

    def reset(self) -> None:
        for p in self.pids:
            p.reset()

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        ts1 = self.pids[0].step(self.d1, x[4])
        ts2 = self.pids[1].step(0.0, x[7])
        return np.array([60.0, ts1, 60.0, ts2]), {}


def test_constant_steer_drives_a_circle_of_the_kinematic_radius() -> None:
    m = get_model("single_track")
    v0, d1 = 10.0, 0.03
    x0 = np.array([v0, 0, 0, v0 / 0.3, 0, 0, v0 / 0.3, 0, 0, 0, 0, 0])
    res = simulate_closed_loop(m, _SteerHold(d1, m.Ts), x0, 12.0)
    assert res.completed
    X, Y = res.X[6000:, 9], res.X[6000:, 10]
    # algebraic circle fit: x² + y² + D x + E y + F = 0
    A = np.column_stack([X, Y, np.ones_like(X)])
    D, E, F = np.linalg.lstsq(A, -(X**2 + Y**2), rcond=None)[0]
    R = np.sqrt(D**2 / 4 + E**2 / 4 - F)
    L = m.p.a + m.p.b  # type: ignore[attr-defined]
    # equal front/rear Cα*-per-load: neutral steer, R ≈ L / δ (86.7 m)
    assert R == pytest.approx(L / d1, rel=0.1)
    assert res.X[-1, 2] == pytest.approx(res.X[-1, 0] / R, rel=0.1)  # ωz = v / R
    assert res.X[-1, 2] > 0  # δ > 0 turns left


def test_lookup_tyre_without_table_is_an_error() -> None:
    with pytest.raises(ValueError, match="tyre"):
        SingleTrack({"tyre": "lookup_table"})
    with pytest.raises(ValueError, match="Iz"):
        get_model("single_track", {"Iz": -1.0})
