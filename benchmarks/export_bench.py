"""Exported C (``estune export``) against the Python estimators it reproduces: step time,
code size and stack use of the EKF, NNMHE and MHE (solver gn) exports on the bundled battery
dataset, and the largest deviation of the C estimates from Python's."""

from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

TITLE = "Exported C99 (EKF, NNMHE, MHE gn) vs the Python estimators (battery)"

DATASET = "battery-soc-sim"
X0 = [0.0, 0.9, 0.05, 0.05, 500.0]
EKF = {"estimator": "ekf", "x0": X0, "P0": [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e+6],
       "Q": [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2], "R": [1.0e-6]}
MHE = {"estimator": "mhe", "N": 20, "rho": [1.0e-8, 10.0, 1.0e-8, 1.0e-8, 1.0e-8],
       "solver": "gn", "x0": X0}


def _train_network(folder: Path, quick: bool) -> None:
    """An NNMHE network of the thesis's size (N = 20, 10 neurons) trained on the dataset's
    truth; its accuracy does not matter here, only its size."""
    from estune.data.registry import load_dataset
    from estune.estimators import nnmhe
    from estune.models import get_model

    ds = load_dataset(DATASET)
    model = get_model("battery", ds.meta["model_params"]["battery"], Ts=ds.dt)
    cfg = nnmhe.TrainConfig(N=20, hidden=10, max_epochs=20 if quick else 200, patience=50)
    net, _ = nnmhe.train(model, ds.U, ds.Z, np.asarray(ds.X, float), np.asarray(ds.X[0]), cfg)
    net.save(folder, extra={"dataset": DATASET})


def _python_per_sample(src: Path, repeats: int) -> tuple[float, float, Any]:
    """Median wall time per sample of the Python estimator (setup excluded) and CPU time per
    sample (process time of the whole call, so with its setup: a cache hit after the warm-up
    run), and its trace."""
    from estune import estimators
    from estune.export import resolve
    from estune.export.c_export import prepare

    p = prepare(resolve(str(src)))
    trace = estimators.run(p.model, p.dataset, p.config)
    wall, cpu = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        trace = estimators.run(p.model, p.dataset, p.config)
        cpu.append((time.process_time() - c0) / trace.T)
        wall.append(trace.time_per_sample_s)
    return float(np.median(wall)), float(np.median(cpu)), trace


def _c_estimates(out: Path) -> np.ndarray:
    proc = subprocess.run(["./example", "data.csv"], cwd=out, check=True, capture_output=True,
                          text=True)
    rows = proc.stdout.strip().splitlines()[1:]
    return np.array([[float(v) for v in r.split(",")] for r in rows])[:, 1:-1]


def run(quick: bool = False) -> str:
    from estune.estimators.compiled import compiler
    from estune.export import c_export, mhe_export, nnmhe_export, resolve
    from estune.export.build import measure_build
    from estune.export.targets import export

    cc = compiler()
    if cc is None:
        return f"## {TITLE}\n\nNot measured: no C compiler on this machine."
    names = {"ekf": (c_export.PREFIX, c_export.GEN), "mhe": (mhe_export.PREFIX, mhe_export.GEN),
             "nnmhe": (nnmhe_export.PREFIX, nnmhe_export.GEN)}

    rows = []
    with tempfile.TemporaryDirectory(prefix="estune-export-bench-") as tmp:
        d = Path(tmp)
        _train_network(d / "nnmhe-model", quick)
        cases = [("EKF", EKF, 1_000_000), ("NNMHE (N = 20, 10 neurons)",
                                           {"estimator": "nnmhe",
                                            "model_dir": str(d / "nnmhe-model"), "x0": X0},
                                           1_000_000),
                 ("MHE gn (N = 20, at most 6 GN iterations)", MHE, 20_000)]
        for i, (label, config, steps) in enumerate(cases):
            src = d / f"tuning-{i}.json"
            src.write_text(json.dumps({"model": {"name": "battery"}, "dataset": DATASET,
                                       "config": config}))
            out = d / f"export-{i}"
            t0 = time.perf_counter()
            manifest = export(resolve(str(src)), out, target="c", measure=False)
            gen_s = time.perf_counter() - t0
            prefix, gen = names[manifest["estimator"]]
            m = measure_build(out, cc, steps // (20 if quick else 1), prefix, gen)
            subprocess.run(["make", "-s", "example"], cwd=out, check=True, capture_output=True)
            py_s, py_cpu, trace = _python_per_sample(src, 1 if quick else 3)
            C = _c_estimates(out)
            scale = np.maximum(np.abs(trace.x_hat).max(axis=0), 1e-300)
            dev = float((np.abs(C - trace.x_hat) / scale).max())
            rows.append(f"| {label} | {m['step_ns'] / 1e3:.3f} | {m['step_cpu_ns'] / 1e3:.3f} | "
                        f"{py_s * 1e6:.2f} | {py_cpu * 1e6:.2f} | "
                        f"{py_cpu * 1e9 / m['step_cpu_ns']:.1f}× | {m['text_bytes']} | "
                        f"{m['stack_bytes']} | {m['state_bytes']} | {dev:.1e} | "
                        f"{gen_s:.1f} |")
    return "\n".join([
        f"## {TITLE}", "",
        ("`estune export TUNING --target c` on the bundled `battery-soc-sim` dataset (3241 "
        "samples), built with `gcc -std=c99 -O2 -Wall -Werror`. C step: `./example data.csv "
        "--bench N` (wall and process CPU time per `step`, cycling over the data, one "
        "core). Python: `estimators.run` on the same data after a warm-up run, median of 3 "
        "runs per sample, wall with setup excluded, CPU = process time of all threads for "
        "the whole call, setup (a cache hit) included; EKF and MHE gn: one compiled CasADi `mapaccum` call for the whole record; "
        "NNMHE: torch forward passes in blocks of N+1 samples, so its per-sample time is a "
        "batched one the C step, one sample at a time, does not get). .text: `size` of the "
        "wrapper and the generated file; stack: `-fstack-usage` of the step plus every "
        "function it may call (for MHE an upper bound: the sum of all generated functions' "
        "frames); state: `sizeof` of the caller-owned state struct. Max rel. dev.: max over "
        "states of max_k |C − Python| / max_k |Python|. Export: seconds to generate the "
        "files (CasADi code generation)."), "",
        ("| export | C wall [µs/step] | C CPU [µs/step] | Python wall [µs/sample] | "
         "Python CPU [µs/sample] | Python / C (CPU) | .text [B] | stack [B] | "
        "state [B] | max rel. dev. | export [s] |"),
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *rows, "",
        "Command: `.venv/bin/python -m benchmarks.run --only export_bench`."])
