"""Landing-gear model: Lagrangian equations against independent checks, regressor, simulator."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from estune.data.simulate import SIMULATORS, simulate
from estune.data.simulate_landing_gear import drop_test, held_equilibrium_angle
from estune.models import get_model
from estune.models.landing_gear import PARAMETER_NAMES, LandingGear


def _energy(p, X: np.ndarray) -> np.ndarray:
    """Kinetic + potential energy written out by hand from the body positions (not from the
    model's Lagrangian): pivot (0, z), strut midpoint and hub on the strut at angle θ."""
    z, th, _, zd, thd, phd = X.T
    L = p.L
    vb2 = (L / 2 * np.cos(th) * thd) ** 2 + (zd + L / 2 * np.sin(th) * thd) ** 2
    vw2 = (L * np.cos(th) * thd) ** 2 + (zd + L * np.sin(th) * thd) ** 2
    kinetic = (0.5 * p.m * zd**2 + 0.5 * p.m_b * vb2 + 0.5 * p.I_b * thd**2 + 0.5 * p.m_w * vw2
               + 0.5 * p.J * phd**2)
    potential = p.g * (p.m * z + p.m_b * (z - L / 2 * np.cos(th)) + p.m_w * (z - L * np.cos(th)))
    return kinetic + potential + 0.5 * p.k * (th - p.theta0) ** 2  # type: ignore[no-any-return]


def test_combined_parameters_match_spec() -> None:
    theta = LandingGear().true_parameters
    assert list(theta) == list(PARAMETER_NAMES)
    expected = {"M1": 10200.0, "M2": 126.0, "M3": 150.0, "k": 450e3, "b": 90e3}
    for name, value in expected.items():
        assert theta[name] == pytest.approx(value, rel=1e-12), name


def test_energy_is_conserved_without_damping_contact_or_braking() -> None:
    """b = 0, c = 0, high above the ground: the Lagrangian equations must conserve the
    hand-written energy along a trajectory with the strut swinging and the wheel spinning."""
    model = LandingGear({"b": 0.0, "c": 0.0}, Ts=1e-3, substeps=4)
    x0 = np.array([200.0, 0.6, 0.0, 0.5, 2.0, 30.0])  # far from the ground for 2 s
    X = model.simulate(x0, np.zeros((2001, 1)))
    zw = X[:, 0] - model.p.L * np.cos(X[:, 1])
    assert zw.min() > model.p.R + 1.0, "the test trajectory must stay clear of the ground"
    E = _energy(model.p, X)
    swing = np.ptp(0.5 * model.p.k * (X[:, 1] - model.p.theta0) ** 2)
    assert swing > 1e3, "the strut must actually oscillate"
    assert np.ptp(X[:, 0]) > 10.0, "the gear must actually fall"
    scale = np.ptp(model.p.g * model.p.combined()["M1"] * X[:, 0])
    assert np.max(np.abs(E - E[0])) < 1e-8 * scale


def test_damper_dissipates_energy() -> None:
    model = LandingGear({"c": 0.0}, Ts=1e-3, substeps=4)
    X = model.simulate(np.array([200.0, 0.6, 0.0, 0.0, 2.0, 0.0]), np.zeros((500, 1)))
    E = _energy(model.p, X)
    assert np.all(np.diff(E) < 1e-6 * abs(E[0]))
    assert E[-1] < E[0] - 1e3


def test_free_fall_and_wheel_equation() -> None:
    """In the air: z̈ = −g at the spring's neutral angle; J φ̈ + c φ̇ = −T."""
    model = LandingGear()
    x = np.array([10.0, model.p.theta0, 0.0, 0.0, 0.0, 20.0])
    xd = np.asarray(model.f_cont(x, [100.0])).ravel()
    assert xd[3] == pytest.approx(-model.p.g, rel=1e-12)
    assert xd[4] == pytest.approx(0.0, abs=1e-12)
    assert xd[5] == pytest.approx((-model.p.c * 20.0 - 100.0) / model.p.J, rel=1e-12)


def test_regressor_matches_a_hand_derivation_of_the_two_rows() -> None:
    """The z and θ rows derived by hand from the same Lagrangian (independently of the code):
    z:  M1 (z̈ + g) + M3/2 (θ̈ sin θ + θ̇² cos θ) = F_z
    θ:  M2 θ̈ + M3/2 (z̈ + g) sin θ + k (θ − θ0) + b θ̇ = F_z L sin θ + F_b L cos θ
    (the thesis prints −θ̈ sin θ and no ½: SPEC erratum)."""
    model = LandingGear()
    f = model.regressor_functions()
    rng = np.random.default_rng(3)
    p = model.p
    for _ in range(5):
        th, zd, thd, zdd, thdd, Fz, Fb = rng.normal(size=7) * [0.3, 1, 1, 5, 50, 1e5, 3e4]
        Phi, F = f([0, th, 0], [zd, thd, 0], [zdd, thdd, 0], Fz, Fb, 0.0)
        Phi, F = np.asarray(Phi), np.asarray(F).ravel()
        s, c = math.sin(th), math.cos(th)
        hand = np.array([[zdd + p.g, 0, 0.5 * (thdd * s + thd**2 * c), 0, 0],
                         [0, thdd, 0.5 * (zdd + p.g) * s, th - p.theta0, thd]])
        np.testing.assert_allclose(Phi, hand, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(F, [Fz, Fz * p.L * s + Fb * p.L * c], rtol=1e-12)


def test_regressor_depends_only_on_the_combined_parameters() -> None:
    """m_w (any split of mass between strut and wheel) drops out of Φ and F."""
    f = LandingGear().regressor_functions()
    args = ([0, 0.4, 0], [1.2, -0.7, 0], [3.0, 40.0, 0], 1.1e5, 2.0e4)
    Phi0, F0 = f(*args, 0.0)
    Phi1, F1 = f(*args, 57.0)
    np.testing.assert_allclose(np.asarray(Phi1), np.asarray(Phi0), rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(np.asarray(F1), np.asarray(F0), rtol=1e-11, atol=1e-6)


@pytest.fixture(scope="module")
def clean_drop():
    return drop_test(seed=0, noise=0.0, dt=1e-3)


def test_drop_test_is_a_drop(clean_drop) -> None:
    d = clean_drop
    model = LandingGear(Ts=d.dt)
    i = d.output_names.index
    Fz = d.Z[:, i("Fz")]
    assert Fz[0] == 0.0 and Fz.max() > 2 * model.p.combined()["M1"] * model.p.g
    # settled at the end: the ground carries the whole weight (vertical momentum balance)
    assert Fz[-1] == pytest.approx(model.p.combined()["M1"] * model.p.g, rel=0.01)
    # starts held at rest, wheel spinning backwards, strut at the held equilibrium
    assert d.X[0, 3] == 0.0 and d.X[0, 5] == -60.0
    assert d.X[0, 1] == pytest.approx(held_equilibrium_angle(model), abs=1e-12)
    assert d.meta["true_params"] == model.true_parameters
    assert d.provenance["noise_std"]["Fz"] == 0.0


def test_regressor_residual_vanishes_with_true_parameters(clean_drop) -> None:
    d = clean_drop
    model = LandingGear(Ts=d.dt)
    theta = np.array(list(model.true_parameters.values()))
    Phi, F = model.regressor(d)
    assert Phi.shape == (2 * (d.T - 2), 5) and F.shape == (2 * (d.T - 2),)
    r = (Phi @ theta - F).reshape(-1, 2)
    scale = np.sqrt(np.mean(F.reshape(-1, 2) ** 2, axis=0))
    # central differences: small on average, large only next to force steps (spin-down end)
    assert np.all(np.sqrt(np.mean(r**2, axis=0)) < 0.05 * scale)
    assert np.median(np.abs(r), axis=0).max() < 1e-3 * scale.max()
    # with the exact accelerations of the model the residual is round-off
    xd = np.asarray(model.f_cont.map(d.T)(d.X.T, d.U.T))
    k = np.arange(1, d.T - 1)
    zdd_cd = (d.X[k + 1, 3] - d.X[k - 1, 3]) / (2 * d.dt)
    assert np.max(np.abs(zdd_cd - xd[3, k])) > 0  # sanity: CD is not exact here
    f = model.regressor_functions().map(len(k))
    zeros = np.zeros(len(k))
    i = d.output_names.index
    Phi_x, F_x = f(np.vstack([zeros, d.X[k, 1], zeros]), np.vstack([d.X[k, 3], d.X[k, 4], zeros]),
                   np.vstack([xd[3, k], xd[4, k], zeros]), d.Z[k, i("Fz")], d.Z[k, i("Fb")], 0.0)
    Phi_x = np.asarray(Phi_x).reshape(2, len(k), 5)
    r_x = np.einsum("ekp,p->ek", Phi_x, theta) - np.asarray(F_x)
    assert np.max(np.abs(r_x)) < 1e-8 * scale.max()


def test_simulator_is_registered_and_seeded() -> None:
    assert SIMULATORS["landing-gear-drop"] == "estune.data.simulate_landing_gear:drop_test"
    a = simulate("landing-gear-drop", seed=4, noise=0.01, duration=0.3)
    b = simulate("landing-gear-drop", seed=4, noise=0.01, duration=0.3)
    c = simulate("landing-gear-drop", seed=5, noise=0.01, duration=0.3)
    assert a.checksum() == b.checksum() != c.checksum()
    std = a.provenance["noise_std"]
    clean = drop_test(seed=4, noise=0.0, duration=0.3)
    j = a.output_names.index("zdot")
    assert std["zdot"] == pytest.approx(0.01 * np.sqrt(np.mean(clean.Z[:, j] ** 2)))


@pytest.mark.parametrize("bad", [{"dt": 0.0}, {"duration": -1.0}, {"height": float("nan")}])
def test_simulator_rejects_bad_options(bad) -> None:
    field = next(iter(bad))
    with pytest.raises(ValueError, match=field):
        drop_test(**bad)


def test_regressor_rejects_missing_outputs(clean_drop) -> None:
    d = clean_drop
    keep = [n for n in d.output_names if n != "Fb"]
    idx = [d.output_names.index(n) for n in keep]
    d2 = type(d)(name="x", t=d.t, U=d.U, Z=d.Z[:, idx], input_names=d.input_names,
                 output_names=keep)
    with pytest.raises(ValueError, match="Fb"):
        LandingGear().regressor(d2)


def test_registry_builds_the_model() -> None:
    model = get_model("landing_gear")
    assert model.state_names() == ["z", "theta", "phi", "zdot", "thetadot", "phidot"]
    assert "Fz" in model.output_names() and "slip" in model.derived_names
    assert json.loads(json.dumps(model.describe()))["params"]["L"] == 2.0


def test_relative_sample_noise_scales_with_each_sample() -> None:
    clean = drop_test(seed=3, noise=0.0, duration=0.3)
    rel = drop_test(seed=3, noise=0.01, duration=0.3, noise_model="relative_sample")
    rms = drop_test(seed=3, noise=0.01, duration=0.3)
    assert rel.provenance["noise_model"] == "relative_sample"
    assert rms.provenance["noise_model"] == "relative_rms"
    assert "multiplicative" in rel.provenance["noise_definition"]
    assert rel.provenance["noise_std"] == rms.provenance["noise_std"]  # record-average std
    ratio = (rel.Z - clean.Z) / np.where(clean.Z == 0, np.nan, clean.Z)
    j = rel.output_names.index("Fz")
    in_flight = clean.Z[:, j] == 0
    assert in_flight.any() and np.all(rel.Z[in_flight, j] == 0)  # no force, no noise
    assert np.nanstd(ratio) == pytest.approx(0.01, rel=0.1)
    # the same draws, shaped differently: relative = additive / std * noise * |z|
    std = np.array([rms.provenance["noise_std"][n] for n in rms.output_names])
    draws = np.divide(rms.Z - clean.Z, np.where(std == 0, 1.0, std))
    np.testing.assert_allclose(rel.Z, clean.Z * (1 + 0.01 * draws), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="noise_model"):
        drop_test(noise_model="gaussian-ish")


def test_savitzky_golay_derivative_is_exact_on_cubics_and_smooths_noise() -> None:
    from estune.analysis.differentiate import derivative, stencil_half_width

    dt = 1e-3
    t = np.arange(200) * dt
    v = 3 * t**3 - t**2 + 2 * t
    exact = 9 * t**2 - 2 * t + 2
    np.testing.assert_allclose(derivative(v, dt, "savitzky_golay", 0.01, 3), exact, atol=1e-8)
    cd = derivative(v, dt)
    assert np.isnan(cd[0]) and np.isnan(cd[-1])
    np.testing.assert_allclose(cd[1:-1], exact[1:-1], atol=1e-5)
    assert stencil_half_width("central_difference", dt) == 1
    assert stencil_half_width("savitzky_golay", dt, 0.01) == 5
    rng = np.random.default_rng(0)
    noise = rng.normal(size=5000)
    # a cubic's slope over 21 points has about 0.13 of the central difference's noise gain
    assert np.nanstd(derivative(noise, dt, "savitzky_golay", 0.02)) < \
        0.2 * np.nanstd(derivative(noise, dt))
    with pytest.raises(ValueError, match="differentiator"):
        derivative(v, dt, "spline")
    with pytest.raises(ValueError, match="savgol_window_s"):
        derivative(v, dt, "savitzky_golay", 1.0)
