"""Quarter-car HMPC and NMPC closed loops (short runs) and the control job kind."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from estune.control.closed_loop import simulate_closed_loop
from estune.control.hmpc import QuarterCarHMPC, QuarterCarHMPCConfig, chassis_model
from estune.control.nmpc import NMPCConfig
from estune.control.pid import PIDConfig
from estune.control.references import stepped
from estune.experiments.runner import load_job, run_job
from estune.experiments.spec import JobError
from estune.models import get_model

REPO = Path(__file__).resolve().parents[2]


def _ref(t: np.ndarray) -> np.ndarray:
    return stepped(t, [(0.0, 20.0), (0.3, 23.0)])[:, None]


def _hmpc(plant_params: dict[str, object] | None = None) -> tuple[object, QuarterCarHMPC]:
    plant = get_model("quarter_car", {"tyre": "magic_formula", **(plant_params or {})})
    ctrl = get_model("quarter_car", {"tyre": "magic_formula"})
    cfg = QuarterCarHMPCConfig(mpc=NMPCConfig(N=8, Q=1e4, R=0.0, S=1e-3, solver="sqpmethod"),
                               pid=PIDConfig(kp=50.0, ki=100.0, u_min=-3000, u_max=3000))
    return plant, QuarterCarHMPC(ctrl, cfg, _ref, plant.Ts)


def test_chassis_model_coasts_with_drag() -> None:
    F = chassis_model(375.0, 0.1, 0.01, 2)
    v1 = float(F(20.0, 0.0))
    assert v1 == pytest.approx(20.0 - 0.01 * 0.1 / 375.0 * 400.0, rel=1e-6)
    assert float(F(20.0, 375.0)) == pytest.approx(v1 + 0.01, rel=1e-6)


def test_hmpc_tracks_a_speed_step_with_slip_on_the_stable_branch() -> None:
    plant, c = _hmpc()
    res = simulate_closed_loop(plant, c, np.array([20.0, 20.0 / 0.3]), 1.5)
    assert res.completed
    lam = plant.variable("slip", res.X, res.U)  # type: ignore[attr-defined]
    assert np.abs(res.X[-1, 0] - 23.0) < 0.02
    # the step demands more than the tyre gives: the force saturates at the branch peak
    assert np.nanmax(res.signals["Fx_d"]) == pytest.approx(c.mpc.u_upper[0])
    assert lam.max() <= c.branch.lam_max and lam.min() >= c.branch.lam_min
    assert lam.max() > 0.8 * c.branch.lam_max  # it does use the available friction
    # wheel-speed reference = v (1 + λ^d) / r
    k = 50
    assert res.signals["omega_ref"][k] == pytest.approx(
        res.X[k, 0] * (1 + res.signals["slip_ref"][k]) / 0.3)


def test_hmpc_rejects_mismatched_rates() -> None:
    ctrl = get_model("quarter_car", {"tyre": "magic_formula"})
    cfg = QuarterCarHMPCConfig(mpc=NMPCConfig(N=4, Ts=0.015))
    with pytest.raises(ValueError, match="mpc.Ts"):
        QuarterCarHMPC(ctrl, cfg, _ref, 0.01)


def test_quarter_car_job_quick_smoke(tmp_path: Path) -> None:
    job = load_job(REPO / "jobs" / "hmpc-quarter-car.yaml")
    spec = job.model_copy(update={"options": {
        **job.options, "duration": 0.3,
        "reference": {"steps": [[0.0, 20.0], [0.1, 20.5]]},
        "controllers": [
            {**c, "mpc": {**c["mpc"], "N": 4}} for c in job.options["controllers"]]}})
    recs = run_job(spec, tmp_path)
    assert [r["label"] for r in recs] == ["NMPC (ipopt)", "HMPC", "HMPC, PID only"]
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["kind"] == "control"
    assert doc["schema_version"] == 2  # current names: not read (and relabelled) as v1
    for r in doc["runs"]:
        m = r["metrics"]
        assert r["status"] == "ok"
        assert m["slip_within_stable_branch"] is True
        assert m["lambda_max"] == pytest.approx(0.1302, abs=5e-4)
        assert m["compute_s"]["n"] == 31 and m["compute_cpu_s"]["n"] == 31
        assert m["tracking_rmse"]["v"] < 0.3  # the 0.5 m/s step at 0.1 s is followed
    assert (tmp_path / "report.md").read_text().count("| HMPC |") >= 1
    assert (tmp_path / "quarter_car.png").stat().st_size > 0
    # each run's closed-loop states are kept as a trace (recording / replay in the service)
    import pyarrow.parquet as pq

    for r in doc["runs"]:
        table = pq.read_table(tmp_path / r["trajectory"])
        assert table.column_names == ["t", "x:v", "x:omega"] and table.num_rows == 31


def test_control_job_options_errors_name_the_field(tmp_path: Path) -> None:
    job = load_job(REPO / "jobs" / "hmpc-quarter-car.yaml")
    bad = job.model_copy(update={"options": {**job.options, "duration": -1}})
    with pytest.raises(JobError, match="options.duration"):
        run_job(bad, tmp_path)
    bad = job.model_copy(update={"options": {**job.options, "controllers": [
        {"label": "x", "kind": "lqr"}]}})
    with pytest.raises(JobError, match="options.controllers"):
        run_job(bad, tmp_path)


def test_cli_reports_bad_control_options_in_one_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    text = (REPO / "jobs" / "hmpc-quarter-car.yaml").read_text().replace("kind: nmpc",
                                                                         "kind: lqr")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "estune.cli", "run", str(bad), "--out",
                           str(tmp_path / "out")], check=False, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert "options.controllers[0].kind" in proc.stderr
    assert "Traceback" not in proc.stderr
