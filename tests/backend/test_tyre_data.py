"""TTC tyre test loader, clustering and fits on the shared real files (skipped when absent)."""

import functools

import numpy as np
import pytest
from estune.analysis import tyre_fit as tf
from estune.data.importer import import_file
from estune.data.loaders.tyre_test import read_tyre_test
from estune.data.registry import dataset_info

TTC = "ttc_tire_deidentified"


@functools.lru_cache(maxsize=4)
def _read(path):
    return read_tyre_test(path)


@pytest.fixture
def cornering(shared_datasets):
    return _read(str(shared_datasets / TTC / "cornering.mat"))


@pytest.fixture
def drivebrake(shared_datasets):
    return _read(str(shared_datasets / TTC / "drivebrake.mat"))


def test_channels_and_blanked_slip(cornering, drivebrake):
    assert len(cornering) == 59965 and len(drivebrake) == 76484
    assert "SL" in cornering.blanked and "N" in cornering.blanked
    assert drivebrake.blanked == []
    assert cornering.units["SA"] == "deg" and cornering.tireid.startswith("Hoosier 43075")
    with pytest.raises(ValueError, match="^channel 'SL': blanked"):
        cornering["SL"]


def test_clusters_match_the_test_plan(cornering, drivebrake):
    c = tf.cluster_operating_points(cornering)
    np.testing.assert_allclose(c["centres"]["FZ"], [-2751, -2193, -1656, -1095, -534], atol=15)
    np.testing.assert_allclose(c["centres"]["P"], [69.7, 83.4, 97.1], atol=0.5)
    assert len(c["table"]) == 45 and min(r["samples"] for r in c["table"]) > 1000
    d = tf.cluster_operating_points(drivebrake)
    np.testing.assert_allclose(d["centres"]["FZ"], [-2735, -2179, -1648, -520], atol=15)
    np.testing.assert_allclose(d["centres"]["SA"], [-5, -2.5, 0], atol=0.2)
    assert len(d["table"]) == 4 * 3 * 3 * 3


def test_magic_formula_fit_on_highest_load_cluster(cornering, drivebrake):
    res = tf.analyse(cornering, drivebrake, P=83.0, pso=False)
    lon = res["longitudinal"]["lsq"]
    assert lon["r2"] >= 0.95 and lon["samples"] > 1000
    lat = res["lateral"]
    assert lat["r2"] >= 0.95 and lat["linear"]["r2"] >= 0.95
    # the line and the Magic Formula agree on the small-angle stiffness
    assert lat["linear"]["C_alpha"] == pytest.approx(lat["C_alpha"], rel=0.15)
    assert res["trail"]["r2"] >= 0.95


def test_pso_reaches_the_least_squares_optimum(cornering, drivebrake):
    res = tf.analyse(cornering, drivebrake, P=83.0, pso=True)
    lon = res["longitudinal"]
    assert lon["pso"]["r2"] == pytest.approx(lon["lsq"]["r2"], abs=2e-3)


def test_mf_lsq_recovers_known_parameters():
    lam = np.linspace(-0.2, 0.2, 400)
    p = np.array([1.3, 1.5, 12.0, 0.3, 0.002, -0.03])
    mu = tf.magic_formula(lam, p) + np.random.default_rng(0).normal(0, 0.005, lam.size)
    fit = tf.fit_mf_lsq(lam, mu)
    np.testing.assert_allclose(tf.magic_formula(lam, fit), tf.magic_formula(lam, p), atol=0.01)


def test_lookup_table_tyre_reproduces_the_data(cornering, drivebrake):
    lt = tf.lookup_table(drivebrake, cornering, P=83.0)
    tyre = lt["tyre"]
    c = tf.cluster_operating_points(cornering)
    s = tf.select(cornering, c, FZ=-2750, P=83.0, IA=0.0)
    near = s & (np.abs(cornering["SA"] - 4.0) < 0.25)
    fz = float(np.median(np.abs(cornering["FZ"][near])))
    _, fy, _ = tyre(0.0, np.deg2rad(4.0), fz)
    assert fy == pytest.approx(np.median(cornering["FY"][near]), rel=0.05)
    fx, _, _ = tyre(0.1, 0.0, lt["Fz"][-1])
    assert 0.9 * lt["Fz"][-1] < fx < 1.6 * lt["Fz"][-1]  # μx ≈ 1.2 at λ = 0.1, high load


def test_tyre_import_as_dataset(shared_datasets):
    ds = import_file(shared_datasets / TTC / "cornering_decimated10.csv", "ttc-cornering",
                     format="tyre-ttc")
    assert "SL" not in ds.input_names and ds.input_names[0] == "SA"
    assert ds.output_names[:3] == ["FX", "FY", "MZ"] and ds.units["SA"] == "rad"
    assert ds.dt == pytest.approx(0.1, rel=0.01)
    info = dataset_info("ttc-cornering")
    assert info["samples"] == 5997
    ds2 = import_file(shared_datasets / TTC / "drivebrake.mat", "ttc-db")  # format guessed
    assert "SL" in ds2.input_names and ds2.T == 76484


def test_generated_sweep_uses_the_current_fit(cornering, drivebrake):
    """The bundled sweep's hard-coded parameters are the fit on the real data (so they
    cannot drift from docs/results/tyre-fit without this test failing)."""
    from estune.data import tyre_sweep as sw

    res = tf.analyse(cornering, drivebrake, P=83.0, pso=False)
    lam = np.linspace(-0.15, 0.15, 61)
    fit = np.array([res["longitudinal"]["lsq"]["params"][n] for n in tf.MF_NAMES])
    np.testing.assert_allclose(tf.magic_formula(lam, np.array(sw.MU_X)),
                               tf.magic_formula(lam, fit), atol=2e-3)
    assert sw.A_Y == pytest.approx(res["trail"]["a_y"], abs=1e-4)
    assert sw.MU_Y[4] == pytest.approx(res["lateral"]["params"]["S_Hy"], abs=1e-4)


def test_generated_sweep_is_deterministic_and_shaped():
    from estune.data.tyre_sweep import tyre_sweep

    a, b = tyre_sweep(seed=1), tyre_sweep(seed=1)
    assert a.checksum() == b.checksum() and a.T == 3 * 2 * 800
    assert a.input_names == ["SA", "SL", "FZ"] and a.provenance["source"] == "simulated"
    clean = tyre_sweep(noise=0.0)
    mu = clean.Z[:, 0] / clean.U[:, 2]
    assert 1.2 < mu.max() < 1.4  # μx at λ = 0.15 from the fitted curve
