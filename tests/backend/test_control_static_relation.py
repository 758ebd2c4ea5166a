"""Static relation of the HMPC: tyre-curve inverse on the stable branch and the per-wheel
force ↔ (F_wx, δ) round trip on a grid (SPEC §3, with the sign erratum)."""

from __future__ import annotations

import numpy as np
import pytest
from estune.control.static_relation import (
    StableBranch,
    body_forces,
    wheel_commands,
    wheel_speed_reference,
)
from estune.models.tyres import (
    BurckhardtParams,
    LateralTyreParams,
    MagicFormulaParams,
    burckhardt,
    burckhardt_peak,
    magic_formula,
)


def test_magic_formula_branch_peak_is_the_computed_0_1302_not_the_published_0_1481() -> None:
    br = StableBranch(lambda lam: magic_formula(lam, MagicFormulaParams()))
    assert br.lam_max == pytest.approx(0.1302, abs=5e-4)
    p = MagicFormulaParams()
    assert br.mu_max == pytest.approx(p.A + p.S_V, abs=1e-9)  # sin(...) = 1 at the peak
    assert br.lam_min < 0


def test_burckhardt_branch_matches_closed_form_peak() -> None:
    p = BurckhardtParams()
    br = StableBranch(lambda lam: burckhardt(lam, p))
    lam_pk, mu_pk = burckhardt_peak(p)
    assert br.lam_max == pytest.approx(lam_pk, abs=1e-7)
    assert br.mu_max == pytest.approx(mu_pk, abs=1e-9)
    assert br.lam_min == pytest.approx(-lam_pk, abs=1e-7)  # odd extension


def test_inverse_round_trip_on_the_stable_branch_and_saturation() -> None:
    mu = lambda lam: magic_formula(lam, MagicFormulaParams())
    br = StableBranch(mu)
    targets = np.linspace(br.mu_min, br.mu_max, 201)
    lam = br(targets)
    assert np.all(lam >= br.lam_min - 1e-12) and np.all(lam <= br.lam_max + 1e-12)
    np.testing.assert_allclose(mu(lam), targets, atol=1e-6)
    # well inside the branch, the inverse is the true one (unique root there)
    inner = np.linspace(br.lam_min * 0.9, br.lam_max * 0.9, 50)
    np.testing.assert_allclose(br(mu(inner)), inner, atol=1e-7)
    # infeasible demands saturate at the branch ends, never land on the unstable side
    assert br(10.0) == pytest.approx(br.lam_max)
    assert br(-10.0) == pytest.approx(br.lam_min)


def test_wheel_speed_reference() -> None:
    br = StableBranch(lambda lam: burckhardt(lam))
    Fz = 3000.0
    w, lam = wheel_speed_reference(0.5 * Fz, Fz, 20.0, 0.3, br)
    assert float(burckhardt(lam)) == pytest.approx(0.5, abs=1e-6)
    assert w == pytest.approx(20.0 * (1 + lam) / 0.3)


@pytest.mark.parametrize("shifts", [False, True])
def test_force_round_trip_on_a_grid(shifts: bool) -> None:
    lat = LateralTyreParams() if shifts else LateralTyreParams(S_Hy=0.0, S_Vy=0.0)
    Fz = 4000.0
    fx, fy, beta = np.meshgrid(np.linspace(-3000, 3000, 9), np.linspace(-3000, 3000, 9),
                               np.deg2rad([-6.0, -1.0, 0.0, 2.0, 5.0]), indexing="ij")
    F_wx, delta = wheel_commands(fx, fy, beta, Fz, lat)
    gx, gy = body_forces(F_wx, delta, beta, Fz, lat)
    np.testing.assert_allclose(gx, fx, atol=1e-6)
    np.testing.assert_allclose(gy, fy, atol=1e-6)
    # and the other way: wheel commands → forces → the same wheel commands
    F2, d2 = wheel_commands(gx, gy, beta, Fz, lat)
    np.testing.assert_allclose(F2, F_wx, atol=1e-6)
    np.testing.assert_allclose(d2, delta, atol=1e-10)


def test_sign_of_the_second_row_is_plus() -> None:
    # a pure lateral demand at β = 0 with no shifts: δ > 0 gives F_y > 0 (left), and the
    # longitudinal wheel force needed to cancel F_wy sin δ in the body x direction is > 0
    lat = LateralTyreParams(S_Hy=0.0, S_Vy=0.0)
    F_wx, delta = wheel_commands(0.0, 2000.0, 0.0, 4000.0, lat)
    assert delta > 0
    assert F_wx > 0
    F_wy = lat.C_alpha * 4000.0 * delta
    assert F_wx * np.sin(delta) + F_wy * np.cos(delta) == pytest.approx(2000.0, abs=1e-6)


def test_infeasible_load_is_an_error() -> None:
    with pytest.raises(ValueError, match="F_z"):
        wheel_commands(1e6, 0.0, 0.0, 100.0)
