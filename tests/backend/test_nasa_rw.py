"""NASA random-walk cell RW26 from the shared real files (skipped when they are absent).
``load_record`` caches the parsed file, so the 6.7 MB .mat is parsed once per session."""

import json

import numpy as np
import pytest
from estune.data.importer import DatasetImportError, import_file
from estune.data.loaders import nasa_rw
from estune.data.ocv import ocv_eval
from estune.data.registry import dataset_info
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

CELL = "nasa_randomized_battery_rw26"


@pytest.fixture
def rw26(shared_datasets):
    return nasa_rw.load_record(shared_datasets / CELL / "RW26.mat")


def test_record_layout_matches_source_md(rw26):
    assert rw26.cell == "RW26" and rw26.n_steps == 16666 and len(rw26.time) == 697936
    tab = nasa_rw.step_table(rw26)
    counts = tab["comment"].value_counts()
    assert counts["discharge (random walk)"] == 7447 and counts["reference discharge"] == 14
    pulsed = nasa_rw.step_table(rw26, comments=["pulsed load (discharge)"])
    assert len(pulsed) == 173 and set(pulsed["type"]) == {"D"}


def test_rda_reader_gives_the_same_record(rw26, shared_datasets):
    rda = nasa_rw.load_record(shared_datasets / CELL / "RW26.Rda")
    assert rda.comments == rw26.comments and rda.types == rw26.types
    np.testing.assert_array_equal(rda.count, rw26.count)
    np.testing.assert_array_equal(rda.voltage, rw26.voltage)
    np.testing.assert_array_equal(rda.current, rw26.current)
    np.testing.assert_array_equal(rda.time, rw26.time)


def test_capacity_fade_reproduces_source_range(rw26):
    caps = [r["capacity_ah"] for r in nasa_rw.capacity_table(rw26)]
    assert len(caps) == 14
    assert caps[0] == pytest.approx(2.147, rel=0.01)
    assert caps[-1] == pytest.approx(1.813, rel=0.01)
    assert all(np.diff(caps) < 0)  # fades monotonically over this record


def test_ocv_fit_held_out_rms_within_10_mV(rw26):
    fit = nasa_rw.fit_record_ocv(rw26, order=9)
    assert fit["rms_holdout_v"] <= 0.010
    assert fit["monotone"] and fit["held_out_groups"]
    # the curve spans the cell's window: ~4.2 V full, a plausible value at the 1 A cut-off
    assert ocv_eval(fit["coeffs"], 1.0) == pytest.approx(4.197, abs=0.005)
    assert 3.3 < ocv_eval(fit["coeffs"], 0.0) < 3.6


def test_coulomb_soc_is_anchored_and_bounded(rw26):
    soc = nasa_rw.coulomb_soc(rw26)
    ends = nasa_rw.full_charge_ends(rw26)
    np.testing.assert_allclose(soc[ends], 1.0)
    assert np.isnan(soc[: ends[0]]).all()
    assert -0.05 < np.nanmin(soc) and np.nanmax(soc) < 1.03


def test_thesis_extracts_are_reproducible(rw26):
    a = nasa_rw.extract(rw26, {"preset": "thesis-9h"}, name="rw26-9h")
    b = nasa_rw.extract(rw26, {"hours": 9, "dt": 10, "start_step": 37}, name="rw26-9h")
    assert a.checksum() == b.checksum()
    assert a.dt == pytest.approx(10.0) and a.T == 9 * 360 + 1
    assert a.input_names == ["i"] and a.output_names == ["U_t"] and a.state_names == ["SOC"]
    assert a.X[0, 0] == pytest.approx(1.0, abs=1e-6)
    assert a.meta["start_current_a"] == 0.0  # the extract starts at rest (SOC known)
    nn = nasa_rw.extract(rw26, {"preset": "nnmhe-32667"}, name="rw26-nn")
    assert nn.T == 32667
    assert nn.meta["model_params"]["battery"]["ocv_coeffs"] == a.meta["ocv"]["coeffs"]
    # the fit is in s = 2 SOC - 1, and the extract says so
    assert nn.meta["model_params"]["battery"]["ocv_basis"] == "centered"


def test_extract_conserves_charge(rw26):
    ds = nasa_rw.extract(rw26, {"hours": 9, "dt": 10}, name="q")
    t0 = ds.meta["t0_record_s"]
    t1 = t0 + ds.t[-1]
    s = (rw26.time >= t0) & (rw26.time < t1)
    # raw samples plus the (interpolated) end point of the extract
    tt = np.r_[rw26.time[s], t1]
    ii = np.r_[rw26.current[s], np.interp(t1, rw26.time, rw26.current)]
    raw = np.trapezoid(ii, tt) / 3600
    assert np.sum(ds.U[:-1, 0]) * 10 / 3600 == pytest.approx(raw, abs=1e-4)


def test_import_and_info_show_capacity(shared_datasets, tmp_path):
    sel = tmp_path / "sel.json"
    sel.write_text(json.dumps({"cell": "RW26", "preset": "thesis-9h"}))
    from estune.data.columns import load_mapping_file

    import_file(shared_datasets / CELL / "RW26.mat", "rw26-9h", format="nasa-rw",
                mapping=load_mapping_file(sel))
    info = dataset_info("rw26-9h")
    assert len(info["capacity_ah"]) == 14 and info["samples"] == 3241
    assert info["ocv"]["rms_holdout_v"] <= 0.010
    with pytest.raises(DatasetImportError, match="^selection.cell"):
        import_file(shared_datasets / CELL / "RW26.mat", "other", format="nasa-rw",
                    mapping={"cell": "RW9"})
    with pytest.raises(DatasetImportError, match="^selection.hourz"):
        import_file(shared_datasets / CELL / "RW26.mat", "other", format="nasa-rw",
                    mapping={"hourz": 3})


def test_broken_rda_is_a_clear_error(tmp_path):
    import gzip

    p = tmp_path / "RW1.Rda"
    p.write_bytes(gzip.compress(b"RDX3\nX\n\x00\x00"))
    with pytest.raises(DatasetImportError, match="^file: truncated"):
        import_file(p, "rw1", format="nasa-rw")


def test_unlogged_gaps_are_found_and_refused(rw26):
    gaps = nasa_rw.record_gaps(rw26)
    assert len(gaps) == 14 and all(g["duration_s"] > 6000 for g in gaps)
    assert all(rw26.comments[g["before_step"]] == "pulsed load (rest)" for g in gaps)
    with pytest.raises(DatasetImportError, match="^selection: the extract spans 1 stretch"):
        nasa_rw.extract(rw26, {"start_step": 7, "hours": 3})
    ds = nasa_rw.extract(rw26, {"start_step": 7, "hours": 3, "allow_gaps": True})
    assert len(ds.meta["gaps"]) == 1


def _synthetic_low_current_record():
    """Two 0.04 A discharges of a cell whose OCV is known (plus a reference discharge)."""
    from estune.data.ocv import ocv_eval

    true = [3.7, 0.25, 0.05, 0.1]
    steps = [{"comment": "reference discharge", "type": "D", "date": "", "time": [0.0, 3600.0],
              "relativeTime": [0.0, 3600.0], "voltage": [4.1, 3.3], "current": [2.0, 2.0],
              "temperature": [25.0, 25.0]}]
    t0 = 4000.0
    for _ in range(2):
        t = t0 + np.arange(0, 2.0 * 3600 / 0.04, 60.0)
        soc = 1 - (t - t[0]) * 0.04 / 3600 / 2.0
        steps.append({"comment": "low current discharge at 0.04A", "type": "D", "date": "",
                      "time": t, "relativeTime": t - t[0], "voltage": ocv_eval(true, soc)
                      - 0.04 * 0.05, "current": np.full(t.size, 0.04),
                      "temperature": np.full(t.size, 25.0)})
        t0 = t[-1] + 10
    return nasa_rw._build("RW9", "p", "d", steps), true


def test_low_current_discharges_are_preferred_for_the_ocv():
    rec, true = _synthetic_low_current_record()
    fit = nasa_rw.fit_record_ocv(rec, order=5)
    assert fit["source"].startswith("voltage along the low-current")
    s = np.linspace(0.02, 0.98, 50)
    # recovers the curve up to the 2 mV ohmic drop of 0.04 A through 50 mΩ
    np.testing.assert_allclose(ocv_eval(fit["coeffs"], s), ocv_eval(true, s) - 0.002, atol=1e-3)
    with pytest.raises(DatasetImportError, match="^selection.ocv_source"):
        nasa_rw.fit_record_ocv(rec, source="bogus")


_flags = st.sampled_from([0, 1, 2, 6, 9, 10, 13, 14, 16, 19, 238, 254, 255, 2 | 1 << 9,
                          2 | 1 << 10, 19 | 1 << 9, 13 | 1 << 8 | 1 << 9, 255 | 1 << 8, -1])
_ints = st.lists(st.one_of(_flags, st.integers(-2, 4)), max_size=60).map(
    lambda xs: b"".join(int(x).to_bytes(4, "big", signed=True) for x in xs))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(payload=st.one_of(st.binary(max_size=300), _ints),
       version=st.sampled_from([b"RDX2\nX\n", b"RDX3\nX\n", b"RDX3\nA\n", b"junk"]))
def test_fuzz_rda_reader_raises_only_import_errors(tmp_path, payload, version):
    import gzip
    import struct

    # a plausible header, then random items
    head = version + struct.pack(">iii", 3, 0x40000, 0x30500) + struct.pack(">i", 5) + b"UTF-8"
    p = tmp_path / "RW1.Rda"
    p.write_bytes(gzip.compress(head + payload))
    with pytest.raises(DatasetImportError):
        import_file(p, "rw1", format="nasa-rw", overwrite=True)


def test_ekf_job_runs_on_an_imported_rw26_extract(shared_datasets):
    """The dataset contract end to end: import a 2 h RW26 extract, run the battery EKF job on
    it through the runner; the dataset's OCV fit and capacity reach the model."""
    from estune.experiments.runner import build_model, execute_run, expand, load_job

    import_file(shared_datasets / CELL / "RW26.mat", "rw26-2h", format="nasa-rw",
                mapping={"hours": 2, "dt": 10})
    job = load_job({
        "job": "rw26-ekf", "title": "EKF on RW26",
        "model": {"name": "battery", "Ts": 10.0}, "dataset": {"name": "rw26-2h"},
        "x0": {"fixed": [0.0, 1.0, 0.05, 0.05, 500.0]},
        "estimators": [{"estimator": "ekf", "config": {
            "P0": [1e-4, 1e-4, 1e-3, 1e-3, 1e6], "Q": [1e-8, 1e-10, 1e-9, 1e-9, 1e-2],
            "R": [1e-5]}}],
        "metrics": {"variables": ["SOC"]}})
    (run,) = expand(job)
    res = execute_run(run)
    assert res.status == "ok", res.reason
    assert res.failed_samples == 0 and res.samples == 721
    assert res.metrics["residual_rmse"]["U_t"] < 0.05  # volts: the fitted OCV is in use
    # the truth covers only SOC (Coulomb counting): metrics are computed for what it has
    assert res.variables == ["SOC"]
    assert 0 < res.metrics["rmse"]["SOC"] < 0.05
    from estune.data.registry import load_dataset

    ds = load_dataset("rw26-2h")
    model = build_model(job.model, ds)
    assert list(model.p.ocv_coeffs) == ds.meta["model_params"]["battery"]["ocv_coeffs"]
    assert model.p.C_n == pytest.approx(ds.meta["model_params"]["battery"]["C_n"])


def test_soc_reference_agrees_with_ocv_at_random_walk_rests(rw26):
    """Rests after random-walk discharges are not used by the OCV fit: OCV(Coulomb SOC) there
    is an independent check of the SOC reference."""
    chk = nasa_rw.soc_consistency(rw26, nasa_rw.fit_record_ocv(rw26))
    assert chk["rests"] == 650
    assert chk["median_abs_mv"] < 10 and chk["rms_mv_soc_above_0.05"] < 15
