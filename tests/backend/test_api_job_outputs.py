"""A finished job's report.md and figures from the service (the files `estune run` writes),
and a double-lane-change control run stored as a trace the 3-D view replays."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import *

REPO = Path(__file__).resolve().parents[2]

PUBLISHED_RMSE_SOC = 1.0e-4
JOB_YAML = f"""
job: battery-report-test
model: {{name: battery}}
dataset:
  simulate: battery-soc
  options: {{duration: 1990.0}}
noise: [0.001]
realisations: 1
estimators:
  - estimator: ekf
    label: EKF
    config: {{P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}}
metrics: {{variables: [SOC, U_p], armse_last: 20}}
published:
  - {{estimator: ekf, variable: SOC, metric: rmse_thesis, value: {PUBLISHED_RMSE_SOC}, source: Test table}}
"""
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_estimation_job_report_and_figures_over_http(client: Any) -> None:
    r = client.post("/api/jobs", json={"yaml": JOB_YAML})
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    job = wait_final(client, job_id)
    assert job["status"] == "succeeded", job

    rep = client.get(f"/api/jobs/{job_id}/report")
    assert rep.status_code == 200, rep.text
    assert rep.headers["content-type"].startswith("text/markdown")
    text = rep.text
    assert text.startswith("# battery-report-test")
    assert "| noise | EKF |" in text  # the estimator's column in the main tables
    header = next(ln for ln in text.splitlines() if ln.startswith("| source |"))
    assert "published (mean ± std)" in header
    # the published row carries our mean from the stored summary and the ratio to the value
    summary = client.get(f"/api/jobs/{job_id}/results").json()["summary"]
    row = next(x for x in summary if x["metric"] == "rmse_thesis" and x["variable"] == "SOC")
    assert row["published"] == pytest.approx(PUBLISHED_RMSE_SOC)
    assert row["ratio"] == pytest.approx(row["mean"] / PUBLISHED_RMSE_SOC)
    from estune.experiments.prose import fmt

    pub_line = next(ln for ln in text.splitlines() if ln.startswith("| Test table |"))
    assert fmt(row["ratio"]) in pub_line and fmt(row["mean"]) in pub_line

    figs = client.get(f"/api/jobs/{job_id}/figures").json()
    names = [f["name"] for f in figs]
    assert names == sorted(["estimate_noise0.001.png", "rmse_db_noise0.001.png"])
    for name in names:
        assert f"]({name})" in text  # the report links its figures by relative name
    png = client.get(figs[0]["url"])
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content[:8] == PNG_MAGIC and len(png.content) > 2000

    for bad, status in [("nope.png", 404), ("report.md", 422), ("..%2Fresults.json", 404),
                        (".hidden.png", 422), ("a%20b.png", 422)]:
        rr = client.get(f"/api/jobs/{job_id}/figures/{bad}")
        assert rr.status_code == status, (bad, rr.status_code, rr.text)
        assert rr.headers["content-type"].startswith("application/json")
        assert rr.json()["detail"]
    missing = "0" * 32
    for path in ("report", "figures", "figures/x.png"):
        rr = client.get(f"/api/jobs/{missing}/{path}")
        assert rr.status_code == 404 and rr.json()["detail"].startswith("job")


def _quick_dlc_spec(duration: float) -> dict[str, Any]:
    """The thesis's double lane change job, its horizon and duration cut for a smoke run."""
    from estune.experiments.runner import load_job

    job = load_job(REPO / "jobs" / "hmpc-double-lane-change.yaml")
    opts = {**job.options, "duration": duration,
            "dlc": {**job.options["dlc"], "plant_tyre": "magic_formula"}}
    c = opts["controllers"][0]
    opts["controllers"] = [{**c, "hmpc": {**c["hmpc"], "mpc": {**c["hmpc"]["mpc"], "N": 8}}}]
    return job.model_copy(update={"options": opts}).model_dump(mode="json")


def test_control_job_outputs_and_trajectory_scene(client: Any, tmp_path: Path) -> None:
    r = client.post("/api/jobs", json={"spec": _quick_dlc_spec(0.3)})
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    job = wait_final(client, job_id)
    assert job["status"] == "succeeded", job

    rep = client.get(f"/api/jobs/{job_id}/report")
    assert rep.status_code == 200 and "HMPC" in rep.text
    names = [f["name"] for f in client.get(f"/api/jobs/{job_id}/figures").json()]
    assert {"path.png", "states.png"} <= set(names)
    assert client.get(f"/api/jobs/{job_id}/figures/path.png").content[:8] == PNG_MAGIC

    res = client.get(f"/api/jobs/{job_id}/results").json()
    rec = res["runs"][0]["results"][0]
    assert rec["trajectory"] == "trajectory_hmpc.parquet"
    runs = client.get(f"/api/jobs/{job_id}/runs").json()
    traj = [x for x in runs if x["has_trace"]]
    assert [x["run_id"] for x in traj] == [rec["run_id"]]
    assert traj[0]["model"] == "single_track" and traj[0]["status"] == "succeeded"

    # the stored trace holds the closed-loop states the 3-D view reads
    from estune.store.tables import Run
    from estune.store.traces import read_trace

    app = client.app
    svc = app.state.service
    with svc.db.session() as s:
        row = s.get(Run, traj[0]["id"])
    cols, meta = read_trace(svc.artifacts.path(row.trace_path))
    assert {"x:X", "x:Y", "x:psi", "x:vx", "x:omega1", "x:delta1"} <= set(cols)
    assert meta["truth_names"][:1] == ["vx"] and len(cols["t"]) == rec["samples"]
    # the car moved forward at the manoeuvre speed (~11 m/s) over the 0.3 s
    assert cols["x:X"][-1] - cols["x:X"][0] == pytest.approx(11.0 * 0.3, rel=0.1)

    sc = client.post("/api/scenes", json={"run_id": traj[0]["id"]})
    assert sc.status_code == 201, sc.text
    out = sc.json()
    assert re.match(r"^http://127\.0\.0\.1:\d+", out["url"]) and "single_track" in out["title"]
    assert client.delete(f"/api/scenes/{out['id']}").status_code == 204
    # ...and the same run opens as a Rerun recording of the closed-loop states
    rrd = client.get(f"/api/runs/{traj[0]['id']}/recording.rrd")
    assert rrd.status_code == 200, rrd.text
    assert rrd.headers["content-type"] == "application/x-rerun"
    from rerun.recording import load_recording

    path = tmp_path / "dlc.rrd"
    path.write_bytes(rrd.content)
    assert "/states/X" in repr(load_recording(str(path)).schema())
