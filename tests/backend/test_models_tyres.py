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


def test_burckhardt_slope_at_zero_slip_from_ad() -> None:
    """AD through the odd extension must give θ1 θ2 − θ3 at λ = 0 (not the 0 that
    d/dλ[sign(λ) f(|λ|)] gives there), and match finite differences either side."""
    p = BurckhardtParams()
    lam = ca.SX.sym("lam")
    g = ca.Function("g", [lam], [ca.gradient(tyres.burckhardt(lam, p), lam)])
    assert float(g(0.0)) == pytest.approx(p.theta1 * p.theta2 - p.theta3, rel=1e-12)
    for x0 in (-0.3, -0.02, 0.02, 0.3, 1.5):
        h = 1e-7
        fd = (tyres.burckhardt(x0 + h, p) - tyres.burckhardt(x0 - h, p)) / (2 * h)
        assert float(g(x0)) == pytest.approx(fd, rel=1e-5, abs=1e-7)


def test_burckhardt_holds_beyond_saturation() -> None:
    """Without the hold μ would turn negative for λ > 2.5 on dry asphalt."""
    mu = tyres.burckhardt(np.array([1.0, 3.0, 50.0]))
    np.testing.assert_allclose(mu, mu[0])
    assert mu[0] > 0.7


# Round peak values (λmax, μmax) that the literature coefficients reproduce; a typo in one
# coefficient moves the computed peak off them.
_PUBLISHED_PEAKS = {"dry_asphalt": (0.17, 1.17), "wet_asphalt": (0.13, 0.80),
                    "dry_concrete": (0.16, 1.09), "dry_cobblestone": (0.40, 1.00),
                    "wet_cobblestone": (0.14, 0.38), "snow": (0.06, 0.19)}


def test_burckhardt_surfaces() -> None:
    assert BurckhardtParams.surface("dry_asphalt") == BurckhardtParams()
    for name, (lam_pk, mu_pk) in _PUBLISHED_PEAKS.items():
        lam, mu = tyres.burckhardt_peak(BurckhardtParams.surface(name))
        assert lam == pytest.approx(lam_pk, abs=0.005), name
        assert mu == pytest.approx(mu_pk, abs=0.005), name
    # ice (θ3 = 0) still rises at the hold: μ ≈ θ1 there
    assert tyres.burckhardt_peak(BurckhardtParams.surface("ice")) == pytest.approx((1.0, 0.05))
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
    # numpy arrays are evaluated point by point; MX graphs work too
    lams = np.array([0.13, -0.2, 0.4])
    fx_vec = tyre(lams, 0.03, 3500.0)[0]
    assert fx_vec.shape == (3,)
    np.testing.assert_allclose(fx_vec, [tyre(v, 0.03, 3500.0)[0] for v in lams], rtol=1e-12)
    xm = ca.MX.sym("x", 3)
    fm = ca.Function("fm", [xm], [tyre(xm[0], xm[1], xm[2])[0]])
    assert float(fm(pt)) == pytest.approx(tyre(*pt)[0], rel=1e-12)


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


def test_lookup_table_from_scattered_samples() -> None:
    rng = np.random.default_rng(1)
    n = 1500
    lam = rng.uniform(-0.3, 0.3, n)
    alpha = rng.uniform(-0.15, 0.15, n)
    fz = rng.uniform(1000, 5000, n)
    tyre = LookupTableTyre.from_samples(
        lam, alpha, fz, fz * np.tanh(8 * lam), -fz * np.tanh(6 * alpha), 0.0 * fz,
        lam_grid=np.linspace(-0.3, 0.3, 25), alpha_grid=np.linspace(-0.15, 0.15, 7),
        fz_grid=[1000.0, 3000.0, 5000.0])
    fx, fy, _ = tyre(0.1, 0.05, 3000.0)
    assert fx == pytest.approx(3000 * np.tanh(0.8), rel=0.03)
    assert fy == pytest.approx(-3000 * np.tanh(0.3), rel=0.03)
    with pytest.raises(ValueError, match="Fy"):
        LookupTableTyre.from_samples(lam, alpha, fz, fz, fz[:-1], fz, lam_grid=[0, 1],
                                     alpha_grid=[0, 1], fz_grid=[0, 1])


def test_lookup_table_from_the_tyre_test_rig(shared_datasets) -> None:
    """Drive/brake sweeps of the TTC data: the table follows the measured F_x at the highest
    load and zero slip angle (SAE signs as distributed: F_z < 0 under load)."""
    import pandas as pd

    f = shared_datasets / "ttc_tire_deidentified" / "drivebrake_decimated10.csv"
    if not f.exists():
        pytest.skip("TTC drive/brake data not present")
    d = pd.read_csv(f)
    d = d[(d.P.between(80, 86)) & (d.IA.abs() < 0.5)]
    tyre = LookupTableTyre.from_samples(
        d.SL.to_numpy(), np.deg2rad(d.SA.to_numpy()), -d.FZ.to_numpy(),
        d.FX.to_numpy(), d.FY.to_numpy(), d.MZ.to_numpy(),
        lam_grid=np.linspace(-0.15, 0.12, 28), alpha_grid=np.deg2rad([-5.0, -2.5, 0.0]),
        fz_grid=[520.0, 1650.0, 2180.0, 2735.0])
    near = d[(d.SA.abs() < 0.5) & (d.FZ.between(-2800, -2650)) & (d.SL.between(0.08, 0.10))]
    assert len(near) >= 5
    fx = tyre(0.09, 0.0, 2735.0)[0]
    assert fx == pytest.approx(near.FX.mean(), rel=0.05)
    assert fx > 1000.0  # traction at positive slip
