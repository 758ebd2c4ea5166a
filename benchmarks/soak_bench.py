"""Soak (issue 15): 20 clients of mixed traffic against a real ``estune serve`` on a free
loopback port for a bounded time (5 minutes; ``--quick``: 30 s), reporting the server's RSS
before and after, requests, errors and latency percentiles per kind.

Each client loops: quick runs (EKF on the battery model, R drawn per request, as a slider),
every 20th request a job submission (a short simulated EKF job), every 10th a read of its last
job and of the dataset list. RSS "before" is taken after a warm-up (first quick run compiled,
first job done) and a 30 s (``--quick``: 10 s) warm-up soak, so that growth measures the
soak, not the start-up or the first touch of the allocator arenas of 20 concurrent
requests. The job workers are separate
processes; their RSS is reported apart.

    python -m benchmarks.soak_bench [--quick] [--seconds N]
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from benchmarks.api_bench import _dataset, _free_port, _pct

TITLE = "Soak: 20 clients of quick runs and job submissions (server RSS, errors, latency)"
ROOT = Path(__file__).resolve().parents[1]
CLIENTS = 20
CONFIG = {"estimator": "ekf", "P0": [1e-4, 1e-2, 1e-4, 1e-4, 100.0], "Q": [1e-10] * 5,
          "R": [1e-6]}
JOB = """
job: soak-{i}
model: {{name: battery}}
dataset:
  simulate: battery-soc
  options: {{duration: 590.0}}
estimators:
  - estimator: ekf
    config: {{P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [{r:.3e}], jit: false}}
metrics: {{variables: [SOC]}}
"""


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def children_rss_mb(pid: int) -> float:
    """RSS of the server's child processes (the job pool)."""
    total = 0.0
    kids: set[str] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):  # children of every thread
        try:
            kids.update((task / "children").read_text().split())
        except OSError:
            continue
    for k in kids:
        total += rss_mb(int(k))
    return total


def _quick_body() -> dict[str, Any]:
    return {"model": "battery", "dataset": "bench-battery", "width": 1000,
            "config": {**CONFIG, "R": [10 ** random.uniform(-7, -5)]}}


def soak(base: str, clients: int, seconds: float) -> dict[str, Any]:
    import httpx

    lat: dict[str, list[float]] = {"quick run": [], "job submit": [], "read": []}
    errors: dict[str, int] = {k: 0 for k in lat}
    err_samples: list[str] = []
    jobs: list[str] = []
    lock = threading.Lock()
    stop = time.monotonic() + seconds
    counter = [0]

    def client(ix: int) -> None:
        last_job: str | None = None
        n = 0
        with httpx.Client(base_url=base, timeout=60) as c:
            while time.monotonic() < stop:
                n += 1
                if n % 20 == 0:
                    kind = "job submit"
                    with lock:
                        counter[0] += 1
                        i = counter[0]
                    req = ("POST", "/api/jobs", {"yaml": JOB.format(
                        i=i, r=10 ** random.uniform(-7, -5))})
                    want = 201
                elif n % 10 == 5:
                    kind = "read"
                    path = f"/api/jobs/{last_job}" if last_job else "/api/datasets"
                    req = ("GET", path if n % 20 == 5 else "/api/datasets", None)
                    want = 200
                else:
                    kind = "quick run"
                    req = ("POST", "/api/runs", _quick_body())
                    want = 200
                t0 = time.perf_counter()
                try:
                    r = c.request(req[0], req[1], json=req[2])
                    ok = r.status_code == want
                    why = f"{req[0]} {req[1]}: {r.status_code} {r.text[:200]}"
                except httpx.HTTPError as exc:
                    ok, why = False, f"{req[0]} {req[1]}: {type(exc).__name__} {exc}"
                dt = time.perf_counter() - t0
                with lock:
                    if ok:
                        lat[kind].append(dt)
                        if kind == "job submit":
                            last_job = r.json()["id"]
                            jobs.append(last_job)
                    else:
                        errors[kind] += 1
                        if len(err_samples) < 5:
                            err_samples.append(why)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"lat": lat, "errors": errors, "err_samples": err_samples, "jobs": jobs}


def _wait_jobs(c: Any, ids: list[str], limit_s: float) -> dict[str, int]:
    deadline = time.monotonic() + limit_s
    status: dict[str, str] = {}
    while time.monotonic() < deadline:
        for j in ids:
            if status.get(j) in ("succeeded", "failed", "cancelled"):
                continue
            status[j] = c.get(f"/api/jobs/{j}").json()["status"]
        if all(s in ("succeeded", "failed", "cancelled") for s in status.values()):
            break
        time.sleep(1.0)
    out: dict[str, int] = {}
    for s in status.values():
        out[s] = out.get(s, 0) + 1
    return out


def run(quick: bool = False, seconds: float | None = None) -> str:
    import httpx

    seconds = seconds if seconds is not None else (30.0 if quick else 300.0)
    data = Path(tempfile.mkdtemp(prefix="estune-bench-soak-"))
    _dataset(data)
    port = _free_port()
    env = {**os.environ, "ESTUNE_DATA_DIR": str(data), "ESTUNE_REPO_ROOT": str(ROOT)}
    env.pop("ESTUNE_API_TOKEN", None)
    exe = Path(sys.executable).with_name("estune")
    proc = subprocess.Popen([str(exe), "serve", "--port", str(port), "--log-level", "warning"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        with httpx.Client(base_url=base, timeout=120) as c:
            while True:
                try:
                    if c.get("/api/health").status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.05)
            # warm-up: the filter compiled, one job through the pool
            for _ in range(3):
                c.post("/api/runs", json=_quick_body()).raise_for_status()
                time.sleep(2.0)  # the first variant compiles in the background
            r = c.post("/api/jobs", json={"yaml": JOB.format(i=0, r=1e-6)})
            r.raise_for_status()
            _wait_jobs(c, [r.json()["id"]], 120)
            c.post("/api/runs", json=_quick_body()).raise_for_status()
            # and a short soak: thread pool, allocator arenas and caches at their working size
            warm = soak(base, CLIENTS, 10.0 if quick else 30.0)
            _wait_jobs(c, warm["jobs"], 300)
            rss0, kids0 = rss_mb(proc.pid), children_rss_mb(proc.pid)
            trend: list[float] = []
            sampling = threading.Event()

            def sample() -> None:
                while not sampling.wait(seconds / 4):
                    trend.append(rss_mb(proc.pid))

            sampler = threading.Thread(target=sample, daemon=True)
            sampler.start()
            t0 = time.perf_counter()
            res = soak(base, CLIENTS, seconds)
            wall = time.perf_counter() - t0
            sampling.set()
            rss1, kids1 = rss_mb(proc.pid), children_rss_mb(proc.pid)
            outcome = _wait_jobs(c, res["jobs"], 300)
            rss2 = rss_mb(proc.pid)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    ms = 1000.0
    lat, errors = res["lat"], res["errors"]
    every = [x for v in lat.values() for x in v]
    total = len(every) + sum(errors.values())
    growth = (rss1 - rss0) / rss0 * 100 if rss0 else float("nan")
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    lines = [
        f"## {TITLE}", "",
        (f"`estune serve` on 127.0.0.1 (local pool), {CLIENTS} clients for {seconds:.0f} s "
         f"(wall {wall:.0f} s): quick runs (EKF, battery, 3 000 samples, R per request), every "
         "20th request a job (simulated 60-sample EKF job), every 10th a read. "
         f"Load average after: {load}."), "",
        "| measure | value |", "|---|---|",
        f"| requests / errors | {total} / {sum(errors.values())} |",
        f"| throughput | {len(every) / seconds:.1f} requests/s |",
        (f"| server RSS before / after soak / after jobs drained | {rss0:.0f} / {rss1:.0f} / "
         f"{rss2:.0f} MB (soak growth {growth:+.1f} %) |"),
        ("| server RSS at each quarter of the soak | "
         + " / ".join(f"{x:.0f}" for x in trend) + " MB |"),
        f"| job workers' RSS before / after | {kids0:.0f} / {kids1:.0f} MB |",
        (f"| jobs submitted / outcome | {len(res['jobs'])} / "
         + ", ".join(f"{k} {v}" for k, v in sorted(outcome.items())) + " |"),
    ]
    for kind, xs in lat.items():
        if xs:
            lines.append(f"| {kind}: n / errors / p50 / p95 / max | {len(xs)} / {errors[kind]} / "
                         f"{_pct(xs, .5) * ms:.0f} / {_pct(xs, .95) * ms:.0f} / "
                         f"{max(xs) * ms:.0f} ms |")
    if every:
        lines.append(f"| all: p50 / p95 | {_pct(every, .5) * ms:.0f} / "
                     f"{_pct(every, .95) * ms:.0f} ms |")
    if res["err_samples"]:
        lines += ["", "First errors:", ""] + [f"- `{e}`" for e in res["err_samples"]]
    lines += ["", ("Targets (issue 15): RSS growth < 10 %; 0 errors; p95 ≤ 1 s on this 2-core "
                   "machine; every accepted job finished.")]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    secs = None
    if "--seconds" in sys.argv:
        secs = float(sys.argv[sys.argv.index("--seconds") + 1])
    print(run(quick="--quick" in sys.argv, seconds=secs))
