"""Wall time of a tuning study on the local process pool: the 200-trial battery EKF study of
``jobs/tune-battery.yaml`` (T9.2 setting, 5 realisations of 3241 samples) with one and with two
workers sharing one Optuna study (SQLite storage in a scratch folder), as the service and
``estune tune -j K`` run it: ``fan_out`` (study and trial slots), the parts on
``execution.local.LocalPool``, then the stored trials are counted. The comparison step of the
job (hand tunings on held-out data) is not timed."""

from __future__ import annotations

import os
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

TITLE = "Tuning: 200-trial battery EKF study, local pool with 1 and 2 workers"

JOB = "jobs/tune-battery.yaml"


def _study(workers: int, n_trials: int, folder: Path) -> dict[str, Any]:
    import optuna
    from estune.execution.local import LocalPool
    from estune.experiments.runner import load_job
    from estune.experiments.tuning_job import _run_part_task, fan_out
    from estune.tuning.study import open_storage

    root = Path(__file__).resolve().parents[1]
    job = load_job(root / JOB)
    options = dict(job.options)
    url = f"sqlite:///{folder / f'bench-{workers}.db'}"
    options["tune"] = {**options["tune"], "n_trials": n_trials, "storage": url}
    job = job.model_copy(update={"options": options})
    spec = job.model_dump(mode="json")
    pool = LocalPool(workers)
    try:
        t0 = time.perf_counter()
        parts = fan_out(job, {"workers": workers})
        futures = [pool.submit(f"part-{p['part']}", _run_part_task, (spec, p)) for p in parts]
        results = [f.result() for f in futures]
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    trials = optuna.load_study(study_name=job.job, storage=open_storage(url)).get_trials(
        deepcopy=False)
    done = [t for t in trials if t.state.is_finished()]
    values = [t.value for t in done if t.value is not None]
    durations = [t.duration.total_seconds() for t in done if t.duration is not None]
    return {"workers": workers, "wall_s": wall, "finished": len(done),
            "unique": len({t.number for t in done}),
            "states": dict(Counter(t.state.name for t in trials)),
            "per_worker": sorted(int(r["trials"]) for r in results),
            "best": min(values) if values else float("nan"),
            "trial_s": sum(durations) / max(len(durations), 1)}


def run(quick: bool = False) -> str:
    n = 20 if quick else 200
    rows = []
    with tempfile.TemporaryDirectory(prefix="estune-tune-bench-") as tmp:
        for workers in (1, 2):
            rows.append(_study(workers, n, Path(tmp)))
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    lines = [f"## {TITLE}", "",
             (f"`{JOB}` with `n_trials: {n}`: wall time from `fan_out` (creating the study and "
             "its trial slots) until every worker returned, workers started cold (each "
             "simulates the 5 realisations and loads the compiled filter from the disk "
             "cache). Trial time: the mean trial duration Optuna stored (sampling, "
             "5 batched EKF runs, scoring, storage round trips). Target (issue 8): under 2 "
             f"minutes on the local pool. Load average after the runs: {load}."), "",
             ("| workers | wall [s] | finished trials | unique numbers | trials per worker | "
             "mean trial [s] | best score | speed-up |"),
             "|---:|---:|---:|---:|---|---:|---:|---:|"]
    base = rows[0]["wall_s"]
    for r in rows:
        lines.append(f"| {r['workers']} | {r['wall_s']:.1f} | {r['finished']} | {r['unique']} "
                     f"| {', '.join(map(str, r['per_worker']))} | {r['trial_s']:.3f} | "
                     f"{r['best']:.4g} | {base / r['wall_s']:.2f}× |")
    lines += ["", ("Best score: geometric mean of the six ARMSE ratios to the thesis tuning "
              "(1 = the thesis EKF). Two workers sample with TPE's constant liar from a "
              "shared history, so their best differs from one worker's with the same seed."),
              "", ("Why two workers are not faster here: each trial's 5 realisations already "
                   "run as one CasADi map over 2 threads (estimators/kalman.py MC_THREADS), "
                   "so one worker keeps both cores of this machine busy during evaluation, "
                   "and Optuna's per-trial bookkeeping (TPE sampling over the history, "
                   "SQLite writes; the mean trial minus the EKF runs) is a large share of a "
                   "trial this cheap. The fan-out pays where workers have their own cores "
                   "(the Dask cluster on several machines) or trials are expensive (MHE, UKF:"
                   " see the tune-*-mhe/-ukf reports)."),
              "", "Command: `.venv/bin/python -m benchmarks.run --only tuning_bench`."]
    return "\n".join(lines)
