"""Quarter-car model: Jacobians, rolling-resistance limit, slip, options, discrete stability."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.models import get_model
from estune.models.quarter_car import QuarterCar, QuarterCarCurrent
from pydantic import ValidationError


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


POINTS = [  # free rolling (λ = 0), traction, braking, spinning wheel (below the hold at 1)
    (np.array([12.0, 40.0]), np.array([0.0])),
    (np.array([20.0, 70.0]), np.array([300.0])),
    (np.array([15.0, 45.0]), np.array([-400.0])),
    (np.array([5.0, 30.0]), np.array([1500.0])),
]


@pytest.mark.parametrize("tyre", ["burckhardt", "magic_formula"])
@pytest.mark.parametrize("x,u", POINTS)
def test_jacobians_match_finite_differences(tyre: str, x: np.ndarray, u: np.ndarray) -> None:
    m = get_model("quarter_car", {"tyre": tyre})
    xs, us = m.symbols
    for fun in (m.F, m.H, m.f_cont):
        y = fun(xs, us)
        J = ca.Function("J", [xs, us], [ca.jacobian(y, xs), ca.jacobian(y, us)])
        Jx, Ju = (np.array(a) for a in J(x, u))
        Fx, Fu = _fd_jacobians(fun, x, u)
        # at λ = 0 the odd Burckhardt extension is only C¹, so differences carry an O(h) error
        rtol = 1e-4 if x[1] * 0.3 == x[0] else 1e-5
        np.testing.assert_allclose(Jx, Fx, rtol=rtol, atol=1e-7)
        np.testing.assert_allclose(Ju, Fu, rtol=rtol, atol=1e-7)


def test_coasting_without_drag_decelerates_by_rolling_resistance_only() -> None:
    """T = 0, no drag: in steady coasting the tyre force balances the rolling-resistance moment,
    μ = −f_R, so the car decelerates at f_R g (slightly less while the wheel's own inertia
    is being slowed: effective mass m + J / r²)."""
    m = get_model("quarter_car", {"c_aer": 0.0})
    p = m.p
    X = m.simulate(np.array([20.0, 20.0 / p.r]), np.zeros((501, 1)))  # 5 s
    a = -np.diff(X[100:, 0]) / m.Ts
    expected = p.f_R * p.g * p.m / (p.m + p.J / p.r**2)
    np.testing.assert_allclose(a, expected, rtol=1e-3)
    lam = m.variable("slip", X, np.zeros((501, 1)))
    assert np.all(lam[100:] < 0)


def test_drive_torque_accelerates_and_slip_is_positive() -> None:
    m = get_model("quarter_car")
    U = np.full((300, 1), 400.0)
    X = m.simulate(np.array([10.0, 10.0 / 0.3]), U)
    assert X[-1, 0] > 10.5
    lam = m.variable("slip", X, U)
    assert np.all(lam[5:] > 0) and np.all(lam < 0.1)


def test_p_control_from_low_speed_stays_finite_and_reaches_the_reference() -> None:
    """The slip-estimation scenario: T = k_p (20 − v) from 1 m/s with the wheel spinning up."""
    m = get_model("quarter_car")
    x = np.array([1.0, 5.0])
    lam_max = 0.0
    for _ in range(3000):
        u = np.array([100.0 * (20.0 - x[0])])
        x = np.array(m.F(x, u)).ravel()
        lam_max = max(lam_max, float(m.D(x, u)))
        assert np.all(np.isfinite(x))
    assert x[0] == pytest.approx(20.0, abs=0.5)
    assert lam_max > 1.0  # the wheel spun at first, as in the thesis's Fig. 7.1


def test_current_input_option() -> None:
    m = get_model("quarter_car", {"input": "current"})
    assert isinstance(m, QuarterCarCurrent)
    assert m.input_names() == ["i"]
    t = get_model("quarter_car")
    assert type(t) is QuarterCar and t.input_names() == ["T"]
    x = np.array([10.0, 34.0])
    np.testing.assert_allclose(np.array(m.f_cont(x, [4.0])), np.array(t.f_cont(x, [200.0])))
    with pytest.raises(ValidationError, match="input"):
        get_model("quarter_car", {"input": "voltage"})


def test_names_outputs_and_slip_guard() -> None:
    m = get_model("quarter_car")
    assert m.state_names() == ["v", "omega"] and m.output_names() == ["omega"]
    assert m.derived_names == ["slip"] and m.Ts == 0.01
    assert float(m.H([12.0, 41.0], [0.0])) == 41.0
    assert np.all(np.isfinite(np.array(m.f_cont([0.0, 3.0], [100.0]))))
    assert np.isfinite(float(m.D([0.0, 3.0], [100.0])))


_RK4_REAL_AXIS_LIMIT = 2.785  # classic RK4 is stable for real h·λ in [−2.785, 0]


def _reference(model, x0, u, t_end: float) -> np.ndarray:
    """Stiff-accurate reference solution of the continuous model (implicit Radau)."""
    from scipy.integrate import solve_ivp

    xs, us = model.symbols
    jac = ca.Function("dfdx", [xs, us], [ca.jacobian(model.f_cont(xs, us), xs)])
    sol = solve_ivp(lambda t, x: np.array(model.f_cont(x, u)).ravel(), (0.0, t_end),
                    np.asarray(x0, float), method="Radau", rtol=1e-10, atol=1e-10,
                    jac=lambda t, x: np.array(jac(x, u)))
    return sol.y[:, -1]


def _fast_eigenvalue(model, x: list[float]) -> float:
    xs, us = model.symbols
    Jc = ca.Function("Jc", [xs, us], [ca.jacobian(model.f_cont(xs, us), xs)])
    return float(np.linalg.eigvals(np.array(Jc(x, [0.0]))).real.min())


def test_fast_eigenvalue_matches_the_analysis() -> None:
    """At free rolling the wheel-spin eigenvalue is −μ'(0) g (1 + m r²/J) / v: stiff."""
    m = get_model("quarter_car")
    p = m.p
    mu_slope = p.burckhardt.theta1 * p.burckhardt.theta2 - p.burckhardt.theta3
    expected = -mu_slope * p.g * (1 + p.m * p.r**2 / p.J) / 2.0
    assert _fast_eigenvalue(m, [2.0, 2.0 / 0.3]) == pytest.approx(expected, rel=1e-4)


@pytest.mark.parametrize("tyre,v_min", [("burckhardt", 2.0), ("magic_formula", 3.0)])
def test_default_substeps_are_stable_and_accurate_at_low_speed(tyre: str, v_min: float) -> None:
    """Coasting from free rolling at low speed: with the default sub-steps the RK4 step is
    inside its stability interval, the linearised map is contractive at the quasi-steady
    slip, and one sample matches an implicit (Radau) reference; one RK4 step per sample is not."""
    m = get_model("quarter_car", {"tyre": tyre})
    x0 = [v_min, v_min / 0.3]
    h = m.Ts / m.substeps
    assert h * abs(_fast_eigenvalue(m, x0)) < _RK4_REAL_AXIS_LIMIT
    x_settled = _reference(m, x0, [0.0], 0.05)  # fast mode settled
    xs, us = m.symbols
    J = ca.Function("J", [xs, us], [ca.jacobian(m.F(xs, us), xs)])
    assert np.max(np.abs(np.linalg.eigvals(np.array(J(x_settled, [0.0]))))) < 1.0
    for x in (np.array(x0), x_settled):
        np.testing.assert_allclose(np.array(m.F(x, [0.0])).ravel(),
                                   _reference(m, x, [0.0], m.Ts), rtol=1e-4)
    one = get_model("quarter_car", {"tyre": tyre}, substeps=1)
    assert m.Ts * abs(_fast_eigenvalue(one, x0)) > _RK4_REAL_AXIS_LIMIT
    err = np.abs(np.array(one.F(x0, [0.0])).ravel() - _reference(m, x0, [0.0], m.Ts))
    assert err[1] > 0.1  # rad/s: the wheel speed is visibly wrong after one sample
