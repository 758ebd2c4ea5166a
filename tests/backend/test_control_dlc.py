"""ISO 3888-1 double lane change: lane geometry, derived references, the single-track HMPC
(short runs) and the control job's double_lane_change scenario."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from estune.control.references import DoubleLaneChange, dlc_centreline, iso3888_1_lanes
from estune.experiments.runner import load_job, run_job
from estune.experiments.spec import JobError

REPO = Path(__file__).resolve().parents[2]


def test_lane_geometry_for_a_stated_width() -> None:
    lanes = iso3888_1_lanes(1.8)
    widths = [ln["left"] - ln["right"] for ln in lanes]
    np.testing.assert_allclose(widths, [1.1 * 1.8 + 0.25, 1.2 * 1.8 + 0.25, 1.3 * 1.8 + 0.25])
    assert [(ln["x0"], ln["x1"]) for ln in lanes] == [(0, 15), (45, 70), (95, 110)]
    assert lanes[1]["right"] - lanes[0]["right"] == pytest.approx(3.5)
    assert lanes[2]["right"] == pytest.approx(lanes[0]["right"])
    with pytest.raises(ValueError, match="vehicle_width"):
        iso3888_1_lanes(0.0)


def test_centreline_is_smooth_and_joins_the_lane_centres() -> None:
    lanes = iso3888_1_lanes(1.8)
    x = np.linspace(0, 110, 22001)
    y, dy, ddy = dlc_centreline(x, 1.8)
    for ln in lanes:
        s = (x >= ln["x0"]) & (x <= ln["x1"])
        np.testing.assert_allclose(y[s], ln["centre"], atol=1e-12)
    h = x[1] - x[0]
    np.testing.assert_allclose(np.gradient(y, h)[1:-1], dy[1:-1], atol=1e-4)
    np.testing.assert_allclose(np.gradient(dy, h)[2:-2], ddy[2:-2], atol=1e-3)


def test_derived_references_are_consistent_with_the_path() -> None:
    ref = DoubleLaneChange(1.8, 10.0)
    assert ref.speed == pytest.approx(11.0)
    t = np.linspace(0, 10, 20001)
    R = ref(t)
    dt = t[1] - t[0]
    Xd, Yd = np.gradient(R[:, 3], dt), np.gradient(R[:, 4], dt)
    np.testing.assert_allclose(R[1:-1, 5], np.arctan2(Yd, Xd)[1:-1], atol=1e-5)  # ψ
    np.testing.assert_allclose(R[2:-2, 2], np.gradient(R[:, 5], dt)[2:-2], atol=1e-3)  # ωz
    np.testing.assert_allclose(R[1:-1, 0], np.hypot(Xd, Yd)[1:-1], rtol=1e-5)  # vx
    # the reference footprint fits the lanes (heading at lane ends eats some margin)
    m = ref.footprint_margin(R[:, 3], R[:, 4], R[:, 5], 4.5)
    assert 0 < m["min_margin_m"] < (1.1 * 1.8 + 0.25 - 1.8) / 2


def test_footprint_margin_flags_a_cone_strike() -> None:
    ref = DoubleLaneChange(1.8, 10.0)
    X = np.linspace(0, 110, 1101)
    m = ref.footprint_margin(X, np.zeros_like(X), np.zeros_like(X), 4.5)
    assert m["offset_lane_m"] < 0  # driving straight on misses the offset lane


def _quick_job(duration: float, plant_tyre: str) -> object:
    job = load_job(REPO / "jobs" / "hmpc-double-lane-change.yaml")
    opts = {**job.options, "duration": duration,
            "dlc": {**job.options["dlc"], "plant_tyre": plant_tyre}}
    c = opts["controllers"][0]
    opts["controllers"] = [{**c, "hmpc": {**c["hmpc"], "mpc": {**c["hmpc"]["mpc"], "N": 8}}}]
    return job.model_copy(update={"options": opts})


def test_dlc_job_smoke_with_fitted_plant_tyres(tmp_path: Path) -> None:
    recs = run_job(_quick_job(2.2, "magic_formula"), tmp_path)  # type: ignore[arg-type]
    m = recs[0]["metrics"]
    assert recs[0]["status"] == "ok"
    assert m["mpc_every_samples"] == 50 and m["mpc_calls"] == 45
    assert m["path_error_max_m"] < 0.05  # entering the first lane change
    assert m["inside_cone_lanes"] is True
    assert m["steering_rmse"]["delta1"] < np.deg2rad(0.5)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["vehicle_width_m"] == 1.8 and doc["plant_tyre"] == "magic_formula"
    assert (tmp_path / "path.png").is_file() and (tmp_path / "states.png").is_file()


def test_dlc_job_smoke_with_lookup_table_plant(tmp_path: Path, shared_datasets: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_SHARED_DATASETS", str(shared_datasets))
    recs = run_job(_quick_job(0.6, "lookup_table"), tmp_path)  # type: ignore[arg-type]
    assert recs[0]["status"] == "ok"
    assert recs[0]["metrics"]["path_error_max_m"] < 0.05


def test_missing_tyre_data_is_a_job_error(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_SHARED_DATASETS", str(tmp_path / "nowhere"))
    with pytest.raises(JobError, match="options.dlc.tyre_data"):
        run_job(_quick_job(0.1, "lookup_table"), tmp_path)  # type: ignore[arg-type]


def test_dlc_job_writes_a_rerun_recording(tmp_path: Path) -> None:
    job = _quick_job(0.3, "magic_formula")
    spec = job.model_copy(update={"options": {**job.options, "recording": True}})  # type: ignore[attr-defined]
    run_job(spec, tmp_path)
    data = (tmp_path / "control.rrd").read_bytes()
    assert data[:4] == b"RRF2" and len(data) > 1000
