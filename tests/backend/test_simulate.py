"""Simulators: deterministic by seed, noise as documented, physically sane; bundled samples."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from estune.data.schema import Dataset
from estune.data.simulate import SIMULATORS, add_noise, mu_profile, simulate
from estune.models import get_model

SHORT = {
    "quarter-car-slip": {"duration": 4.0},
    "ev-friction": {"duration": 2.0},
    "battery-soc": {"duration": 7200.0},
}


def _clean_outputs(ds: Dataset, model_name: str, **kw: object) -> np.ndarray:
    m = get_model(model_name, **kw)  # type: ignore[arg-type]
    return np.asarray(m.H.map(ds.T)(ds.X.T, ds.U.T)).T


@pytest.mark.parametrize("name", sorted(SHORT))
def test_deterministic_by_seed(name: str) -> None:
    a = simulate(name, seed=3, noise=0.01, **SHORT[name])
    b = simulate(name, seed=3, noise=0.01, **SHORT[name])
    c = simulate(name, seed=4, noise=0.01, **SHORT[name])
    assert a.checksum() == b.checksum()
    assert a.checksum() != c.checksum()
    # realisations share input and truth; only the noise differs
    np.testing.assert_array_equal(a.X, c.X)
    np.testing.assert_array_equal(a.U, c.U)
    prov = a.provenance
    assert prov["generator"] == name and prov["seed"] == 3 and prov["noise"] == 0.01
    assert prov["software"].startswith("estune ") and prov["licence"].endswith("CC0")
    assert a.has_truth and np.all(np.isfinite(a.X))


def test_noise_is_a_fraction_of_the_signal_rms() -> None:
    rng = np.random.default_rng(0)
    Z = np.column_stack([np.full(20000, 3.0), np.linspace(-1, 1, 20000)])
    Zn, stds = add_noise(Z, ["a", "b"], 0.02, rng, channels=["a"])
    assert stds == {"a": pytest.approx(0.06), "b": 0.0}
    assert np.std(Zn[:, 0] - 3.0) == pytest.approx(0.06, rel=0.03)
    np.testing.assert_array_equal(Zn[:, 1], Z[:, 1])
    with pytest.raises(ValueError, match="noise_channels"):
        add_noise(Z, ["a", "b"], 0.1, rng, channels=["c"])


def test_zero_noise_outputs_are_the_model_outputs() -> None:
    ds = simulate("quarter-car-slip", seed=0, noise=0.0, duration=2.0)
    np.testing.assert_allclose(ds.Z, _clean_outputs(ds, "quarter_car", substeps=50))
    ds = simulate("quarter-car-slip", seed=0, noise=0.01, duration=2.0)
    e = ds.Z - _clean_outputs(ds, "quarter_car", substeps=50)
    assert np.std(e) == pytest.approx(ds.provenance["noise_std"]["omega"], rel=0.1)


def test_quarter_car_spins_up_then_tracks_the_reference() -> None:
    ds = simulate("quarter-car-slip", seed=0, noise=0.0, duration=10.0)
    m = get_model("quarter_car", substeps=50)
    lam = m.variable("slip", ds.X, ds.U)
    v = ds.X[:, 0]
    assert lam[:100].max() > 1.0  # wheel spin at the start (thesis Fig. 7.1)
    assert abs(lam[-100:]).max() < 0.01  # small slip once the speed error is small
    assert 19.0 < v[-1] < 20.0 and np.all(np.diff(v) > -1e-9)  # P control: below v_ref
    np.testing.assert_allclose(ds.U[:, 0], np.clip(80.0 * (20.0 - v), -3000, 3000))


def test_ev_friction_truth_follows_the_profile() -> None:
    ds = simulate("ev-friction", seed=0, noise=0.01, duration=4.0)
    mu = mu_profile(ds.t, "ramp", 1.0, 0.5, 1.6, 1.0)
    np.testing.assert_allclose(ds.X[:, 5], mu)
    assert ds.X[0, 0] == 1.0 and np.all(np.diff(ds.X[:, 0]) > 0)  # accelerating
    assert np.all(ds.U[:, :2] == 0) and np.all(ds.U[:, 2:] >= 0.5)  # rear-wheel drive
    m = get_model("ev_longitudinal", substeps=10)
    rear = m.variable("slip4", ds.X, ds.U)
    assert rear[0] == 0.0  # free rolling at the start
    assert 0.001 < rear[1:].min() and rear.max() < 0.1  # traction slip, stable branch
    # on the wet part the same motor current needs more slip
    per_amp = rear / ds.U[:, 3]
    assert np.mean(per_amp[ds.t > 3.0]) > 1.5 * np.mean(per_amp[(ds.t > 0.5) & (ds.t < 1.5)])
    # noise only on v by default
    stds = ds.provenance["noise_std"]
    assert stds["v"] > 0 and all(stds[f"omega{i}"] == 0 for i in range(1, 5))


def test_battery_soc_is_coulomb_counted_and_parameters_drift() -> None:
    ds = simulate("battery-soc", seed=0, noise=0.0003, duration=4 * 3600.0)
    m = get_model("battery")
    soc = 0.9 - np.concatenate([[0.0], np.cumsum(ds.U[:-1, 0])]) * 10.0 / (3600 * m.p.C_n)
    np.testing.assert_allclose(ds.X[:, 1], soc, atol=1e-12)
    np.testing.assert_allclose(ds.X[[0, -1], 2], [0.055, 0.060])
    np.testing.assert_allclose(ds.X[[0, -1], 4], [1500.0, 1700.0])
    assert 3.0 < ds.Z.min() and ds.Z.max() < 4.3
    assert ds.X[:, 1].max() - ds.X[:, 1].min() > 0.3  # sweeps SOC
    assert 0.9e-3 < ds.provenance["noise_std"]["U_t"] < 1.3e-3


def test_bad_options_name_the_option() -> None:
    with pytest.raises(ValueError, match=r"options\.bogus: unknown option"):
        simulate("ev-friction", bogus=1)
    with pytest.raises(ValueError, match="noise"):
        simulate("ev-friction", noise=-1.0)
    with pytest.raises(ValueError, match="mu_profile"):
        simulate("ev-friction", duration=0.1, mu_profile_kind="wobble")
    with pytest.raises(KeyError, match="unknown simulator"):
        simulate("nope")
    assert {"quarter-car-slip", "ev-friction", "battery-soc"} <= set(SIMULATORS)


def test_generate_bundled(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from estune.data import bundle

    small = {k: (s, seed, n, {**o, **SHORT.get(s, {})}, d)
             for k, (s, seed, n, o, d) in bundle.BUNDLED.items()}
    monkeypatch.setattr(bundle, "BUNDLED", small)
    monkeypatch.setattr(bundle, "OPTIONAL", {})
    (tmp_path / "other.parquet").write_bytes(b"x")
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"datasets": [{"name": "other", "file": "other.parquet"}]}))
    manifest = bundle.generate_bundled(tmp_path)
    names = [e["name"] for e in manifest["datasets"]]
    assert names == sorted([*small, "other"])  # someone else's entry is kept
    assert json.loads((tmp_path / "manifest.json").read_text()) == manifest
    for e in manifest["datasets"]:
        if e["name"] == "other":
            continue
        path = tmp_path / e["file"]
        assert e["sha256"] == bundle.sha256_file(path)
        assert e["bytes"] < bundle.MAX_FILE_BYTES
        ds = Dataset.from_parquet(path)
        assert ds.checksum() == e["checksum"] and ds.T == e["samples"]
        assert e["licence"] == "generated by estune, CC0" and ds.has_truth


def test_committed_bundle_matches_its_manifest() -> None:
    from estune.data import bundle

    root = Path(__file__).resolve().parents[2] / "datasets"
    if not (root / "manifest.json").is_file():
        pytest.skip("no bundled datasets committed yet")
    manifest = json.loads((root / "manifest.json").read_text())
    mine = [e for e in manifest["datasets"] if e["name"] in bundle.BUNDLED]
    assert mine, "the bundled samples are missing from datasets/manifest.json"
    for e in mine:
        assert bundle.sha256_file(root / e["file"]) == e["sha256"], e["name"]
