"""/api/comparisons over stored runs and /api/tunings (saved named configurations)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import EKF_BATTERY, make_settings
from test_jobs_service import Inline, run_until_done

TWO_TUNINGS = """
job: battery-two-tunings
model: {name: battery}
dataset: {simulate: battery-soc, options: {duration: 1990.0}}
noise: [0.001]
realisations: 2
estimators:
  - estimator: ekf
    label: tight
    config: {P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}
  - estimator: ekf
    label: loose
    config: {P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-4, 1.0e-4, 1.0e-6,
             1.0e-6, 1.0], R: [1.0e-6], jit: false}
metrics: {variables: [SOC], armse_last: 20}
"""


@pytest.fixture
def finished_job(tmp_path: Path) -> tuple[Any, str]:
    from estune.execution.manager import JobManager
    from estune.store import ArtifactStore, Database

    s = make_settings(tmp_path)
    s.data_dir.mkdir(parents=True, exist_ok=True)
    m = JobManager(s, Database(s.db_url), ArtifactStore(s.artifacts_dir),
                   executor_factory=Inline)
    job_id = m.submit(TWO_TUNINGS)
    assert run_until_done(m, job_id) == "succeeded"
    return s, job_id


def test_comparison_table_and_best_tuning(finished_job: tuple[Any, str]) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    settings, job_id = finished_job
    with TestClient(create_app(settings, start_jobs=False)) as c:
        res = c.get(f"/api/jobs/{job_id}/results").json()
        out = c.get("/api/comparisons", params={"model": "battery", "noise": 0.001,
                                                 "variable": "SOC"}).json()
        assert out["runs"] == 4
        for label in ("tight", "loose"):
            vals = [r["metrics"]["armse"]["SOC"] for r in res["runs"] if r["label"] == label]
            row = next(r for r in out["rows"] if r["label"] == label and r["metric"] == "armse")
            assert row["n"] == 2 and row["mean"] == pytest.approx(np.mean(vals))
            assert row["dataset"] == "sim:battery-soc" and row["jobs"] == [job_id]
        armse = {r["label"]: r["mean"] for r in out["rows"] if r["metric"] == "armse"}
        best = out["best"]
        assert len(best) == 1 and best[0]["label"] == min(armse, key=armse.get)
        assert c.get("/api/comparisons", params={"noise": 0.5}).json()["rows"] == []
        assert c.get("/api/comparisons", params={"estimator": "ukf"}).json()["runs"] == 0


def test_tunings_save_list_conflict_delete(client: Any) -> None:
    body = {"name": "battery tight", "model": "battery", "config": dict(EKF_BATTERY),
            "metrics": {"armse": {"SOC": 1e-4}}}
    r = client.post("/api/tunings", json=body)
    assert r.status_code == 201, r.text
    t = r.json()
    assert t["estimator"] == "ekf" and t["config"]["Q"] == EKF_BATTERY["Q"]
    assert client.post("/api/tunings", json=body).status_code == 409
    body2 = dict(body, config=dict(EKF_BATTERY, R=[1e-5]), overwrite=True)
    t2 = client.post("/api/tunings", json=body2).json()
    rows = client.get("/api/tunings", params={"model": "battery"}).json()
    assert [x["id"] for x in rows] == [t2["id"]] and rows[0]["config"]["R"] == [1e-5]
    bad = client.post("/api/tunings", json=dict(body, name="x", config=dict(EKF_BATTERY,
                                                                             P0=[0.0] * 5)))
    assert bad.status_code == 422 and bad.json()["detail"].startswith("config.P0")
    assert client.post("/api/tunings", json=dict(body, name="../etc")).status_code == 422
    assert client.delete(f"/api/tunings/{t2['id']}").status_code == 204
    assert client.get(f"/api/tunings/{t2['id']}").status_code == 404


def _as_v1(record: dict[str, Any]) -> dict[str, Any]:
    """A run record as estune wrote it before results schema 2."""
    m = dict(record["metrics"])
    v1 = {"rmse": m.pop("rmse_thesis"), "armse": m.pop("armse_thesis"),
          "rmse_total": m.pop("rmse")}
    m.pop("armse")
    out = {k: v for k, v in record.items() if k != "schema_version"}
    return {**out, "metrics": {**m, **v1}}


def test_runs_stored_before_schema_2_still_compare(finished_job: tuple[Any, str]) -> None:
    from estune.api.app import create_app
    from estune.store import Database
    from estune.store.tables import Job, Run
    from fastapi.testclient import TestClient
    from sqlalchemy import select

    settings, job_id = finished_job
    db = Database(settings.db_url)
    with db.session() as s:
        new = {r.id: dict(r.record) for r in s.scalars(select(Run).where(Run.job_id == job_id))}
        for r in s.scalars(select(Run).where(Run.job_id == job_id)):
            r.record = _as_v1(new[r.id])
        job = s.get(Job, job_id)
        assert job is not None and job.summary
        names = {"rmse_thesis": "rmse", "armse_thesis": "armse", "rmse": "rmse_total"}
        job.summary = [{**row, "metric": names[row["metric"]]} for row in job.summary
                       if row["metric"] in names]
    with TestClient(create_app(settings, start_jobs=False)) as c:
        out = c.get("/api/comparisons", params={"variable": "SOC"}).json()
        res = c.get(f"/api/jobs/{job_id}/results").json()
        stored = c.get(f"/api/jobs/{job_id}/runs").json()
    assert out["runs"] == 4
    # the stored-run rows (the Tune page's slow run reads them) also speak schema 2
    assert all(set(r["metrics"]) >= {"rmse", "rmse_thesis"} and "rmse_total" not in r["metrics"]
               for r in stored)
    for label in ("tight", "loose"):
        recs = [r for r in new.values() if r["label"] == label]
        rows = {r["metric"]: r for r in out["rows"] if r["label"] == label}
        # the old numbers under their schema-2 names; the conventional ARMSE was never stored
        assert set(rows) == {"rmse", "rmse_thesis", "armse_thesis"}
        for metric in rows:
            want = np.mean([r["metrics"][metric]["SOC"] for r in recs])
            assert rows[metric]["mean"] == pytest.approx(want, rel=1e-12)
    assert res["schema_version"] == 2
    for run in res["runs"]:
        assert set(run["metrics"]) >= {"rmse", "rmse_thesis", "armse_thesis"}
        assert "armse" not in run["metrics"] and "rmse_total" not in run["metrics"]
        assert run["metrics"]["rmse"] == new[f"{job_id}:{run['run_id']}"]["metrics"]["rmse"]
    assert {r["metric"] for r in res["summary"]} == {"rmse", "rmse_thesis", "armse_thesis"}
