"""Bucknell EV loader on synthetic logs (no real Bucknell data exists here) and the simulated
stand-in."""

import numpy as np
import pandas as pd
import pytest
from estune.data.importer import DatasetImportError, import_file
from estune.data.loaders.bucknell import STANDIN_NAME, clip_segments, simulated_standin


def _log(T=1000, dt=0.002):
    t = np.arange(T) * dt
    v = np.where(t < 0.2, 0.0, 2.0 + t)                       # standstill first
    i = np.where((t > 0.3) & (t < 1.6), 5.0, 0.0)              # powered, then coasting
    w = v / 0.3
    return pd.DataFrame({"time": t, "v": v, "omega1": w, "omega2": w, "omega3": w * 1.02,
                         "omega4": w * 1.02, "i3": i, "i4": 0.98 * i})


def test_clip_segments_rule():
    v = np.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 1.0])
    i = np.array([1, 1, 0, 1, 1, 1, 1, 1, 1, 0.0])
    assert clip_segments(v, i, i, min_samples=1) == [(1, 2), (3, 4), (5, 9)]
    assert clip_segments(v, i, i, min_samples=3) == [(5, 9)]


def test_preset_import_keeps_longest_straight_powered_run(tmp_path):
    _log().to_csv(tmp_path / "run.csv", index=False)
    ds = import_file(tmp_path / "run.csv", "ev-run", format="bucknell")
    assert ds.input_names == ["i1", "i2", "i3", "i4"]
    assert ds.output_names == ["v", "omega1", "omega2", "omega3", "omega4"]
    assert ds.dt == pytest.approx(0.002) and ds.T == 649  # 0.302 s .. 1.598 s
    assert np.all(ds.Z[:, 0] > 0) and np.all(ds.U[:, 2] > 0) and np.all(ds.U[:, :2] == 0)
    assert ds.meta["clipping"]["t_start_s"] == pytest.approx(0.302)


def test_mapping_renames_and_scales_columns(tmp_path):
    f = _log().rename(columns={"time": "Time", "omega3": "w_RL"})
    f["w_RL"] = f["w_RL"] * 60 / (2 * np.pi)  # logged in rpm
    f.to_csv(tmp_path / "run.csv", index=False)
    mapping = {"columns": {"time": "Time", "omega3": "w_RL"},
               "scale": {"omega3": 2 * np.pi / 60}}
    ds = import_file(tmp_path / "run.csv", "ev-run", format="bucknell", mapping=mapping)
    np.testing.assert_allclose(ds.Z[:, 3], ds.Z[:, 1] * 1.02)
    with pytest.raises(DatasetImportError, match="^mapping.columns: column 'omega3'"):
        import_file(tmp_path / "run.csv", "ev-run2", format="bucknell",
                    mapping={"columns": {"time": "Time"}})


def test_no_powered_run_is_a_clear_error(tmp_path):
    f = _log()
    f["i3"] = 0.0
    f["i4"] = 0.0
    f.to_csv(tmp_path / "run.csv", index=False)
    with pytest.raises(DatasetImportError, match="^clipping: no run"):
        import_file(tmp_path / "run.csv", "ev-run", format="bucknell")


def test_simulated_standin_is_labelled_and_matches_the_model_channels():
    ds = simulated_standin(duration=0.5)
    assert ds.name == STANDIN_NAME and ds.provenance["source"] == "simulated"
    assert "SIMULATED" in ds.provenance["note"]
    assert ds.output_names == ["v", "omega1", "omega2", "omega3", "omega4"]
    assert ds.state_names[-1] == "mu_p" and ds.dt == pytest.approx(0.002)
