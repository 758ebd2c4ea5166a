"""Fault test with real processes: the server is killed (SIGKILL) in the middle of a job and
started again on the same data directory; the job completes and every run is stored exactly
once."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from test_jobs_service import JOB_YAML

FAULT_JOB = (JOB_YAML.replace("noise: [0.0003, 0.001]", "noise: [0.0003, 0.001, 0.003, 0.01]")
             .replace("realisations: 2", "realisations: 1")
             .replace("duration: 1990.0", "duration: 29990.0"))
N_RUNS = 8  # 4 noise levels x 2 estimators, one unit of work per noise level


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start(data: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "ESTUNE_DATA_DIR": str(data), "ESTUNE_WORKERS": "1"}
    env.pop("ESTUNE_API_TOKEN", None)
    env.pop("ESTUNE_DASK_ADDRESS", None)
    exe = Path(sys.executable).with_name("estune")
    return subprocess.Popen([str(exe), "serve", "--port", str(port), "--log-level", "warning"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _wait_up(c: Any, proc: subprocess.Popen[bytes]) -> None:
    import httpx

    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, "server exited"
        try:
            if c.get("/api/health").status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise AssertionError("server did not start")


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    # the server and the pool's worker processes die together, as in a power cut
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.mark.slow
def test_server_killed_mid_job_restarts_and_stores_every_run_once(tmp_path: Path) -> None:
    import httpx

    data = tmp_path / "data"
    port = _free_port()
    proc = _start(data, port)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
            _wait_up(c, proc)
            job = c.post("/api/jobs", json={"yaml": FAULT_JOB}).json()
            job_id = job["id"]
            deadline = time.monotonic() + 300
            done = 0
            while time.monotonic() < deadline:
                done = c.get(f"/api/jobs/{job_id}").json()["progress"]["succeeded"]
                if done >= 2:
                    break
                time.sleep(0.05)
            _kill_group(proc)
        assert 2 <= done < N_RUNS, f"the kill did not land mid-job ({done} runs done)"
        proc = _start(data, port)
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
            _wait_up(c, proc)
            deadline = time.monotonic() + 600
            while time.monotonic() < deadline:
                job = c.get(f"/api/jobs/{job_id}").json()
                if job["status"] in ("succeeded", "failed", "cancelled"):
                    break
                time.sleep(0.2)
            assert job["status"] == "succeeded", job
            runs = c.get(f"/api/jobs/{job_id}/runs").json()
            logs = [x["message"] for x in c.get(f"/api/jobs/{job_id}/logs").json()]
    finally:
        if proc.poll() is None:
            _kill_group(proc)
    assert len(runs) == N_RUNS and {r["status"] for r in runs} == {"succeeded"}
    stored = [m for m in logs if m.startswith("run ") and m.endswith("succeeded")]
    assert len(stored) == N_RUNS and len(set(stored)) == N_RUNS  # each result written once
    assert any(m.startswith("server restarted") for m in logs)


def test_estune_submit_prints_the_job_id_and_follows_it(tmp_path: Path) -> None:
    import httpx
    from test_jobs_service import JOB_YAML as SMALL

    data = tmp_path / "data"
    port = _free_port()
    job_file = tmp_path / "job.yaml"
    job_file.write_text(SMALL)
    proc = _start(data, port)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30) as c:
            _wait_up(c, proc)
        exe = Path(sys.executable).with_name("estune")
        env = {k: v for k, v in os.environ.items() if k != "ESTUNE_API_TOKEN"}
        r = subprocess.run([str(exe), "submit", str(job_file), "--server",
                            f"http://127.0.0.1:{port}"], capture_output=True, text=True,
                           timeout=600, env=env, check=False)
        assert r.returncode == 0, r.stdout + r.stderr
        lines = r.stdout.splitlines()
        assert len(lines[0]) == 32 and all(ch in "0123456789abcdef" for ch in lines[0])
        assert lines[-1].startswith("succeeded: 8/8 done")
        bad = job_file.with_name("bad.yaml")
        bad.write_text(SMALL.replace("R: [1.0e-6]", "R: [-1.0]", 1))
        r = subprocess.run([str(exe), "submit", str(bad), "--server",
                            f"http://127.0.0.1:{port}"], capture_output=True, text=True,
                           timeout=120, env=env, check=False)
        assert r.returncode == 1 and r.stderr.startswith("error: estimators[0].config.R")
        assert "Traceback" not in r.stderr
    finally:
        _kill_group(proc)
