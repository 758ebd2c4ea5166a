"""Cold paths: the first quick run on a fresh server (issue 17 #4).

A real ``estune serve`` on a free loopback port with an empty compile cache
(``ESTUNE_CACHE_DIR`` a new folder) and a new data folder: the first ``POST /api/runs`` of
each filter must be answered by CasADi's VM while gcc builds the library on the background
worker (``compiled.background`` in ``api/quickrun.py``); later requests pick the library up.
Measured per request: client wall time, the handler's ``elapsed_s``, the server process's CPU
time (/proc), and then the request after which the library was in use (its latency drops).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from .api_bench import CONFIG, ROOT, _cpu_seconds, _dataset, _free_port

TITLE = "Cold paths: first quick run on a fresh server, empty compile cache"
TARGET_S = 0.3
#: seconds from the first answered /api/health to the first quick run (the page loading)
PAGE_S = 2.0


def _body(estimator: str, r: float) -> dict[str, Any]:
    cfg = {**CONFIG, "estimator": estimator, "R": [r]}
    return {"model": "battery", "dataset": "bench-battery", "width": 1000, "config": cfg}


def measure(quick: bool = False) -> dict[str, Any]:
    import httpx

    data = Path(tempfile.mkdtemp(prefix="estune-bench-cold-"))
    cache = Path(tempfile.mkdtemp(prefix="estune-bench-cold-cache-"))
    _dataset(data)
    port = _free_port()
    env = {**os.environ, "ESTUNE_DATA_DIR": str(data), "ESTUNE_REPO_ROOT": str(ROOT),
           "ESTUNE_CACHE_DIR": str(cache)}
    env.pop("ESTUNE_API_TOKEN", None)
    exe = Path(sys.executable).with_name("estune")
    proc = subprocess.Popen([str(exe), "serve", "--port", str(port), "--log-level", "warning"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=120) as c:
            while True:
                try:
                    if c.get("/api/health").status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.02)
            t_health = time.perf_counter()
            # the dashboard loads (estimators, datasets, models) before the first slider run
            for path in ("/api/estimators", "/api/datasets", "/api/models"):
                c.get(path)
            time.sleep(max(0.0, PAGE_S - (time.perf_counter() - t_health)))
            for est in ("ekf", "ukf"):
                lat = []
                done = 0
                for i in range(40 if not quick else 15):
                    cpu0 = _cpu_seconds(proc.pid)
                    t0 = time.perf_counter()
                    r = c.post("/api/runs", json=_body(est, 1e-6 * (1 + 0.01 * i)))
                    r.raise_for_status()
                    wall = time.perf_counter() - t0
                    lat.append((wall, r.json()["elapsed_s"], _cpu_seconds(proc.pid) - cpu0))
                    time.sleep(0.25)  # a slider moved now and then, while gcc works
                    if len(list((cache / "casadi").glob(f"estune_{est}_*.so"))) and i >= 4:
                        done += 1  # the library is there: a few more to pick it up
                        if done > 3:
                            break
                rows.append({"estimator": est, "lat": lat})
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    return {"rows": rows, "load": os.getloadavg()}


def render(res: dict[str, Any]) -> str:
    lines = [f"## {TITLE}", "",
             ("`estune serve` with an empty `ESTUNE_CACHE_DIR` and a fresh data folder (dataset: "
              "simulated battery cell, 3000 samples, as in the service benchmark); the first "
              "`POST /api/runs` per filter (2 s after the first `/api/health`, the dashboard's "
              "page load between, as when a user opens the Tune page) is answered by CasADi's "
              "VM while gcc compiles on the background worker, then requests every 0.25 s "
              "until the compiled library is on disk and three more requests. Target (issue "
              f"17): first quick run ≤ {1e3 * TARGET_S:.0f} ms (server CPU is the column to "
              "read on this shared machine; wall time grows with the load). Load average "
              "after the run: " + ", ".join(f"{v:.1f}" for v in res["load"]) + "."),
             "", ("| filter | first run: wall [ms] | handler [ms] | server CPU [ms] | second "
                  "run wall [ms] | requests | last 3 (compiled): wall [ms] | handler [ms] |"),
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in res["rows"]:
        lat = r["lat"]
        lines.append(f"| {r['estimator']} | {1e3 * lat[0][0]:.0f} | {1e3 * lat[0][1]:.0f} | "
                     f"{1e3 * lat[0][2]:.0f} | {1e3 * lat[1][0]:.0f} | {len(lat)} | "
                     f"{1e3 * statistics.median(x[0] for x in lat[-3:]):.0f} | "
                     f"{1e3 * statistics.median(x[1] for x in lat[-3:]):.0f} |")
    lines += ["", "Command: `.venv/bin/python -m benchmarks.run --only cold_bench`.", ""]
    return "\n".join(lines)


def run(quick: bool = False) -> str:
    return render(measure(quick))
