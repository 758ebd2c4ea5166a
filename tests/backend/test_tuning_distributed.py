"""Tuning studies spread over workers through the job service: the local process pool with two
workers, the real Dask cluster with the PostgreSQL store (ESTUNE_TEST_DASK_ADDRESS,
ESTUNE_TEST_POSTGRES_URL, started by .ci/run), and a server killed with SIGKILL mid-study that
resumes from the study's storage."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import yaml
from service_fixtures import make_settings, wait_final
from test_tuning import JOB as TINY_JOB

N_TRIALS = 40

# test_tuning's short T9.2 battery experiment (3 h at Ts = 10 s, 2 realisations, ~0.1 s per
# trial) as a larger TPE study whose dead workers' trials go stale after 6 s
JOB: dict[str, Any] = {
    **TINY_JOB, "job": "tune-dist",
    "options": {"tune": {**TINY_JOB["options"]["tune"], "n_trials": N_TRIALS, "sampler": "tpe",
                         "stale_after_s": 6}},
}


def _job(name: str, **tune: Any) -> dict[str, Any]:
    job = {**JOB, "job": name, "options": {"tune": {**JOB["options"]["tune"], **tune}}}
    return job


def _trials(url: str, name: str) -> list[Any]:
    import optuna
    from estune.tuning.study import open_storage

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # open_storage: the server may be creating Optuna's tables at this very moment
    return optuna.load_study(study_name=name, storage=open_storage(url)).get_trials(
        deepcopy=False)


def _check_study(trials: list[Any], results: dict[str, Any]) -> Counter[str]:
    """Exactly N_TRIALS finished trials, unique numbers, the reported best is the stored min;
    returns the trials per worker."""
    import math

    assert len(trials) == N_TRIALS
    assert all(t.state.is_finished() for t in trials)
    assert sorted(t.number for t in trials) == list(range(N_TRIALS))
    finite = [t.value for t in trials if t.value is not None and math.isfinite(t.value)]
    records = results["runs"][0].get("results") or results["runs"]
    auto = next(r for r in records if r["label"].endswith("[tuning]")
                and "auto-tuned" in r["label"])
    # the auto-tuned config re-evaluated on the tuning set scores the study's best
    assert auto["metrics"]["score"] == pytest.approx(min(finite), rel=1e-9)
    return Counter(t.user_attrs["worker"]["worker"] for t in trials)


def test_two_local_workers_run_one_study_exactly_once(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from estune.tuning import storage_url
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, workers=2)
    with TestClient(create_app(s)) as c:
        job = c.post("/api/jobs", json={"yaml": yaml.safe_dump(_job("tune-local"))}).json()
        job = wait_final(c, job["id"], limit_s=300)
        assert job["status"] == "succeeded", job
        results = c.get(f"/api/jobs/{job['id']}/results").json()
        logs = [x["message"] for x in c.get(f"/api/jobs/{job['id']}/logs").json()]
        report = c.get(f"/api/jobs/{job['id']}/report")
    assert "fanned out over 2 workers" in logs
    assert report.status_code == 200 and "on 2 workers" in report.text
    trials = _trials(storage_url(None, database_url=s.db_url, data_dir=s.data_dir),
                     "tune-local")
    per_worker = _check_study(trials, results)
    assert len(per_worker) == 2 and sum(per_worker.values()) == N_TRIALS
    assert trials[0].user_attrs["raw"] and trials[0].value == pytest.approx(1.0)  # the base


def test_cli_tune_with_two_workers(tmp_path: Path) -> None:
    import json

    from estune.tuning.cli import app
    from typer.testing import CliRunner

    f = tmp_path / "tune.yaml"
    f.write_text(yaml.safe_dump(_job("tune-cli", n_trials=12,
                                     storage=f"sqlite:///{tmp_path / 's.db'}")))
    res = CliRunner().invoke(app, ["tune", str(f), "--out", str(tmp_path / "out"), "-j", "2"])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert doc["study"]["parts"] == 2 and doc["study"]["n_trials"] == 12
    assert sorted(t["number"] for t in doc["trials"]) == list(range(12))
    assert {t["state"] for t in doc["trials"]} <= {"COMPLETE", "FAIL", "PRUNED"}


# ---- the real Dask cluster with the PostgreSQL store ------------------------------------------
DASK = os.environ.get("ESTUNE_TEST_DASK_ADDRESS")
PG = os.environ.get("ESTUNE_TEST_POSTGRES_URL")


@pytest.mark.dask
@pytest.mark.postgres
@pytest.mark.skipif(not (DASK and PG), reason="ESTUNE_TEST_DASK_ADDRESS and "
                    "ESTUNE_TEST_POSTGRES_URL not set (.ci/run starts both)")
def test_dask_cluster_and_postgres_store_every_trial_once(tmp_path: Path) -> None:
    import uuid

    from estune.api.app import create_app
    from estune.store.db import SCHEMA_HEAD, make_engine, schema_version
    from estune.tuning import storage_url
    from fastapi.testclient import TestClient
    from sqlalchemy import create_engine, inspect, text
    from sqlalchemy.engine import make_url

    assert PG is not None
    schema = "t_" + uuid.uuid4().hex[:10]
    admin = create_engine(PG)
    with admin.begin() as conn:
        conn.execute(text(f"CREATE SCHEMA {schema}"))
    db_url = f"{PG}{'&' if '?' in PG else '?'}options=-csearch_path%3D{schema}"
    try:
        s = make_settings(tmp_path, dask_address=DASK, database_url=db_url)
        with TestClient(create_app(s)) as c:
            job = c.post("/api/jobs", json={"yaml": yaml.safe_dump(_job("tune-dask"))}).json()
            job = wait_final(c, job["id"], limit_s=600)
            assert job["status"] == "succeeded", job
            results = c.get(f"/api/jobs/{job['id']}/results").json()
        url = storage_url(None, database_url=db_url)
        assert make_url(url).query["options"] == f"-csearch_path={schema}_optuna"
        per_worker = _check_study(_trials(url, "tune-dask"), results)
        assert len(per_worker) == 2, per_worker  # the cluster's two workers both ran trials
        # Optuna's tables and its alembic_version live in their own schema: the store's
        # migration state is untouched and it has no Optuna table
        store = make_engine(db_url)
        try:
            assert schema_version(store) == SCHEMA_HEAD
            assert "trials" not in inspect(store).get_table_names()
        finally:
            store.dispose()
    finally:
        with admin.begin() as conn:
            conn.execute(text(f"DROP SCHEMA IF EXISTS {schema}_optuna CASCADE"))
            conn.execute(text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()


# ---- server killed mid-study ------------------------------------------------------------------
def _serve(data: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "ESTUNE_DATA_DIR": str(data), "ESTUNE_WORKERS": "2"}
    for k in ("ESTUNE_API_TOKEN", "ESTUNE_DASK_ADDRESS", "ESTUNE_DATABASE_URL"):
        env.pop(k, None)
    exe = Path(sys.executable).with_name("estune")
    return subprocess.Popen([str(exe), "serve", "--port", str(port), "--log-level", "warning"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


@pytest.mark.slow
def test_study_resumes_after_the_server_is_killed(tmp_path: Path) -> None:
    import httpx
    from estune.tuning import storage_url
    from test_jobs_service_faults import _free_port, _kill_group, _wait_up

    data = tmp_path / "data"
    port = _free_port()
    # 9 h records: ~0.3 s per trial, so the kill lands in the middle of the study
    job = _job("tune-kill")
    job["dataset"] = {**job["dataset"], "options": {**job["dataset"]["options"],
                                                    "duration": 32400.0}}
    url = storage_url(None, data_dir=data)
    proc = _serve(data, port)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
            _wait_up(c, proc)
            job_id = c.post("/api/jobs", json={"yaml": yaml.safe_dump(job)}).json()["id"]
            deadline = time.monotonic() + 300
            before: dict[int, Any] = {}
            while time.monotonic() < deadline and len(before) < 6:
                time.sleep(0.05)
                try:
                    before = {t.number: t for t in _trials(url, "tune-kill")
                              if t.state.is_finished()}
                except KeyError:  # the study is not created yet
                    continue
            _kill_group(proc)
        assert 6 <= len(before) < N_TRIALS, f"the kill did not land mid-study ({len(before)})"
        # read again after the kill: a trial may have finished between poll and kill
        before = {t.number: t for t in _trials(url, "tune-kill") if t.state.is_finished()}
        proc = _serve(data, port)
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
            _wait_up(c, proc)
            doc = wait_final(c, job_id, limit_s=600)
            assert doc["status"] == "succeeded", doc
            logs = [x["message"] for x in c.get(f"/api/jobs/{job_id}/logs").json()]
    finally:
        if proc.poll() is None:
            _kill_group(proc)
    assert any(m.startswith("server restarted") for m in logs)
    after = _trials(url, "tune-kill")
    assert len(after) == N_TRIALS and all(t.state.is_finished() for t in after)
    assert sorted(t.number for t in after) == list(range(N_TRIALS))
    by_number = {t.number: t for t in after}
    for n, t in before.items():  # finished before the kill: kept as they were, not re-run
        a = by_number[n]
        assert (a.state, a.values, a.params, a.datetime_complete) == (
            t.state, t.values, t.params, t.datetime_complete)
    # the trials the kill interrupted were failed (stale heartbeat), each counted once
    killed = [t for t in after if t.state.name == "FAIL" and t.number not in before]
    assert len(killed) <= 2


def test_a_killed_pool_worker_is_replaced_and_its_trial_counted_once(tmp_path: Path) -> None:
    import signal

    from estune.api.app import create_app
    from estune.tuning import storage_url
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, workers=2)
    job = _job("tune-worker-kill")
    job["dataset"] = {**job["dataset"], "options": {**job["dataset"]["options"],
                                                    "duration": 32400.0}}
    url = storage_url(None, database_url=s.db_url, data_dir=s.data_dir)
    with TestClient(create_app(s)) as c:
        job_id = c.post("/api/jobs", json={"yaml": yaml.safe_dump(job)}).json()["id"]
        pool = c.app.state.service.jobs.executor  # type: ignore[attr-defined]
        deadline = time.monotonic() + 300
        running: list[Any] = []
        while time.monotonic() < deadline:
            time.sleep(0.05)
            status = c.get(f"/api/jobs/{job_id}").json()["status"]
            assert status in ("queued", "running"), status
            try:
                trials = _trials(url, "tune-worker-kill")
            except KeyError:  # the study is not created yet
                continue
            running = [t for t in trials if t.state.name == "RUNNING"]
            if sum(t.state.is_finished() for t in trials) >= 4 and running:
                break
        victim = running[0].user_attrs["worker"]["pid"]
        assert victim in pool.pids()
        os.kill(victim, signal.SIGKILL)  # the pool worker dies in the middle of a trial
        doc = wait_final(c, job_id, limit_s=600)
        logs = [x["message"] for x in c.get(f"/api/jobs/{job_id}/logs").json()]
    assert doc["status"] == "succeeded", doc
    assert any("worker lost" in m and "restarted" in m for m in logs), logs
    after = _trials(url, "tune-worker-kill")
    assert len(after) == N_TRIALS and all(t.state.is_finished() for t in after)
    assert sorted(t.number for t in after) == list(range(N_TRIALS))
    # the trial the worker was in when killed (often not the one seen RUNNING above: a trial
    # takes ~0.2 s) was failed by a heartbeat check and never run again; a kill between two
    # trials leaves none
    failed = [t for t in after if t.state.name == "FAIL" and t.user_attrs["worker"]["pid"] == victim]
    assert len(failed) <= 1, failed
    assert all(t.state.name == "COMPLETE" for t in after if t not in failed)
    pids = {t.user_attrs["worker"]["pid"] for t in after}
    assert victim in pids and len(pids) == 3  # the replacement worker took over its part
