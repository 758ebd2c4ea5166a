"""Battery Thevenin model: Jacobians, exact discretisation, Coulomb counting, OCV curve."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.models import get_model
from estune.models.battery import DEFAULT_OCV_COEFFS, fit_ocv_polynomial, ocv_poly
from pydantic import ValidationError


def _fd_jacobians(fun: ca.Function, x: np.ndarray, u: np.ndarray,
                  rel: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central finite differences of fun(x, u) wrt x and u, step scaled per coordinate."""
    def col(arg: int, k: int) -> np.ndarray:
        base = [x.copy(), u.copy()]
        h = rel * max(1.0, abs(base[arg][k]))
        plus, minus = [b.copy() for b in base], [b.copy() for b in base]
        plus[arg][k] += h
        minus[arg][k] -= h
        return (np.array(fun(*plus)).ravel() - np.array(fun(*minus)).ravel()) / (2 * h)
    Jx = np.column_stack([col(0, k) for k in range(x.size)])
    Ju = np.column_stack([col(1, k) for k in range(u.size)])
    return Jx, Ju


def _ad_jacobians(model, fun: ca.Function) -> ca.Function:
    x, u = model.symbols
    y = fun(x, u)
    return ca.Function("J", [x, u], [ca.jacobian(y, x), ca.jacobian(y, u)])


POINTS = [
    (np.array([0.0, 0.9, 0.05, 0.05, 500.0]), np.array([1.0])),
    (np.array([0.02, 0.35, 0.08, 0.02, 2000.0]), np.array([-1.5])),
    (np.array([-0.01, 0.05, 0.03, 0.1, 150.0]), np.array([3.2])),
]


@pytest.mark.parametrize("x,u", POINTS)
def test_jacobians_match_finite_differences(x: np.ndarray, u: np.ndarray) -> None:
    m = get_model("battery")
    for fun in (m.F, m.H):
        Jx, Ju = (np.array(a) for a in _ad_jacobians(m, fun)(x, u))
        Fx, Fu = _fd_jacobians(fun, x, u)
        np.testing.assert_allclose(Jx, Fx, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(Ju, Fu, rtol=1e-5, atol=1e-9)


def test_rc_branch_is_the_exact_discretisation() -> None:
    """Constant current for one sample: U_p must follow the continuous ODE's exact solution."""
    from scipy.integrate import solve_ivp

    m = get_model("battery")
    R_p, C_p, i, up0 = 0.04, 800.0, 2.0, 0.01
    sol = solve_ivp(lambda t, y: i / C_p - y / (R_p * C_p), (0, m.Ts), [up0],
                    rtol=1e-12, atol=1e-14)
    xn = np.array(m.F([up0, 0.5, 0.05, R_p, C_p], [i])).ravel()
    assert xn[0] == pytest.approx(sol.y[0, -1], rel=1e-9)


def test_zero_current_keeps_soc_and_relaxes_up() -> None:
    m = get_model("battery")
    X = m.simulate(np.array([0.05, 0.7, 0.05, 0.05, 500.0]), np.zeros((200, 1)))
    assert np.all(X[:, 1] == 0.7)
    assert np.all(np.diff(np.abs(X[:, 0])) < 0)
    assert abs(X[-1, 0]) < 1e-6 * 0.05  # 2000 s = 80 time constants
    np.testing.assert_array_equal(X[:, 2:], np.tile([0.05, 0.05, 500.0], (200, 1)))


def test_soc_falls_by_coulomb_count() -> None:
    m = get_model("battery")
    i = 1.7
    X = m.simulate(np.array([0.0, 0.9, 0.05, 0.05, 500.0]), np.full((11, 1), i))
    expected = i * m.Ts / (3600.0 * m.p.C_n)
    np.testing.assert_allclose(-np.diff(X[:, 1]), expected, rtol=1e-12)
    # a charging current raises SOC by the same amount
    Xc = m.simulate(np.array([0.0, 0.5, 0.05, 0.05, 500.0]), np.full((3, 1), -i))
    np.testing.assert_allclose(np.diff(Xc[:, 1]), expected, rtol=1e-12)


def test_output_is_ocv_minus_drops() -> None:
    m = get_model("battery")
    x, i = np.array([0.03, 0.6, 0.07, 0.05, 500.0]), 2.0
    z = float(m.H(x, [i]))
    assert z == pytest.approx(float(m.ocv(0.6)) - 0.03 - i * 0.07, rel=1e-12)


def test_default_ocv_is_monotone_and_plausible() -> None:
    soc = np.linspace(0, 1, 2001)
    v = ocv_poly(soc, DEFAULT_OCV_COEFFS)
    assert np.all(np.diff(v) > 0)
    # an 18650 Li-ion cell rests near 4.2 V when full and 3.3-3.6 V when empty
    assert 4.15 < v[-1] < 4.25
    assert 3.3 < v[0] < 3.65


def test_dataset_coefficients_drop_in() -> None:
    m = get_model("battery", {"ocv_coeffs": [3.7, 0.5]})
    assert float(m.ocv(0.0)) == pytest.approx(3.2)
    assert float(m.ocv(1.0)) == pytest.approx(4.2)
    with pytest.raises(ValidationError, match="ocv_coeffs"):
        get_model("battery", {"ocv_coeffs": []})
    with pytest.raises(ValidationError, match="C_n"):
        get_model("battery", {"C_n": -1.0})


def test_monotone_fit_recovers_a_curve_and_enforces_monotonicity() -> None:
    rng = np.random.default_rng(0)
    soc = rng.uniform(0, 1, 300)
    truth = [3.75, 0.3, 0.05, 0.1]
    v = ocv_poly(soc, truth) + rng.normal(0, 1e-3, soc.size)
    c = fit_ocv_polynomial(soc, v, order=3)
    np.testing.assert_allclose(c, truth, atol=5e-3)
    # data with a dip: the unconstrained fit bends back, the constrained one does not
    v_dip = ocv_poly(soc, truth) - 0.2 * np.exp(-((soc - 0.5) / 0.1) ** 2)
    grid = np.linspace(0, 1, 401)
    free = fit_ocv_polynomial(soc, v_dip, order=9, monotone=False)
    assert np.any(np.diff(ocv_poly(grid, free)) < 0)
    mono = fit_ocv_polynomial(soc, v_dip, order=9)
    assert np.all(np.diff(ocv_poly(grid, mono)) > 0)
    with pytest.raises(ValueError, match="order"):
        fit_ocv_polynomial(soc[:3], v[:3], order=5)


def test_default_fit_reproduces_from_real_data(shared_datasets) -> None:
    from estune.models.fit_default_ocv import pulsed_load_rest_points

    d = shared_datasets / "nasa_randomized_battery_rw26"
    if not (d / "RW26_samples.csv.gz").exists():
        pytest.skip("RW26 samples not present")
    soc, v = pulsed_load_rest_points(d)
    assert soc.min() == 0.0 and soc.max() == 1.0
    c = fit_ocv_polynomial(soc, v, order=len(DEFAULT_OCV_COEFFS) - 1)
    grid = np.linspace(0, 1, 101)
    np.testing.assert_allclose(ocv_poly(grid, c), ocv_poly(grid, DEFAULT_OCV_COEFFS), atol=1e-6)
