"""NNMHE inference against its MHE teacher, per sample, side by side on the same record and
window: the simulated T9.2 battery record (always) and the 32 667-sample NASA RW26 extract of
jobs/battery-nnmhe-rw.yaml (when the shared datasets folder has RW26.mat).

The networks are trained here with the settings of jobs/battery-nnmhe-rw.yaml (10 neurons,
increment target, skip path, perturbed priors) but fewer epochs, so the accuracy columns say
at what accuracy the speed was measured; the job's report has the full training."""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

TITLE = "NNMHE inference vs its MHE teacher (battery, N = 20; simulated and NASA RW26)"

N = 20
RHO_SIM = [1e-8, 1e4, 1e-8, 1e-8, 1e-8]  # jobs/battery-nnmhe.yaml (strong SOC prior)
MHE_RW: dict[str, Any] = {"P": [1e4, 1e2, 1e3, 1e3, 1e-6], "Q": [1e5], "arrival": "ekf",
                          "arrival_Q": [1e-8, 1e-10, 1e-9, 1e-9, 1e-2]}
TRAIN = {"target": "increment", "skip": True, "prior_noise": 0.1, "lr": 3e-3}


def _timed(fn: Any, n: int, repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds per sample over ``repeats`` calls of ``fn``."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls) / n, statistics.median(cpus) / n


def _case(name: str, model: Any, ds: Any, x0: np.ndarray, mcfg: dict[str, Any],
          epochs: int, repeats: int) -> list[str]:
    from estune.estimators import mhe, nnmhe

    cfg = mhe.Config.model_validate({"estimator": "mhe", "N": N, "solver": "gn", **mcfg})
    mhe.run(model, ds, cfg, x0=x0)  # compile / load the cached step
    trs = []
    mhe_wall, mhe_cpu = _timed(lambda: trs.append(mhe.run(model, ds, cfg, x0=x0)), ds.T,
                               repeats)
    tr = trs[-1]
    tcfg = nnmhe.TrainConfig(N=N, hidden=10, max_epochs=epochs, patience=50, **TRAIN)
    net, rep = nnmhe.train(model, ds.U, ds.Z, tr.x_hat, x0, tcfg)
    n_tr = rep["n_train"]
    Iv = nnmhe.information_vectors(model, ds.U, ds.Z,
                                   nnmhe.priors_from_estimates(model, tr.x_hat, ds.U, N), N, x0)
    net.forward(Iv[:10])
    b_wall, b_cpu = _timed(lambda: net.forward(Iv), len(Iv), repeats)
    one = Iv[:300]
    s_wall, s_cpu = _timed(lambda: [net.forward(one[i:i + 1]) for i in range(len(one))],
                           len(one), repeats)
    closed: list[np.ndarray] = []
    c_wall, c_cpu = _timed(lambda: closed.append(nnmhe.infer(net, model, ds.U, ds.Z, x0,
                                                             clip=True)), ds.T, repeats)
    ref = tr.x_hat[n_tr:, 1]
    err = closed[-1][n_tr:, 1] - ref
    r2_cl = 1 - float(np.sum(err**2) / np.sum((ref - ref.mean()) ** 2))
    r2_tf = rep["val"]["r2"]["SOC"]
    acc = f"R² val {r2_tf:.4f} (teacher-forced)"
    rows = [
        (f"MHE gn (teacher), {tr.failed_samples} flagged", mhe_wall, mhe_cpu, "reference"),
        ("NNMHE batched (one pass, MHE priors)", b_wall, b_cpu, acc),
        ("NNMHE closed loop (`infer`, blocks of N+1)", c_wall, c_cpu,
         f"R² val {r2_cl:.4f} (own priors)"),
        ("NNMHE one vector per call", s_wall, s_cpu, acc),
    ]
    lines = [(f"**{name}** ({ds.T} samples, first {n_tr} train; 10 neurons, "
             f"{rep['epochs']} epochs):"), "",
             "| estimator | wall µs/sample | CPU µs/sample | vs MHE (CPU) | SOC vs MHE |",
             "|---|---:|---:|---:|---|"]
    for label, w, c, note in rows:
        lines.append(f"| {label} | {w * 1e6:.2f} | {c * 1e6:.2f} | "
                     f"{mhe_cpu / c:.1f}× | {note} |")
    return lines + [""]


def _rw_dataset(quick: bool) -> Any:
    """The RW26 extract of the job, read through the nasa-rw importer (no registry write)."""
    from estune.data.importer import read_file
    from estune.experiments.nnmhe_job import shared_datasets_dir

    path = Path(shared_datasets_dir()) / "nasa_randomized_battery_rw26" / "RW26.mat"
    if not path.is_file():
        return None
    sel = {"samples": 3000, "dt": 10.0} if quick else {"preset": "nnmhe-32667"}
    return read_file(path, "rw26-nn", "nasa-rw", sel)


def run(quick: bool = False) -> str:
    import torch
    from estune.data.simulate import simulate
    from estune.experiments.runner import build_model
    from estune.experiments.spec import ModelSpec
    from estune.models import get_model

    torch.set_num_threads(1)
    repeats = 3 if quick else 5
    epochs = 30 if quick else 300
    T = 300 if quick else 3000
    sim = simulate("battery-soc", seed=0, noise=0.0003, duration=10.0 * (T - 1))
    x0 = np.array([0.0, 0.9, 0.05, 0.05, 500.0])
    lines = [f"## {TITLE}", "",
             ("Same record, window (N = 20) and process for the MHE (compiled Gauss–Newton, "
             "one call for the run) and the 10-neuron NNMHE trained on its estimates "
             f"(settings of jobs/battery-nnmhe-rw.yaml, {epochs} epochs at most); torch with "
             "1 thread. Median over "
             f"{repeats} runs of the whole-record time per sample. Batched = one forward pass "
             "over all information vectors with the MHE's priors (the issue's ≤ 10 µs target); "
             "closed loop = the estimator as deployed offline (its own priors, model steps "
             "included); one vector per call = a sample-by-sample online loop in Python, "
             "dominated by torch's per-call overhead. Thesis (MATLAB): NNMHE 4.3e-3 s/sample, "
             "MHE about 10× slower."), ""]
    lines += _case("Simulated T9.2 record (ρ_SOC = 1e4)", get_model("battery"), sim, x0,
                   {"rho": RHO_SIM}, epochs, repeats)
    rw = _rw_dataset(quick)
    if rw is None:
        lines += [("NASA RW26: skipped, RW26.mat not in the shared datasets folder "
                  f"({os.environ.get('ESTUNE_SHARED_DATASETS', '../shared/datasets')})."), ""]
    else:
        model = build_model(ModelSpec(name="battery", Ts=10.0), rw)
        lines += _case("NASA RW26 extract (jobs/battery-nnmhe-rw.yaml teacher)", model, rw,
                       np.array([0.0, 1.0, 0.05, 0.05, 500.0]), MHE_RW, epochs, repeats)
    return "\n".join(lines)
