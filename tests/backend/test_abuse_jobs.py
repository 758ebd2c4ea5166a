"""Standing abuse suite for job submission (issue 15): bursts of concurrent submissions, limits
a job file cannot raise, YAML/JSON bombs and depth, storage URLs from users, a full disk,
and bad input that must be a 4xx at submit, never a 500 or a job that fails later.

Uploads (bombs, CSRF) are in test_abuse_uploads.py."""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import *
from service_fixtures import make_settings

#: one short EKF run: the burst tests submit many of these
TINY_JOB = """
job: burst-{i}
model: {{name: battery}}
dataset:
  simulate: battery-soc
  options: {{duration: 190.0}}
estimators:
  - estimator: ekf
    config: {{P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-05], jit: false}}
metrics: {{variables: [SOC]}}
"""


class ThreadExecutor:
    """The manager's executor contract on a thread pool: the real tasks, run in-process
    (cheap enough to run a hundred jobs on a 2-core machine)."""

    capacity = 2

    def __init__(self) -> None:
        self.pool = ThreadPoolExecutor(2)

    def submit(self, key: str, fn: Any, arg: Any) -> Future[Any]:
        return self.pool.submit(fn, arg)

    def cancel(self, key: str) -> None:
        pass

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _app_client(tmp_path: Path, monkeypatch: Any, **over: Any) -> Any:
    from estune.api.app import create_app
    from estune.execution.manager import JobManager
    from fastapi.testclient import TestClient

    monkeypatch.setattr(JobManager, "_default_executor", lambda self: ThreadExecutor())
    return TestClient(create_app(make_settings(tmp_path, **over)))


def _burst(client: Any, n: int, tag: str) -> list[str]:
    """n concurrent POST /api/jobs; every one must be accepted."""
    start = threading.Barrier(n)

    def post(i: int) -> Any:
        start.wait()
        return client.post("/api/jobs", json={"yaml": TINY_JOB.format(i=f"{tag}-{i}")})

    with ThreadPoolExecutor(n) as pool:
        answers = list(pool.map(post, range(n)))
    assert [r.status_code for r in answers] == [201] * n, [r.text for r in answers
                                                            if r.status_code != 201][:3]
    return [r.json()["id"] for r in answers]


def _wait_all(client: Any, ids: list[str], limit_s: float = 300) -> list[dict[str, Any]]:
    deadline = time.monotonic() + limit_s
    pending = set(ids)
    rows: dict[str, dict[str, Any]] = {}
    while pending and time.monotonic() < deadline:
        for row in client.get("/api/jobs", params={"limit": 500}).json():
            if row["id"] in pending and row["status"] in ("succeeded", "failed", "cancelled"):
                rows[row["id"]] = row
                pending.discard(row["id"])
        time.sleep(0.3)
    assert not pending, f"{len(pending)} accepted jobs never finished"
    return [rows[i] for i in ids]


@pytest.mark.parametrize("bursts", [int(os.environ.get("ESTUNE_BURSTS", "2"))])
def test_concurrent_submissions_all_run_and_none_is_failed_unrun(
        tmp_path: Path, monkeypatch: Any, store_url: Any, bursts: int) -> None:
    """Issue 15 #1: 50 concurrent POST /api/jobs got 201 each, and a few were finalized as
    failed ("every run failed; first: None") with their runs left pending. The target is
    10 bursts of 50 (ESTUNE_BURSTS=10); the suite runs 2."""
    with _app_client(tmp_path, monkeypatch, database_url=store_url) as client:
        ids: list[str] = []
        for b in range(bursts):
            ids += _burst(client, 50, f"b{b}")
        rows = _wait_all(client, ids)
        wrong = [(r["id"], r["status"], r["error"], r["progress"]) for r in rows
                 if r["status"] != "succeeded"]
        assert wrong == [], wrong[:3]
        for r in rows:
            assert r["progress"]["succeeded"] == 1 and r["progress"]["pending"] == 0
