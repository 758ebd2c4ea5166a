"""Service benchmark: a real ``estune serve`` on a free loopback port.

* cold start: process start to the first answered ``/api/health``;
* quick run latency: ``POST /api/runs`` (EKF, battery model, 3 000 samples, traces
  downsampled to 1 000 points), sequential requests on one keep-alive connection, R changed on
  every request as a slider would;
* bounded load test: 20 concurrent clients for 30 s doing the same, errors counted.
"""

from __future__ import annotations

import os
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

TITLE = "Service: quick-run latency and a 20-client load test over HTTP (loopback)"
ROOT = Path(__file__).resolve().parents[1]
SAMPLES = 3000
CONFIG = {"estimator": "ekf", "P0": [1e-4, 1e-2, 1e-4, 1e-4, 100.0], "Q": [1e-10] * 5,
          "R": [1e-6]}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc), steadier than wall time on a
    loaded machine."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


def _dataset(data: Path) -> None:
    os.environ["ESTUNE_DATA_DIR"] = str(data)
    from estune.data.registry import save_dataset
    from estune.data.simulate import simulate

    ds = simulate("battery-soc", seed=1, duration=(SAMPLES - 1) * 10.0)
    ds.name = "bench-battery"
    save_dataset(ds, overwrite=True)


def _body() -> dict[str, Any]:
    r = 10 ** random.uniform(-7, -5)
    return {"model": "battery", "dataset": "bench-battery", "width": 1000,
            "config": {**CONFIG, "R": [r]}}


def _load(base: str, clients: int, seconds: float) -> tuple[list[float], int, int]:
    import httpx

    lat: list[float] = []
    errors = [0]
    lock = threading.Lock()
    stop = time.monotonic() + seconds

    def client() -> None:
        with httpx.Client(base_url=base, timeout=30) as c:
            while time.monotonic() < stop:
                t0 = time.perf_counter()
                try:
                    ok = c.post("/api/runs", json=_body()).status_code == 200
                except httpx.HTTPError:
                    ok = False
                dt = time.perf_counter() - t0
                with lock:
                    if ok:
                        lat.append(dt)
                    else:
                        errors[0] += 1

    threads = [threading.Thread(target=client) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return lat, errors[0], len(lat) + errors[0]


def run(quick: bool = False) -> str:
    import httpx

    data = Path(tempfile.mkdtemp(prefix="estune-bench-api-"))
    _dataset(data)
    port = _free_port()
    env = {**os.environ, "ESTUNE_DATA_DIR": str(data), "ESTUNE_REPO_ROOT": str(ROOT)}
    env.pop("ESTUNE_API_TOKEN", None)
    exe = Path(sys.executable).with_name("estune")
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(exe), "serve", "--port", str(port), "--log-level", "warning"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        with httpx.Client(base_url=base, timeout=60) as c:
            while True:
                try:
                    if c.get("/api/health").status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.02)
            cold = time.perf_counter() - t0
            cold_cpu = _cpu_seconds(proc.pid)
            t1 = time.perf_counter()
            first = c.post("/api/runs", json=_body())
            first.raise_for_status()
            first_s = time.perf_counter() - t1
            size = len(first.content)
            n = 30 if quick else 200
            seq = []
            server = []
            for _ in range(n):
                t = time.perf_counter()
                r = c.post("/api/runs", json=_body())
                seq.append(time.perf_counter() - t)
                server.append(r.json()["elapsed_s"])
        clients, seconds = (20, 5.0) if quick else (20, 30.0)
        lat, errors, total = _load(base, clients, seconds)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    ms = 1000.0
    lines = [
        f"## {TITLE}", "",
        (f"`estune serve` (uvicorn, one process, local executor idle) on 127.0.0.1; dataset: "
        f"simulated battery cell, {SAMPLES} samples; EKF (compiled, JIT) with R drawn per "
        "request; traces downsampled (min/max envelope) to 1 000 points; response "
        f"{size / 1024:.0f} KiB of JSON. Load average after the run: {load}."), "",
        "| measure | value |", "|---|---|",
        (f"| cold start (process start → first `/api/health`): wall / CPU | {cold:.2f} s / "
        f"{cold_cpu:.2f} s |"),
        f"| first quick run (builds and compiles the filter) | {first_s:.2f} s |",
        (f"| quick run, sequential, n = {n}: p50 / p95 / max | {_pct(seq, .5) * ms:.0f} / "
        f"{_pct(seq, .95) * ms:.0f} / {max(seq) * ms:.0f} ms |"),
        (f"| of which in the handler (run + metrics + downsampling), p50 / p95 | "
        f"{_pct(server, .5) * ms:.0f} / {_pct(server, .95) * ms:.0f} ms |"),
        f"| load: {clients} clients × {seconds:.0f} s: requests / errors | {total} / {errors} |",
        f"| load: throughput | {len(lat) / seconds:.1f} requests/s |",
        f"| load: latency p50 / p95 / max | {_pct(lat, .5) * ms:.0f} / "
        f"{_pct(lat, .95) * ms:.0f} / {max(lat) * ms:.0f} ms |" if lat else "| load | no "
        "successful request |",
        "", ("Targets (issue 5): quick run p95 ≤ 150 ms; 20 clients for 30 s with no errors and "
        "p95 ≤ 1 s; cold start ≤ 3 s."),
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
