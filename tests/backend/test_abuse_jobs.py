"""Standing abuse suite for job submission (issue 15): bursts of concurrent submissions, limits
a job file cannot raise, YAML/JSON bombs and depth, storage URLs from users, a full disk,
and bad input that must be a 4xx at submit, never a 500 or a job that fails later.

Uploads (bombs, CSRF) are in test_abuse_uploads.py."""

from __future__ import annotations

import errno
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


def _wait_all(client: Any, ids: list[str]) -> list[dict[str, Any]]:
    # a job costs ~0.5 s here (run, results.json, report and figures) on 2 threads
    deadline = time.monotonic() + 60 + 1.5 * len(ids)
    pending = set(ids)
    rows: dict[str, dict[str, Any]] = {}
    while pending and time.monotonic() < deadline:
        for row in client.get("/api/jobs", params={"limit": 500}).json():
            if row["id"] in pending and row["status"] in ("succeeded", "failed", "cancelled"):
                rows[row["id"]] = row
                pending.discard(row["id"])
        time.sleep(0.3)
    wrong = [(r["id"], r["status"], r["error"]) for r in rows.values()
             if r["status"] != "succeeded"]
    assert wrong == [], wrong[:3]  # checked first: a slow drain must not hide these
    if pending:
        left = [client.get(f"/api/jobs/{i}").json() for i in sorted(pending)[:5]]
        raise AssertionError(f"{len(pending)} of {len(ids)} accepted jobs not final in time "
                             f"(first: {[(j['status'], j['progress']) for j in left]})")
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
        t0 = time.monotonic()
        rows = _wait_all(client, ids)
        print(f"{len(ids)} jobs in {bursts} bursts of 50: all final "
              f"{time.monotonic() - t0:.0f} s after the last burst")
        wrong = [(r["id"], r["status"], r["error"], r["progress"]) for r in rows
                 if r["status"] != "succeeded"]
        assert wrong == [], wrong[:3]
        for r in rows:
            assert r["progress"]["succeeded"] == 1 and r["progress"]["pending"] == 0


# ---- limits a job file cannot raise; bad input is a 4xx at submit --------------------------
BASE_JOB = TINY_JOB.format(i="abuse")

TUNING_JOB = BASE_JOB.replace("job: burst-abuse", "job: tune-abuse\nkind: tuning") + """
options:
  tune: {estimator: ekf, base: EKF, n_trials: 5}
"""


def _post(client: Any, text: str) -> Any:
    t0 = time.perf_counter()
    r = client.post("/api/jobs", json={"yaml": text})
    return r, time.perf_counter() - t0


@pytest.mark.parametrize("text, field", [
    # issue 15 #4: a job may not raise the server's limits
    (BASE_JOB + "limits: {max_samples: 1e12}\n", "limits.max_samples"),
    (BASE_JOB + "limits: {max_runs: 1000000}\n", "limits.max_runs"),
    (BASE_JOB + "realisations: 1e9\n", "realisations"),
    (BASE_JOB + "realisations: 1000\nnoise: [" + ", ".join(["0.001"] * 20) + "]\n",
     "limits.max_runs"),
    (BASE_JOB + "seeds: [" + ", ".join(str(i) for i in range(1001)) + "]\n", "realisations"),
    (TUNING_JOB.replace("n_trials: 5", "n_trials: 100000"), "options.tune.n_trials"),
    (TUNING_JOB + "realisations: 1001\n", "realisations"),
    # issue 15 #3: the server chooses the study's storage
    (TUNING_JOB.replace("n_trials: 5", "n_trials: 5, storage: 'sqlite:////tmp/x/evil.db'"),
     "options.tune.storage"),
    (TUNING_JOB.replace(
        "n_trials: 5", "n_trials: 5, storage: 'postgresql+psycopg://u:hunter2@10.0.0.1:22/x'"),
     "options.tune.storage"),
    # issue 15 #9: values that failed later (or with a 500) fail at submit
    (BASE_JOB.replace("duration: 190.0", "duration: .inf"), "dataset.options.duration"),
    (BASE_JOB.replace("duration: 190.0", "duration: .nan"), "dataset.options.duration"),
    (BASE_JOB.replace("duration: 190.0", "duration: 190.0, Ts: 0"), "dataset.options.Ts"),
    (BASE_JOB.replace("duration: 190.0", "duration: 1.0e300, Ts: 1.0e-300"),
     "limits.max_samples"),
    (BASE_JOB.replace("simulate: battery-soc\n  options: {duration: 190.0}", "name: ../x"),
     "dataset.name"),
    (BASE_JOB.replace("simulate: battery-soc\n  options: {duration: 190.0}",
                      "name: /etc/passwd"), "dataset.name"),
])
def test_job_limits_and_bad_values_are_422_at_submit(client: Any, text: str, field: str) -> None:
    r, took = _post(client, text)
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["detail"].startswith(field), body["detail"]
    assert body["errors"][0]["field"] == field
    assert "hunter2" not in r.text and "evil.db" not in r.text
    assert took < 2.0, f"rejected after {took:.2f} s"  # counted, not expanded
    assert client.get("/api/jobs").json() == []  # nothing was stored


CONTROL_JOB = """
job: control-abuse
kind: control
model: {name: quarter_car, Ts: 0.01}
dataset: {simulate: quarter-car-slip}
options:
  scenario: quarter_car
  duration: 1.0
  controllers: [{label: NMPC, kind: nmpc}]
"""


@pytest.mark.parametrize("text, field, says", [
    (CONTROL_JOB.replace("scenario: quarter_car", "scenario: nope"), "options.scenario",
     "unknown scenario 'nope'; known: ["),
    (CONTROL_JOB.replace("{label: NMPC, kind: nmpc}", "{label: NMPC, kind: pid}"),
     "options.controllers[0].kind", ""),
    (CONTROL_JOB.replace("duration: 1.0", "duration: 1.0\n  bogus: 1"), "options.bogus",
     "Extra inputs"),
    (TUNING_JOB.replace("base: EKF", "base: NOPE"), "options.tune.base",
     "no estimators entry labelled 'NOPE'"),
    (BASE_JOB.replace("job: burst-abuse", "job: ws-abuse\nkind: window_sweep")
     + "options: {windows: [5], arrival_scales: [-1.0]}\n", "options.arrival_scales",
     "positive"),
    (BASE_JOB.replace("job: burst-abuse", "job: obs-abuse\nkind: observability")
     + "options: {rtol: 2.0}\n", "options.rtol", ""),
    (BASE_JOB + "options: {scenario: x}\n", "options.scenario", "Extra inputs"),
    (BASE_JOB.replace("job: burst-abuse", "job: kind-abuse\nkind: nope"), "kind",
     "unknown job kind 'nope'"),
])
def test_bad_options_of_each_kind_are_422_at_submit_naming_the_field(
        client: Any, text: str, field: str, says: str) -> None:
    r, _ = _post(client, text)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail.startswith(f"{field}: ") and says in detail, detail
    assert client.get("/api/jobs").json() == []


def test_numbers_with_an_exponent_are_stored_and_echoed_as_numbers(client: Any) -> None:
    r, _ = _post(client, BASE_JOB)  # R: [1.0e-05] written as 1e-05 below
    assert r.status_code == 201, r.text
    text = BASE_JOB.replace("R: [1.0e-05]", "R: [1e-05]").replace("Q: [1.0e-10,", "Q: [1E-10,")
    r, _ = _post(client, text.replace("burst-abuse", "exponent"))
    assert r.status_code == 201, r.text
    spec = client.get(f"/api/jobs/{r.json()['id']}/results").json()["spec"]
    cfg = spec["estimators"][0]["config"]
    assert cfg["R"] == [1e-05] and cfg["Q"][0] == 1e-10


# ---- YAML / JSON bombs and depth ----------------------------------------------------------
LAUGHS = """
options:
  a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
  b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]
  c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]
  d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]
  e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]
  f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]
  g: [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]
"""


def test_yaml_alias_bomb_is_refused_naming_the_line(client: Any) -> None:
    r, took = _post(client, BASE_JOB + LAUGHS)
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("job file: line "), r.json()["detail"]
    assert "aliases" in r.json()["detail"] and took < 1.0
    assert client.get("/api/jobs").json() == []


def test_a_few_aliases_as_in_the_repository_job_files_still_load() -> None:
    from estune import yamlio

    doc = yamlio.load("a: &x {N: 20, Q: [1e-5]}\nb: *x\n", "job file")
    assert doc["b"] == {"N": 20, "Q": [1e-05]}


@pytest.mark.parametrize("depth", [100, 5000])
def test_deeply_nested_yaml_is_422_not_recursion_error(client: Any, depth: int) -> None:
    nested = "options: {deep: " + "[" * depth + "]" * depth + "}\n"
    r, _ = _post(client, BASE_JOB + nested)
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("job file"), r.json()["detail"]


@pytest.mark.parametrize("depth", [100, 100_000])
def test_deeply_nested_json_body_is_422_not_a_500(client: Any, depth: int) -> None:
    spec = '{"job": "x", "options": {"deep": ' + "[" * depth + "]" * depth + "}}"
    r = client.post("/api/jobs", content='{"spec": ' + spec + "}",
                    headers={"content-type": "application/json"})
    # FastAPI's own parser gives up on JSON nested past the interpreter's recursion limit (its
    # 400 becomes our 422 naming the body); within it, the job reader refuses more than
    # yamlio.MAX_DEPTH levels
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert ("nested deeper" in detail) if depth < 1000 else detail.startswith("body: could not")


def test_yamlio_reads_exponents_as_floats_and_keeps_yaml_1_1_otherwise() -> None:
    from estune import yamlio

    doc = yamlio.load("a: [1e-05, 1E5, .5e3, -2e+3, 1.0e-6, 12, '1e5', 1e, 0x10]\n")
    assert doc["a"] == [1e-05, 1e5, 500.0, -2000.0, 1e-6, 12, "1e5", "1e", 16]
    with pytest.raises(yamlio.YamlError, match="over the limit"):
        yamlio.load("a: 1\n" * 100, max_bytes=100)
    with pytest.raises(yamlio.YamlError, match="mapping: nested deeper"):
        yamlio.load_json('{"a":' * 100_000 + "1" + "}" * 100_000, "mapping")


def test_upload_mapping_nested_100k_deep_is_422_naming_the_mapping(client: Any) -> None:
    deep = '{"a":' * 100_000 + "1" + "}" * 100_000
    r = client.post("/api/datasets", data={"name": "deep", "mapping": deep},
                    files={"file": ("x.csv", b"t,y\n0,1\n1,2\n", "text/csv")})
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("mapping: nested deeper"), r.json()["detail"]
    assert r.json()["errors"][0]["field"] == "mapping"


# ---- a full disk (simulated ENOSPC: a small tmpfs needs privileges) -----------------------
def _enospc_writer(n_failures: int) -> tuple[Any, list[int]]:
    """A trace writer that fails with ENOSPC ``n_failures`` times (after writing part of the
    file, as a filling disk does), then writes for real."""
    from estune.execution.manager import write_result_trace

    calls = [0]

    def write(store: Any, rel: str, res: Any) -> str:
        calls[0] += 1
        if calls[0] <= n_failures:
            def partial(tmp: Path) -> None:
                tmp.write_bytes(b"PAR1 partial")
                raise OSError(errno.ENOSPC, "No space left on device")

            return str(store.write_with(rel, partial))
        return write_result_trace(store, rel, res)

    return write, calls


def test_full_disk_keeps_the_unit_and_stores_it_when_space_returns(
        tmp_path: Path, store_url: Any, caplog: Any) -> None:
    """Issue 15 #5: _collect dropped the unit before store_result succeeded; its runs stayed
    running until a restart, and the manager logged a traceback per poll."""
    import logging

    from test_jobs_service import (
        JOB_YAML,
        N_RUNS,
        Inline,
        done_lines,
        manager,
        run_rows,
    )

    m = manager(tmp_path, Inline(), database_url=store_url)
    m.DISK_RETRY_S = 0.0
    m.write_trace, calls = _enospc_writer(n_failures=6)
    caplog.set_level(logging.INFO, logger="estune.jobs")
    job_id = m.submit(JOB_YAML)
    for _ in range(3):  # the disk is full: every attempt to store fails
        m.tick()
        assert m._units, ("the finished unit was dropped before its results were stored",
                          calls, [(r.status, r.error) for r in run_rows(m, job_id)])
        rows = run_rows(m, job_id)
        assert not [r for r in rows if r.status == "failed"], [r.error for r in rows]
    assert calls[0] >= 3
    for _ in range(60):  # space is back (the writer works after 6 failures)
        m.tick()
        from estune.store.tables import JOB_FINAL, Job

        with m.db.session() as s:
            status = s.get(Job, job_id).status
        if status in JOB_FINAL:
            break
    assert status == "succeeded"
    rows = run_rows(m, job_id)
    assert len(rows) == N_RUNS and all(r.status == "succeeded" and r.trace_path for r in rows)
    assert len(done_lines(m, job_id)) == N_RUNS  # each run stored once
    full = [r for r in caplog.records if "disk full" in r.getMessage()]
    back = [r for r in caplog.records if "disk space is back" in r.getMessage()]
    assert len(full) == 1 and len(back) == 1, [r.getMessage() for r in full]
    assert not [r for r in caplog.records if r.exc_info]  # no traceback per poll
    # no partial trace is left behind
    assert not [p for p in m.artifacts.root.rglob("*") if p.name.endswith(".tmp")]


def test_upload_and_saved_quick_run_on_a_full_disk_answer_507_json(
        client: Any, monkeypatch: Any) -> None:
    from estune.data.schema import Dataset
    from service_fixtures import EKF_BATTERY, battery_dataset

    battery_dataset(samples=200)

    def no_space(*_a: Any, **_k: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Dataset, "to_parquet", no_space)
    csv = "t,I,V\n0,1,3.7\n1,1,3.6\n2,1,3.5\n"
    mapping = '{"time": "t", "inputs": {"I": "I"}, "outputs": {"V": "V"}}'
    r = client.post("/api/datasets", files={"file": ("x.csv", csv)},
                    data={"name": "tiny", "mapping": mapping})
    assert r.status_code == 507, r.text
    assert r.headers["content-type"].startswith("application/json")
    assert r.json()["errors"][0]["field"] == "storage"
    assert client.get("/api/datasets/tiny").status_code == 404  # nothing stored

    from estune.store import traces

    monkeypatch.setattr(traces, "write_trace", no_space)
    body = {"model": "battery", "dataset": "battery-test", "config": EKF_BATTERY,
            "width": 60, "save": True}
    r = client.post("/api/runs", json=body)
    assert r.status_code == 507, r.text
    assert r.json()["detail"].startswith("storage: the server's disk is full")


@pytest.fixture
def small_tmpfs(tmp_path: Path) -> Any:
    """A 2 MiB tmpfs (root with mount rights only; else skipped): a disk that really fills."""
    import subprocess

    mnt = tmp_path / "small-disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)],
                       capture_output=True, text=True, check=False)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or r.returncode})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(disk: Path) -> Path:
    """Fill ``disk`` to the last few KiB; returns the filler to delete when space is 'freed'."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC
    finally:
        os.close(fd)
    return filler


def test_job_on_a_really_full_tmpfs_is_stored_once_space_is_freed(
        tmp_path: Path, small_tmpfs: Path) -> None:
    from test_jobs_service import JOB_YAML, N_RUNS, Inline, manager, run_rows

    m = manager(tmp_path, Inline())
    m.DISK_RETRY_S = 0.0
    # the artifacts (traces, results.json, report) live on the small disk; the database not
    art = m.artifacts.root
    if art.exists():
        art.rmdir()
    art.symlink_to(small_tmpfs, target_is_directory=True)
    filler = _fill(small_tmpfs)
    job_id = m.submit(JOB_YAML)
    for _ in range(3):
        m.tick()
    rows = run_rows(m, job_id)
    assert m._units and not [r for r in rows if r.status in ("failed", "succeeded")]
    filler.unlink()  # space is freed
    from estune.store.tables import Job

    for _ in range(40):
        m.tick()
        with m.db.session() as s:
            if s.get(Job, job_id).status == "succeeded":
                break
    rows = run_rows(m, job_id)
    assert len(rows) == N_RUNS and all(r.status == "succeeded" and r.trace_path for r in rows)
    assert m.artifacts.exists(f"jobs/{job_id}/results.json")


def test_upload_to_a_really_full_tmpfs_answers_507_json(tmp_path: Path,
                                                       small_tmpfs: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    settings = make_settings(tmp_path)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    (settings.data_dir / "uploads").symlink_to(small_tmpfs, target_is_directory=True)
    filler = _fill(small_tmpfs)
    rows = "".join(f"{i},1.0,{3.7 - i * 1e-6:.6f}\n" for i in range(20_000))
    csv = "t,I,V\n" + rows
    mapping = '{"time": "t", "inputs": {"I": "I"}, "outputs": {"V": "V"}}'
    with TestClient(create_app(settings)) as c:
        r = c.post("/api/datasets", files={"file": ("x.csv", csv)},
                   data={"name": "full", "mapping": mapping})
        assert r.status_code == 507, r.text
        assert r.json()["errors"][0]["field"] == "storage"
        filler.unlink()
        r = c.post("/api/datasets", files={"file": ("x.csv", csv)},
                   data={"name": "full", "mapping": mapping})
        assert r.status_code == 201, r.text


def test_bodies_over_the_caps_answer_413_as_json_naming_the_limit(tmp_path: Path) -> None:
    """Issue 15 #9: the body limiters answered 413 text/plain from below every handler."""
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    settings = make_settings(tmp_path, max_job_bytes=4096, max_upload_bytes=8192)
    with TestClient(create_app(settings)) as c:
        for url, kw in (("/api/jobs", {"json": {"yaml": "x" * 10_000}}),
                        ("/api/datasets", {"files": {"file": ("x.csv", b"t\n" * 2_000_000)},
                                           "data": {"name": "big"}}),
                        ("/api/nowhere", {"content": b"x" * 10_000})):
            r = c.post(url, **kw)
            assert r.status_code == 413, (url, r.text)
            assert r.headers["content-type"].startswith("application/json"), url
            err = r.json()["errors"][0]
            assert err["field"] == "body" and err["limit"] in (4096, 8192 + 1024 * 1024)
            assert r.json()["detail"].startswith("body: the request body is over")


def test_model_files_read_exponents_as_numbers() -> None:
    from estune.models.declarative import _load

    data, _lines = _load("params: {C_p: 1e3, R_s: 5e-2}\n")
    assert data["params"] == {"C_p": 1000.0, "R_s": 0.05}
