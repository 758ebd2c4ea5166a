"""Four-wheel EV longitudinal model: Jacobians, physics limits, discrete stability at low speed."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.models import get_model


def _fd_jacobians(fun: ca.Function, x: np.ndarray, u: np.ndarray,
                  rel: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    def col(arg: int, k: int) -> np.ndarray:
        base = [x.copy(), u.copy()]
        h = rel * max(1.0, abs(base[arg][k]))
        plus, minus = [b.copy() for b in base], [b.copy() for b in base]
        plus[arg][k] += h
        minus[arg][k] -= h
        return (np.array(fun(*plus)).ravel() - np.array(fun(*minus)).ravel()) / (2 * h)
    return (np.column_stack([col(0, k) for k in range(x.size)]),
            np.column_stack([col(1, k) for k in range(u.size)]))


def _jac_x(model, fun: ca.Function) -> ca.Function:
    x, u = model.symbols
    y = fun(x, u)
    return ca.Function("J", [x, u], [ca.jacobian(y, x), ca.jacobian(y, u)])


POINTS = [
    (np.array([8.0, 8 / 0.3, 8 / 0.3, 8 / 0.3, 8 / 0.3, 1.0]), np.zeros(4)),  # free rolling
    (np.array([10.0, 33.4, 33.3, 34.0, 34.2, 0.8]), np.array([0.0, 0.0, 20.0, 20.0])),
    (np.array([3.0, 9.9, 10.1, 11.0, 12.5, 1.1]), np.array([0.0, 0.0, 40.0, 35.0])),
    (np.array([20.0, 66.0, 66.5, 60.0, 61.0, 0.4]), np.array([0.0, 0.0, -30.0, -30.0])),
]


@pytest.mark.parametrize("x,u", POINTS)
def test_jacobians_match_finite_differences(x: np.ndarray, u: np.ndarray) -> None:
    m = get_model("ev_longitudinal")
    for fun in (m.F, m.H, m.f_cont):
        Jx, Ju = (np.array(a) for a in _jac_x(m, fun)(x, u))
        Fx, Fu = _fd_jacobians(fun, x, u)
        np.testing.assert_allclose(Jx, Fx, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(Ju, Fu, rtol=1e-5, atol=1e-6)


def test_names_and_defaults() -> None:
    m = get_model("ev_longitudinal")
    assert m.state_names() == ["v", "omega1", "omega2", "omega3", "omega4", "mu_p"]
    assert m.input_names() == ["i1", "i2", "i3", "i4"]
    assert m.output_names() == ["v", "omega1", "omega2", "omega3", "omega4"]
    assert m.derived_names == ["slip1", "slip2", "slip3", "slip4"]
    assert m.Ts == 0.002
    lo, hi = m.x_lower[5], m.x_upper[5]
    assert 0 < lo < 0.1 and 1.0 < hi <= 2.0


def test_coast_decelerates_and_mu_p_is_constant() -> None:
    """Zero current: the wheels are braked by rolling resistance, slip turns negative, the car
    slows down, and μp stays exactly what it was."""
    m = get_model("ev_longitudinal")
    v0 = 15.0
    x0 = np.array([v0, v0 / 0.3, v0 / 0.3, v0 / 0.3, v0 / 0.3, 0.9])
    X = m.simulate(x0, np.zeros((2000, 4)))  # 4 s
    assert np.all(np.isfinite(X))
    assert np.all(np.diff(X[100:, 0]) < 0)
    # deceleration is rolling resistance plus drag, bounded by them (+5 % for wheel inertia)
    p = m.p
    decel = (X[0, 0] - X[-1, 0]) / 4.0
    lower = p.f_R * p.g * p.m / (p.m + 4 * p.J / p.r**2) + p.c_aer / p.m * X[-1, 0] ** 2
    upper = p.f_R * p.g + p.c_aer / p.m * v0**2
    assert lower * 0.95 < decel < upper * 1.05
    slips = m.variable("slip3", X, np.zeros((2000, 4)))
    assert np.all(slips[100:] < 0)
    np.testing.assert_array_equal(X[:, 5], 0.9)


def test_drive_current_accelerates() -> None:
    m = get_model("ev_longitudinal")
    x0 = np.array([5.0, 5 / 0.3, 5 / 0.3, 5 / 0.3, 5 / 0.3, 1.0])
    U = np.tile([0.0, 0.0, 30.0, 30.0], (1000, 1))
    X = m.simulate(x0, U)
    assert X[-1, 0] > 5.5
    assert np.all(m.variable("slip4", X, U)[10:] > 0)


def test_drag_constant_is_the_checked_one() -> None:
    """c = c_aer / m: at 5 m/s the drag deceleration is 4 mm/s^2, not the 12.5 m/s^2 that the
    printed c = 0.5 1/m would give."""
    m = get_model("ev_longitudinal", {"f_R": 0.0})
    v = 5.0
    x = np.array([v, v / 0.3, v / 0.3, v / 0.3, v / 0.3, 1.0])  # free rolling: zero slip
    vdot = float(m.f_cont(x, np.zeros(4))[0])
    assert vdot == pytest.approx(-0.5 / 1724.0 * v**2, rel=1e-3)


def _spectral_radius_without_mu(model, v: float, mu_p: float) -> float:
    """Spectral radius of the discrete Jacobian of F at free rolling; μp's own eigenvalue is
    exactly 1 (zero dynamics) and is left out."""
    x, u = model.symbols
    J = ca.Function("J", [x, u], [ca.jacobian(model.F(x, u), x)])
    w = v / model.p.r
    A = np.array(J([v, w, w, w, w, mu_p], np.zeros(4)))
    return float(np.max(np.abs(np.linalg.eigvals(A[:5, :5]))))


@pytest.mark.parametrize("mu_p", [1.0, 1.5])
def test_default_substeps_stable_at_one_metre_per_second(mu_p: float) -> None:
    m = get_model("ev_longitudinal")
    assert _spectral_radius_without_mu(m, 1.0, mu_p) < 1.0


def test_default_substeps_accurate_at_one_metre_per_second() -> None:
    """0.1 s from free rolling at 1 m/s matches an implicit (Radau) reference solution."""
    from scipy.integrate import solve_ivp

    m = get_model("ev_longitudinal")
    w = 1.0 / 0.3
    x0 = np.array([1.0, w, w, w, w, 1.0])
    u = np.array([0.0, 0.0, 5.0, 5.0])
    X = m.simulate(x0, np.tile(u, (51, 1)))
    xs, us = m.symbols
    jac = ca.Function("dfdx", [xs, us], [ca.jacobian(m.f_cont(xs, us), xs)])
    sol = solve_ivp(lambda t, x: np.array(m.f_cont(x, u)).ravel(), (0.0, 50 * m.Ts), x0,
                    method="Radau", rtol=1e-10, atol=1e-10, jac=lambda t, x: np.array(jac(x, u)))
    np.testing.assert_allclose(X[-1], sol.y[:, -1], rtol=1e-4, atol=1e-6)


def test_single_rk4_step_is_unstable_at_low_speed() -> None:
    """The reason for sub-steps (SPEC §1.3): one RK4 step per 2 ms diverges at 1 m/s."""
    m = get_model("ev_longitudinal", substeps=1)
    assert _spectral_radius_without_mu(m, 1.0, 1.0) > 1.0
    # the continuous fastest eigenvalue is about -2 200 1/s there
    x, u = m.symbols
    Jc = ca.Function("Jc", [x, u], [ca.jacobian(m.f_cont(x, u), x)])
    w = 1.0 / 0.3
    lam = np.linalg.eigvals(np.array(Jc([1.0, w, w, w, w, 1.0], np.zeros(4))))
    assert -2600 < lam.real.min() < -2000


def test_slip_guard_finite_at_standstill() -> None:
    m = get_model("ev_longitudinal")
    x = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    u = np.array([0.0, 0.0, 10.0, 10.0])
    assert np.all(np.isfinite(np.array(m.f_cont(x, u))))
    assert np.all(np.isfinite(np.array(m.D(x, u))))
    x_sym, u_sym = m.symbols
    J = ca.Function("J", [x_sym, u_sym], [ca.jacobian(m.F(x_sym, u_sym), x_sym)])
    assert np.all(np.isfinite(np.array(J(x, u))))


def test_load_split_shifts_the_braking_force_but_not_the_total_weight() -> None:
    m = get_model("ev_longitudinal", {"front_share": 0.6})
    loads = m.wheel_loads()
    assert sum(loads) == pytest.approx(m.p.m * m.p.g)
    assert loads[0] == pytest.approx(0.3 * m.p.m * m.p.g)
    even = get_model("ev_longitudinal")
    assert even.wheel_loads() == pytest.approx([even.p.m * even.p.g / 4] * 4)
    # same slip on every wheel: the vehicle force does not depend on the split
    x = np.array([10.0, 35.0, 35.0, 35.0, 35.0, 1.0])
    assert float(m.f_cont(x, np.zeros(4))[0]) == pytest.approx(
        float(even.f_cont(x, np.zeros(4))[0]), rel=1e-12)
