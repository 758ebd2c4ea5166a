"""Durable jobs: submitted over HTTP, stored before they run, executed once per run, retried
when a worker dies, cancellable, resumed after a restart, consistent when artifacts fail."""

from __future__ import annotations

import time
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import *
from service_fixtures import make_settings

JOB_YAML = """
job: battery-mc-test
model: {name: battery}
dataset:
  simulate: battery-soc
  options: {duration: 1990.0}
noise: [0.0003, 0.001]
realisations: 2
estimators:
  - estimator: ekf
    label: EKF
    config: {P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}
  - estimator: ukf
    label: UKF
    config: {P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}
metrics: {variables: [SOC, U_p], armse_last: 20}
"""
N_RUNS = 8


class Inline:
    """Runs each task at once in the calling thread (a fake executor for manager tests)."""

    capacity = 2

    def __init__(self, lose_first: int = 0, lose_always: bool = False) -> None:
        self.lose_first = lose_first
        self.lose_always = lose_always
        self.calls = 0
        self.cancelled: list[str] = []

    def submit(self, key: str, fn: Any, arg: Any) -> Future[Any]:
        from estune.execution import WorkerLostError

        self.calls += 1
        f: Future[Any] = Future()
        if self.lose_always or self.calls <= self.lose_first:
            f.set_exception(WorkerLostError("worker process exited with code -9"))
            return f
        try:
            f.set_result(fn(arg))
        except Exception as exc:  # noqa: BLE001  (the future carries it, like a pool)
            f.set_exception(exc)
        return f

    def cancel(self, key: str) -> None:
        self.cancelled.append(key)

    def close(self) -> None:
        pass


class Hanging(Inline):
    """Accepts tasks and never finishes them (a server killed mid-job, a slow run)."""

    def submit(self, key: str, fn: Any, arg: Any) -> Future[Any]:
        self.calls += 1
        f: Future[Any] = Future()
        f.set_running_or_notify_cancel()
        return f


def manager(tmp_path: Path, executor: Any, **over: Any) -> Any:
    from estune.execution.manager import JobManager
    from estune.store import ArtifactStore, Database

    s = make_settings(tmp_path, **over)
    s.data_dir.mkdir(parents=True, exist_ok=True)
    db = Database(s.db_url)
    return JobManager(s, db, ArtifactStore(s.artifacts_dir), executor_factory=lambda: executor)


def run_until_done(m: Any, job_id: str, ticks: int = 50) -> str:
    from estune.store.tables import JOB_FINAL, Job

    for _ in range(ticks):
        m.tick()
        with m.db.session() as s:
            status = s.get(Job, job_id).status
        if status in JOB_FINAL:
            return str(status)
    raise AssertionError("job did not finish")


def run_rows(m: Any, job_id: str) -> list[Any]:
    from estune.store.tables import Run
    from sqlalchemy import select

    with m.db.session() as s:
        return list(s.scalars(select(Run).where(Run.job_id == job_id)))


def done_lines(m: Any, job_id: str) -> list[str]:
    from estune.store.tables import JobLog
    from sqlalchemy import select

    with m.db.session() as s:
        return [x.message for x in s.scalars(select(JobLog).where(JobLog.job_id == job_id))
                if x.message.startswith("run ")]


def test_job_over_http_on_the_process_pool_with_live_events(client: Any) -> None:
    r = client.post("/api/jobs", json={"yaml": JOB_YAML})
    assert r.status_code == 201, r.text
    job = r.json()
    assert job["progress"]["total"] == N_RUNS  # stored before anything ran
    events = []
    with client.websocket_connect(f"/api/jobs/{job['id']}/events") as ws:
        while True:
            ev = ws.receive_json()
            events.append(ev)
            if ev["type"] == "snapshot" and ev["job"]["status"] in ("succeeded", "failed"):
                break
            if ev["type"] == "status" and ev["status"] in ("succeeded", "failed", "cancelled"):
                break
    assert events[0]["type"] == "snapshot"
    if events[-1]["type"] != "snapshot":  # the job ran while we listened
        assert {"run", "progress", "log"} <= {e["type"] for e in events}
        run_ev = next(e for e in events if e["type"] == "run")
        assert run_ev["partial"]["estimate"]["SOC"] and run_ev["metrics"]["armse"]["SOC"]
        if events[0]["job"]["status"] == "queued":  # a page opened early learns it started
            assert any(e["type"] == "status" and e["status"] == "running" for e in events)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job['id']}").json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.3)
    assert job["status"] == "succeeded", job
    assert job["progress"]["succeeded"] == N_RUNS
    res = client.get(f"/api/jobs/{job['id']}/results").json()
    assert len(res["runs"]) == N_RUNS
    for rec in res["runs"]:
        assert rec["status"] == "ok" and rec["software_version"]
        assert len(rec["dataset_checksum"]) == 64
        assert rec["config"]["estimator"] in ("ekf", "ukf") and rec["seed"] in (0, 1)
    # realisations differ only in noise: the two seeds of one noise level have different data
    sums = {(x["noise"], x["seed"]): x["dataset_checksum"] for x in res["runs"]}
    assert sums[(0.0003, 0)] != sums[(0.0003, 1)]
    metrics = {row["metric"] for row in res["summary"]}
    assert {"rmse", "armse"} <= metrics
    runs = client.get(f"/api/jobs/{job['id']}/runs").json()
    tr = client.get(f"/api/runs/{runs[0]['id']}/trace", params={"width": 50}).json()
    assert {c["role"] for c in tr["channels"]} >= {"estimate", "truth"}
    logs = client.get(f"/api/jobs/{job['id']}/logs").json()
    assert logs[0]["message"].startswith("submitted") and "finished" in logs[-1]["message"]
    assert client.get("/api/jobs/" + "0" * 32).status_code == 404


@pytest.mark.parametrize("body, field", [
    ({"yaml": JOB_YAML.replace("R: [1.0e-6]", "R: [-1.0]", 1)}, "estimators[0].config.R"),
    ({"yaml": "job: x\nmodel: [1"}, "job file"),
    ({"spec": {"job": "x"}}, "model"),
    ({"yaml": JOB_YAML, "spec": {}}, "spec"),
    ({"yaml": JOB_YAML.replace("realisations: 2", "realisations: 1001")}, "realisations"),
])
def test_bad_jobs_are_rejected_naming_the_field(client: Any, body: Any, field: str) -> None:
    r = client.post("/api/jobs", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith(field), r.json()["detail"]
    assert client.get("/api/jobs").json() == []  # nothing was stored


def test_worker_lost_is_retried_then_succeeds(tmp_path: Path, store_url: Any) -> None:
    ex = Inline(lose_first=1)
    m = manager(tmp_path, ex, database_url=store_url)
    job_id = m.submit(JOB_YAML)
    assert run_until_done(m, job_id) == "succeeded"
    rows = run_rows(m, job_id)
    assert all(r.status == "succeeded" for r in rows)
    assert sorted(r.attempts for r in rows).count(1) >= 1  # the lost unit's runs
    assert len(done_lines(m, job_id)) == N_RUNS


def test_worker_lost_beyond_the_limit_fails_with_the_reason(tmp_path: Path) -> None:
    m = manager(tmp_path, Inline(lose_always=True), run_attempts=2)
    job_id = m.submit(JOB_YAML)
    assert run_until_done(m, job_id) == "failed"
    for r in run_rows(m, job_id):
        assert r.status == "failed" and r.attempts == 2
        assert "worker lost 2 times" in r.error


def test_restart_requeues_and_every_run_is_stored_exactly_once(tmp_path: Path, store_url: Any) -> None:
    first = manager(tmp_path, Hanging(), database_url=store_url)
    job_id = first.submit(JOB_YAML)
    first.tick()  # dispatches units that will never come back: the server "dies" here
    assert {r.status for r in run_rows(first, job_id)} >= {"running"}
    ex = Inline()
    second = manager(tmp_path, ex, database_url=store_url)
    second.recover()
    assert {r.status for r in run_rows(second, job_id)} == {"pending"}
    assert run_until_done(second, job_id) == "succeeded"
    rows = run_rows(second, job_id)
    assert len(rows) == N_RUNS and all(r.status == "succeeded" for r in rows)
    lines = done_lines(second, job_id)
    assert len(lines) == N_RUNS and len(set(lines)) == N_RUNS
    # a late duplicate result (e.g. from a worker of the dead server) changes nothing
    from estune.execution.tasks import run_estimation_units
    from estune.experiments.runner import expand, load_job

    first_run = expand(load_job(_spec(second, job_id)))[0]
    res, checksum = run_estimation_units([first_run])[0]
    assert second.store_result(job_id, res, checksum) is False
    assert len(done_lines(second, job_id)) == N_RUNS


def test_restart_removes_live_files_of_jobs_that_ended(tmp_path: Path) -> None:
    first = manager(tmp_path, Hanging())
    job_id = first.submit(JOB_YAML)
    first.tick()
    live = first.live.root
    (live / job_id).mkdir(parents=True, exist_ok=True)
    (live / job_id / "r0.jsonl").write_text("{}\n")
    (live / ("f" * 32)).mkdir()  # a job that ended while the server was dying
    (live / ("f" * 32) / "r0.jsonl").write_text("{}\n")
    second = manager(tmp_path, Inline())
    second.recover()
    assert (live / job_id / "r0.jsonl").is_file()  # still active: its files stay
    assert not (live / ("f" * 32)).exists()


def _spec(m: Any, job_id: str) -> Any:
    from estune.store.tables import Job

    with m.db.session() as s:
        return s.get(Job, job_id).spec


def test_cancel_stops_running_units(tmp_path: Path, store_url: Any) -> None:
    ex = Hanging()
    m = manager(tmp_path, ex, database_url=store_url)
    job_id = m.submit(JOB_YAML)
    m.tick()
    assert m.cancel(job_id)
    assert run_until_done(m, job_id) == "cancelled"
    assert ex.cancelled  # running units were stopped
    assert {r.status for r in run_rows(m, job_id)} == {"cancelled"}
    assert m.cancel(job_id) is False


def test_time_limit_fails_the_job(tmp_path: Path) -> None:
    m = manager(tmp_path, Hanging())
    job_id = m.submit(JOB_YAML, time_limit_s=0.05)
    m.tick()
    time.sleep(0.1)
    assert run_until_done(m, job_id) == "failed"
    from estune.store.tables import Job

    with m.db.session() as s:
        assert "time limit" in s.get(Job, job_id).error


def test_artifact_writer_raising_fails_the_run_and_keeps_the_store_consistent(
        tmp_path: Path, store_url: Any) -> None:
    m = manager(tmp_path, Inline(), database_url=store_url)

    def broken(store: Any, rel: str, res: Any) -> str:
        # any failure but a full disk (that one is kept and retried: test_abuse_jobs.py)
        def writer(tmp: Path) -> None:
            tmp.write_bytes(b"partial")
            raise OSError(5, "Input/output error")

        return str(store.write_with(rel, writer))

    m.write_trace = broken
    job_id = m.submit(JOB_YAML)
    assert run_until_done(m, job_id) == "failed"
    for r in run_rows(m, job_id):
        assert r.status == "failed" and r.error.startswith("artifact:")
        assert r.trace_path is None and r.record["status"] == "failed"
    # only the job's documents (results.json, and report.md listing the failed runs as
    # `estune run` does), never a partial trace
    leftovers = [p for p in m.artifacts.root.rglob("*") if p.is_file()
                 and p.name not in ("results.json", "report.md")]
    assert leftovers == []


def test_local_pool_survives_a_killed_worker_and_can_stop_a_task() -> None:
    import math
    import os
    import signal

    from estune.execution import WorkerLostError
    from estune.execution.local import LocalPool

    pool = LocalPool(1)
    try:
        assert pool.submit("a", math.sqrt, 16.0).result(timeout=60) == 4.0
        slow = pool.submit("b", time.sleep, 30)
        deadline = time.monotonic() + 30
        while not slow.running() and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(pool.pids()[0], signal.SIGKILL)
        with pytest.raises(WorkerLostError):
            slow.result(timeout=30)
        assert pool.submit("c", math.sqrt, 9.0).result(timeout=60) == 3.0  # a fresh worker
        stuck = pool.submit("d", time.sleep, 30)
        while not stuck.running():
            time.sleep(0.05)
        pool.cancel("d")
        with pytest.raises(WorkerLostError):
            stuck.result(timeout=30)
        err = pool.submit("e", math.sqrt, -1.0)
        with pytest.raises(RuntimeError, match="ValueError"):
            err.result(timeout=60)
    finally:
        pool.close()


def test_executor_failure_puts_runs_back_in_the_queue(tmp_path: Path) -> None:
    class Broken(Inline):
        def submit(self, key: str, fn: Any, arg: Any) -> Future[Any]:
            raise ConnectionError("scheduler unreachable")

    m = manager(tmp_path, Broken())
    job_id = m.submit(JOB_YAML)
    with pytest.raises(ConnectionError):
        m.tick()
    assert {r.status for r in run_rows(m, job_id)} == {"pending"}
    m._executor = Inline()  # the cluster is back
    assert run_until_done(m, job_id) == "succeeded"


def test_websocket_client_leaving_unsubscribes(client: Any) -> None:
    from estune.execution.manager import JobManager

    svc = client.app.state.service
    original = JobManager._dispatch
    JobManager._dispatch = lambda self: None  # keep the job queued while we watch
    try:
        job = client.post("/api/jobs", json={"yaml": JOB_YAML}).json()
        with client.websocket_connect(f"/api/jobs/{job['id']}/events") as ws:
            assert ws.receive_json()["type"] == "snapshot"
            ws.send_text("hello")  # client messages are ignored
            svc.events.publish(job["id"], {"type": "log", "message": "x"})
            assert ws.receive_json()["message"] == "x"
        deadline = time.monotonic() + 10
        while svc.events._subs.get(job["id"]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not svc.events._subs.get(job["id"])
    finally:
        JobManager._dispatch = original


class DrawsLater(Inline):
    """Runs tasks at once, except the drawing of a report: held until ``release()``, as a
    local pool's worker draws it while the manager's loop goes on."""

    draws_locally = True

    def __init__(self) -> None:
        super().__init__()
        self.held: list[tuple[str, Any, Any, Future[Any]]] = []

    def submit(self, key: str, fn: Any, arg: Any, urgent: bool = False) -> Future[Any]:
        if not key.endswith(":outputs"):
            return super().submit(key, fn, arg)
        assert urgent, "a report is drawn ahead of queued runs"
        f: Future[Any] = Future()
        f.set_running_or_notify_cancel()
        self.held.append((key, fn, arg, f))
        return f

    def release(self, fail: bool = False) -> None:
        for _key, fn, arg, f in self.held:
            if fail:
                f.set_exception(RuntimeError("the drawing worker died"))
            else:
                f.set_result(fn(arg))
        self.held.clear()


def _ran_until_drawing(tmp_path: Path) -> tuple[DrawsLater, Any, str]:
    """A job whose runs are done and whose report is being drawn (held by the executor)."""
    ex = DrawsLater()
    m = manager(tmp_path, ex)
    job_id = m.submit(JOB_YAML)
    for _ in range(20):
        m.tick()
    return ex, m, job_id


def test_report_is_drawn_by_the_pool_and_the_job_is_final_only_after(tmp_path: Path) -> None:
    from estune.store.tables import Job

    ex, m, job_id = _ran_until_drawing(tmp_path)
    assert [k for k, *_ in ex.held] == [f"{job_id}:outputs"], "drawn once, by the executor"
    with m.db.session() as s:
        assert s.get(Job, job_id).status == "running", "not final before its report exists"
    assert not m.artifacts.exists(f"jobs/{job_id}/output/report.md")
    ex.release()
    assert run_until_done(m, job_id, ticks=3) == "succeeded"
    assert m.artifacts.exists(f"jobs/{job_id}/output/report.md")
    assert any(p.suffix == ".png" for p in m.artifacts.path(f"jobs/{job_id}/output").iterdir())


def test_a_failed_drawing_is_logged_and_the_job_stands(tmp_path: Path) -> None:
    ex, m, job_id = _ran_until_drawing(tmp_path)
    ex.release(fail=True)
    assert run_until_done(m, job_id, ticks=3) == "succeeded"
    from estune.store.tables import JobLog
    from sqlalchemy import select

    with m.db.session() as s:
        lines = [x.message for x in s.scalars(select(JobLog).where(JobLog.job_id == job_id))]
    assert "report: cannot write report.md/figures: the drawing worker died" in lines


def test_local_pool_runs_an_urgent_task_beside_a_long_run() -> None:
    """One worker busy with a long run and one run queued: a report drawn after them would
    leave a finished job reading 'running' for as long; the spare worker draws it now."""
    import math
    import time

    from estune.execution.local import LocalPool

    pool = LocalPool(1)
    try:
        long_run = pool.submit("job:long", time.sleep, 20.0)
        queued = pool.submit("job:next", time.sleep, 0.0)
        t0 = time.monotonic()
        assert pool.submit("job:outputs", math.sqrt, 16.0, urgent=True).result(timeout=60) == 4.0
        assert time.monotonic() - t0 < 15.0
        assert not long_run.done() and not queued.done(), "runs keep to the pool's capacity"
        assert len(pool.pids()) == 2
    finally:
        pool.close()
