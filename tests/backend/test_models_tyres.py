"""Tyre formulas: slip guard, Magic Formula peak, Burckhardt, p(λ), lateral, lookup table."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from estune.models import tyres
from estune.models.tyres import (
    BurckhardtParams,
    LateralTyreParams,
    LookupTableTyre,
    MagicFormulaParams,
    SlipGuard,
)
from pydantic import ValidationError
from scipy.optimize import brentq, minimize_scalar


def test_slip_matches_definition_away_from_zero() -> None:
    assert tyres.slip(35.0, 10.0, 0.3) == pytest.approx(0.05, rel=1e-5)
    assert tyres.slip(30.0, 10.0, 0.3) == pytest.approx(-0.1, rel=1e-5)
    exact = tyres.slip(30.0, 10.0, 0.3, SlipGuard(eps=0.0))
    assert exact == pytest.approx(-0.1, rel=1e-15)


@pytest.mark.parametrize("v", [0.0, -0.5, 1e-12, 0.1])
def test_slip_guard_finite_at_and_below_zero_speed(v: float) -> None:
    omega = ca.SX.sym("omega")
    vs = ca.SX.sym("v")
    lam = tyres.slip(omega, vs, 0.3)
    f = ca.Function("f", [omega, vs], [lam, ca.gradient(lam, omega), ca.gradient(lam, vs)])
    out = [float(o) for o in f(2.0, v)]
    assert all(np.isfinite(out))
    # the denominator never drops below v_min
    assert abs(out[0]) <= (2.0 * 0.3 + abs(v)) / 0.1 + 1e-12
    assert np.isfinite(tyres.slip(2.0, v, 0.3, SlipGuard(eps=0.0)))


def test_guarded_speed_is_close_to_v_above_the_floor() -> None:
    v = np.array([1.0, 5.0, 30.0])
    np.testing.assert_allclose(tyres.guarded_speed(v), v, rtol=5e-5)
    assert tyres.guarded_speed(0.1) == pytest.approx(0.1 + 0.01 / 2)
    assert tyres.guarded_speed(-100.0) >= 0.1


def test_magic_formula_peak_is_where_the_sine_argument_reaches_pi_over_2() -> None:
    """Maximise μx numerically and compare with the closed-form optimality condition
    B atan(φ) = π/2 solved for λ. Both are computed from Table 10.1's parameters."""
    p = MagicFormulaParams()
    res = minimize_scalar(lambda lam: -tyres.magic_formula(lam, p), bounds=(0.0, 1.0),
                          method="bounded", options={"xatol": 1e-10})
    phi = np.tan(np.pi / (2 * p.B))
    x = brentq(lambda x: x - p.D * (x - np.arctan(x)) - phi, 0.0, 10.0)
    lam_closed = x / p.C - p.S_H
    assert res.x == pytest.approx(lam_closed, abs=1e-6)
    assert -res.fun == pytest.approx(p.A + p.S_V, abs=1e-9)


def test_magic_formula_peak_against_the_published_lambda_max() -> None:
    """SPEC §1.1 quotes λmax = 0.1481 for these parameters; the formula as printed peaks at
    λ ≈ 0.130. The check allows that 0.018 gap (reported in docs/models.md) and would catch
    a formula error of a different size (a wrong sign of S_H, swapped B and C, …)."""
    res = minimize_scalar(lambda lam: -tyres.magic_formula(lam), bounds=(0.0, 1.0),
                          method="bounded", options={"xatol": 1e-10})
    assert abs(res.x - 0.1481) < 0.02
    assert 0.12 < res.x < 0.14


def test_burckhardt_dry_asphalt_values_and_symmetry() -> None:
    p = BurckhardtParams()
    lam = np.array([0.0, 0.05, 0.17, 0.5])
    expected = 1.2801 * (1 - np.exp(-23.99 * lam)) - 0.52 * lam
    np.testing.assert_allclose(tyres.burckhardt(lam, p), expected, rtol=1e-12)
    np.testing.assert_allclose(tyres.burckhardt(-lam, p), -expected, rtol=1e-12)
    lam_pk, mu_pk = tyres.burckhardt_peak(p)
    res = minimize_scalar(lambda x: -tyres.burckhardt(x, p), bounds=(0, 1), method="bounded",
                          options={"xatol": 1e-10})
    assert lam_pk == pytest.approx(res.x, abs=1e-6)
    assert mu_pk == pytest.approx(-res.fun, rel=1e-9)
    assert 1.1 < mu_pk < 1.2


def test_burckhardt_holds_beyond_saturation() -> None:
    """Without the hold μ would turn negative for λ > 2.5 on dry asphalt."""
    mu = tyres.burckhardt(np.array([1.0, 3.0, 50.0]))
    np.testing.assert_allclose(mu, mu[0])
    assert mu[0] > 0.7


def test_burckhardt_surfaces() -> None:
    assert BurckhardtParams.surface("dry_asphalt") == BurckhardtParams()
    peaks = {n: tyres.burckhardt_peak(BurckhardtParams.surface(n))[1]
             for n in tyres.BURCKHARDT_SURFACES}
    assert peaks["dry_asphalt"] > peaks["wet_asphalt"] > peaks["snow"] > peaks["ice"]
    with pytest.raises(ValueError, match="surface"):
        BurckhardtParams.surface("lava")


def test_ev_shape_slope_and_oddness() -> None:
    lam = ca.SX.sym("lam")
    p = tyres.ev_shape(lam)
    slope = float(ca.Function("d", [lam], [ca.gradient(p, lam)])(0.0))
    assert slope == pytest.approx(2.5 * 6.0, rel=1e-12)
    x = np.linspace(-1, 1, 11)
    np.testing.assert_allclose(tyres.ev_shape(-x), -tyres.ev_shape(x), atol=1e-15)
    assert np.max(np.abs(tyres.ev_shape(np.linspace(-5, 5, 1001)))) <= 1.0


def test_lateral_force_and_moments() -> None:
    p = LateralTyreParams()
    Fz = 4000.0
    Fy = tyres.lateral_force(0.02, Fz, p)
    assert Fy == pytest.approx(-(33.7928 * (0.02 - 0.0056) - 0.0756) * Fz)
    assert tyres.aligning_moment(Fy, p) == pytest.approx(0.0143 * Fy)
    assert tyres.rolling_resistance_moment(Fz, 0.3, 0.01) == pytest.approx(12.0)
    alpha = tyres.sideslip_angle(10.0, 0.5, 0.1)
    assert alpha == pytest.approx(np.arctan(0.05) - 0.1, rel=1e-5)
    assert np.isfinite(tyres.sideslip_angle(0.0, 0.5, 0.0))


def test_params_reject_unknown_fields() -> None:
    with pytest.raises(ValidationError):
        MagicFormulaParams(E=1.0)
    with pytest.raises(ValidationError, match="v_min"):
        SlipGuard(v_min=0.0)


def _table() -> tuple[list[np.ndarray], dict[str, np.ndarray]]:
    lam = np.linspace(-0.5, 0.5, 11)
    alpha = np.linspace(-0.2, 0.2, 9)
    fz = np.array([2000.0, 3000.0, 4000.0, 5000.0])
    L, A, Z = np.meshgrid(lam, alpha, fz, indexing="ij")
    return [lam, alpha, fz], {"Fx": Z * np.tanh(8 * L), "Fy": -Z * np.tanh(6 * A),
                              "Mz": 0.02 * Z * np.tanh(6 * A)}


@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_lookup_table_reproduces_grid_and_differentiates(method: str) -> None:
    grid, vals = _table()
    tyre = LookupTableTyre(*grid, **vals, method=method)
    # grid points are reproduced exactly (both interpolants pass through the data)
    i, j, k = 3, 5, 2
    fx, fy, mz = tyre(grid[0][i], grid[1][j], grid[2][k])
    assert fx == pytest.approx(vals["Fx"][i, j, k], rel=1e-9, abs=1e-9)
    assert fy == pytest.approx(vals["Fy"][i, j, k], rel=1e-9, abs=1e-9)
    assert mz == pytest.approx(vals["Mz"][i, j, k], rel=1e-9, abs=1e-9)
    # in an SX graph: AD derivative equals a finite difference
    lam, alpha, fz = ca.SX.sym("lam"), ca.SX.sym("alpha"), ca.SX.sym("fz")
    Fx = tyre(lam, alpha, fz)[0]
    g = ca.Function("g", [lam, alpha, fz], [Fx, ca.gradient(Fx, lam)])
    pt = (0.13, 0.03, 3500.0)
    h = 1e-6
    fd = (float(g(pt[0] + h, *pt[1:])[0]) - float(g(pt[0] - h, *pt[1:])[0])) / (2 * h)
    assert float(g(*pt)[1]) == pytest.approx(fd, rel=1e-5)
    f = tyre.function()
    assert float(f(*pt)[0]) == pytest.approx(tyre(*pt)[0])


def test_lookup_table_bspline_is_close_to_the_smooth_truth() -> None:
    grid, vals = _table()
    tyre = LookupTableTyre(*grid, **vals, method="bspline")
    fx = tyre(0.12, 0.0, 3000.0)[0]
    assert fx == pytest.approx(3000.0 * np.tanh(8 * 0.12), rel=0.02)


def test_lookup_table_rejects_bad_input() -> None:
    grid, vals = _table()
    with pytest.raises(ValueError, match="Fy"):
        LookupTableTyre(*grid, Fx=vals["Fx"], Fy=vals["Fy"][:-1], Mz=vals["Mz"])
    with pytest.raises(ValueError, match="alpha"):
        LookupTableTyre(grid[0], grid[1][::-1], grid[2], **vals)
    with pytest.raises(ValueError, match="method"):
        LookupTableTyre(*grid, **vals, method="cubic")  # type: ignore[arg-type]
