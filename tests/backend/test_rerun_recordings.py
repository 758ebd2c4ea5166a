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
    # RMSE(t) one panel per unit: SOC is dimensionless, U_p in V, R_s and R_p in Ohm
    for p in ("/states/SOC/estimate", "/states/SOC/truth", "/states/SOC/plus_2sigma",
              "/rmse/1/SOC", "/rmse/V/U_p", "/rmse/Ohm/R_s", "/rmse/Ohm/R_p", "/residuals/U_t",
              "/innovations/U_t", "/outputs/U_t/measured"):
        assert any(x.startswith(p) for x in paths), (p, sorted(paths)[:20])
    # served again from the stored artifact
    assert client.get(f"/api/runs/{out['id']}/recording.rrd").content == r.content
    assert client.get("/api/runs/q-nothere/recording.rrd").status_code == 404


def test_recording_plots_open_fitted_to_the_whole_run() -> None:
    import numpy as np
    from estune.viz.rerun import _fit

    fit = _fit(np.arange(0.0, 32401.0, 10.0))  # a 9 h record
    # the x axis spans first to last sample (nanoseconds on the "time" duration timeline)
    assert fit["axis_x"].view_range.as_arrow_array().to_pylist() == [
        {"start": 0, "end": 32_400_000_000_000}]
    assert _fit(np.array([1.0])) == {}


def test_every_plot_of_a_run_recording_is_fitted_and_rmse_split_by_unit(monkeypatch) -> None:
    import numpy as np
    import rerun.blueprint as rrb
    from estune.viz.rerun import run_recording

    views: list[dict[str, Any]] = []
    real = rrb.TimeSeriesView

    def spy(**kw: Any) -> Any:
        views.append(kw)
        return real(**kw)

    monkeypatch.setattr(rrb, "TimeSeriesView", spy)
    t = np.arange(0.0, 32401.0, 10.0)
    one = np.ones_like(t)
    cols = {"t": t, "x:SOC": one, "xhat:SOC": one * 1.01, "x:U_p": one, "xhat:U_p": one,
            "z:U_t": one, "resid:U_t": one}
    run_recording(cols, {"state_names": ["SOC", "U_p"], "output_names": ["U_t"],
                         "units": {"U_p": "V"}}, "fit")
    assert views and all("axis_x" in v and "time_ranges" in v for v in views), views
    rmse = sorted(v["name"] for v in views if str(v["origin"]).startswith("rmse"))
    assert rmse == ["RMSE(t) [1]", "RMSE(t) [V]"]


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
