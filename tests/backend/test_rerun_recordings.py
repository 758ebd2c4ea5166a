"""Rerun recordings of runs and jobs, served with Rerun's media type, and the SDK/viewer pins."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import *
from service_fixtures import EKF_BATTERY, REPO_ROOT, battery_dataset

MEDIA = "application/x-rerun"


def _entities(path: Path) -> tuple[str, set[str]]:
    from rerun.recording import load_recording

    rec = load_recording(str(path))
    text = repr(rec.schema())
    return rec.recording_id(), set(re.findall(r"/[A-Za-z0-9_/-]+", text))


def test_run_recording_has_estimate_truth_band_and_rmse(client: Any, tmp_path: Path) -> None:
    battery_dataset(samples=300)
    out = client.post("/api/runs", json={"model": "battery", "dataset": "battery-test",
                                         "config": EKF_BATTERY, "save": True}).json()
    r = client.get(f"/api/runs/{out['id']}/recording.rrd")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == MEDIA
    f = tmp_path / "run.rrd"
    f.write_bytes(r.content)
    rec_id, paths = _entities(f)
    assert rec_id == f"run-{out['id']}"
    for p in ("/states/SOC/estimate", "/states/SOC/truth", "/states/SOC/plus_2sigma",
              "/rmse/SOC", "/residuals/U_t", "/innovations/U_t", "/outputs/U_t/measured"):
        assert any(x.startswith(p) for x in paths), (p, sorted(paths)[:20])
    # served again from the stored artifact
    assert client.get(f"/api/runs/{out['id']}/recording.rrd").content == r.content
    assert client.get("/api/runs/q-nothere/recording.rrd").status_code == 404


def test_job_recording_compares_tunings(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from estune.execution.manager import JobManager
    from estune.store import ArtifactStore, Database
    from fastapi.testclient import TestClient
    from service_fixtures import make_settings
    from test_api_comparisons import TWO_TUNINGS
    from test_jobs_service import Inline, run_until_done

    s = make_settings(tmp_path)
    s.data_dir.mkdir(parents=True, exist_ok=True)
    m = JobManager(s, Database(s.db_url), ArtifactStore(s.artifacts_dir),
                   executor_factory=Inline)
    job_id = m.submit(TWO_TUNINGS)
    assert run_until_done(m, job_id) == "succeeded"
    with TestClient(create_app(s, start_jobs=False)) as c:
        runs = c.get(f"/api/jobs/{job_id}/runs").json()
        one = c.get(f"/api/runs/{runs[0]['id']}/recording.rrd")
        assert one.status_code == 200 and one.headers["content-type"] == MEDIA
        r = c.get(f"/api/jobs/{job_id}/recording.rrd")
        assert r.status_code == 200 and r.headers["content-type"] == MEDIA
    f = tmp_path / "job.rrd"
    f.write_bytes(r.content)
    rec_id, paths = _entities(f)
    assert rec_id == f"job-{job_id}"
    assert any(p.startswith("/rmse/SOC/noise_0_001/tight") for p in paths), sorted(paths)
    assert any(p.startswith("/rmse/SOC/noise_0_001/loose") for p in paths)
    assert any(p.startswith("/estimates/SOC/noise_0_001/truth") for p in paths)


def test_rerun_sdk_pin_matches_the_web_viewer_pin() -> None:
    import rerun

    pkg = REPO_ROOT / "frontend" / "package.json"
    if not pkg.is_file():
        pytest.skip("frontend/package.json not present yet")
    deps = json.loads(pkg.read_text()).get("dependencies", {})
    viewer = deps.get("@rerun-io/web-viewer")
    if viewer is None:
        pytest.skip("the frontend has not pinned @rerun-io/web-viewer yet")
    req = (REPO_ROOT / "backend" / "requirements.in").read_text()
    assert "rerun-sdk==0.33.0" in req
    assert rerun.__version__ == "0.33.0"
    assert viewer == rerun.__version__
    react = deps.get("@rerun-io/web-viewer-react")
    assert react in (None, rerun.__version__)
