"""A Monte Carlo job submitted over HTTP runs on a real Dask cluster (ESTUNE_TEST_DASK_ADDRESS,
started by .ci/run), and still completes when a worker process is killed mid-job."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import make_settings, wait_final
from test_jobs_service import JOB_YAML, N_RUNS

ADDRESS = os.environ.get("ESTUNE_TEST_DASK_ADDRESS")
pytestmark = [pytest.mark.dask,
              pytest.mark.skipif(not ADDRESS, reason="ESTUNE_TEST_DASK_ADDRESS not set "
                                 "(.ci/run starts a Dask scheduler and two workers)")]


def _estune_tasks() -> int:
    from distributed import Client

    def count(dask_scheduler: Any = None) -> int:  # nested: pickled by value, not by name
        tp = dask_scheduler.task_prefixes.get("estune")
        return 0 if tp is None else int(sum(tp.state_counts.values()))

    with Client(ADDRESS, timeout=10) as cl:
        return int(cl.run_on_scheduler(count))


def test_monte_carlo_job_runs_on_the_dask_workers(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    before = _estune_tasks()
    s = make_settings(tmp_path, dask_address=ADDRESS)
    with TestClient(create_app(s)) as c:
        job = c.post("/api/jobs", json={"yaml": JOB_YAML}).json()
        job = wait_final(c, job["id"], limit_s=300)
        assert job["status"] == "succeeded", job
        assert job["progress"]["succeeded"] == N_RUNS
        res = c.get(f"/api/jobs/{job['id']}/results").json()
        assert all(r["status"] == "ok" and r["dataset_checksum"] for r in res["runs"])
    assert _estune_tasks() > before  # the units were Dask tasks


def test_job_completes_when_a_dask_worker_is_killed(tmp_path: Path) -> None:
    from distributed import Client
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, dask_address=ADDRESS)
    slow = JOB_YAML.replace("duration: 1990.0", "duration: 19990.0")
    with TestClient(create_app(s)) as c, Client(ADDRESS, timeout=10) as cl:
        pids = cl.run(os.getpid)  # {worker address: pid}; their nannies restart them
        job = c.post("/api/jobs", json={"yaml": slow}).json()
        victim = None
        deadline = time.monotonic() + 120
        while victim is None and time.monotonic() < deadline:
            for addr, keys in cl.processing().items():
                if any(str(k).startswith("estune-") for k in keys):
                    victim = addr
            time.sleep(0.02)
        assert victim is not None, "no estune task was seen processing on a worker"
        os.kill(pids[victim], signal.SIGKILL)  # kill the worker while it holds a task
        job = wait_final(c, job["id"], limit_s=600)
        assert job["status"] == "succeeded", job
        assert job["progress"]["succeeded"] == N_RUNS
        runs = c.get(f"/api/jobs/{job['id']}/runs").json()
        assert len({r["run_id"] for r in runs}) == N_RUNS
