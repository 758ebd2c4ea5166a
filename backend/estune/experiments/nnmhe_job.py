"""Job kind ``nnmhe``: train NNMHE networks on MHE estimates and sweep the hidden-layer width
(thesis Table 9.4: time per sample, RMSE and R² of the monitored state against the MHE).

Job options::

    options:
      N: 20                       # window of the information vector (= the MHE's)
      neurons: [10, 20, 30, 40, 50]
      train_fraction: 0.6157      # thesis: first 20 114 of 32 667 samples train
      target: SOC                 # the monitored state reported in the table
      mhe: {rho: [...], solver: gn}   # the teacher (N is taken from above)
      train: {max_epochs: 3000, patience: 200, lr: 3.0e-3}

The record is the job's dataset (first noise level, base seed); x0 from the job's ``x0``.
Writes ``results.json``, ``report.md`` and one model folder per width under ``models/``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .spec import JobError, JobSpec


class NNMHEOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    N: int = Field(20, ge=1, le=500)
    neurons: list[int] = Field(default_factory=lambda: [10, 20, 30, 40, 50])
    train_fraction: float = Field(0.6157, gt=0.05, lt=0.98)
    target: str = "SOC"
    mhe: dict[str, Any] = Field(default_factory=dict)
    train: dict[str, Any] = Field(default_factory=dict)


def run_nnmhe_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                  executor: Any = None) -> list[dict[str, Any]]:
    from estune.estimators import mhe, nnmhe

    from .runner import _clean, atomic_write_text, build_dataset, build_model, draw_x0

    try:
        opts = NNMHEOptions.model_validate(job.options)
        mcfg = mhe.Config.model_validate({**opts.mhe, "N": opts.N, "estimator": "mhe"})
    except Exception as exc:
        raise JobError(f"options: {str(exc).splitlines()[-1]}") from None
    noise = job.noise[0] if job.noise else 0.0
    ds = build_dataset(job.dataset, noise, job.base_seed, job.limits.max_samples)
    model = build_model(job.model, ds)
    if opts.target not in model.state_names():
        raise JobError(f"options.target: model {model.name!r} has no state {opts.target!r}")
    j = model.state_index(opts.target)
    x0 = draw_x0(job.x0, model, ds, job.base_seed)
    teacher = mhe.run(model, ds, mcfg, x0=x0)
    x_init = np.asarray(x0 if x0 is not None else ds.X[0], dtype=float)
    records: list[dict[str, Any]] = [{
        "run_id": f"{job.job}-mhe", "status": "ok", "estimator": "mhe", "label": "MHSE",
        "noise": noise, "seed": job.base_seed,
        "metrics": {"time_per_sample_s": teacher.time_per_sample_s,
                    "failed_samples": teacher.failed_samples}}]
    rows = []
    for h in opts.neurons:
        tcfg = nnmhe.TrainConfig(N=opts.N, hidden=h, train_fraction=opts.train_fraction,
                                 **opts.train)
        net, rep = nnmhe.train(model, ds.U, ds.Z, teacher.x_hat, x_init, tcfg)
        priors = nnmhe.priors_from_estimates(model, teacher.x_hat, ds.U, opts.N)
        Iv = nnmhe.information_vectors(model, ds.U, ds.Z, priors, opts.N, x_init)
        net.forward(Iv[:10])  # warm up torch before timing
        t0 = time.perf_counter()
        net.forward(Iv)
        batched = (time.perf_counter() - t0) / len(Iv)
        t0 = time.perf_counter()
        closed = nnmhe.infer(net, model, ds.U, ds.Z, x_init)
        closed_s = (time.perf_counter() - t0) / len(Iv)
        n_tr = rep["n_train"]
        ref = teacher.x_hat[n_tr:, j]
        cl_err = closed[n_tr:, j] - ref
        cl_r2 = 1 - float(np.sum(cl_err**2) / max(np.sum((ref - ref.mean()) ** 2), 1e-300))
        row = {"neurons": h, "time_batched_s": batched, "time_closed_loop_s": closed_s,
               "rmse_val": rep["val"]["rmse"][opts.target],
               "r2_val": rep["val"]["r2"][opts.target],
               "r2_train": rep["train"]["r2"][opts.target],
               "rmse_val_closed_loop": float(np.sqrt(np.mean(cl_err**2))),
               "r2_val_closed_loop": cl_r2, "epochs": rep["epochs"],
               "train_s": rep["train_s"]}
        rows.append(row)
        records.append({"run_id": f"{job.job}-n{h}", "status": "ok", "estimator": "nnmhe",
                        "label": f"NNMHE {h} neurons", "noise": noise, "seed": job.base_seed,
                        "metrics": {"time_per_sample_s": batched,
                                    "rmse": {opts.target: row["rmse_val"]},
                                    "r2": {opts.target: row["r2_val"]}}})
        if out_dir is not None:
            net.save(Path(out_dir) / "models" / f"n{h}",
                     extra={"train_config": tcfg.model_dump(), "mhe_config":
                            mcfg.model_dump(), "dataset": ds.name, "job": job.job})
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"job": job.job, "title": job.title, "kind": job.kind,
               "reproduces": job.reproduces, "spec": job.model_dump(mode="json"),
               "dataset": ds.name, "samples": ds.T, "target": opts.target,
               "mhe": {"config": mcfg.model_dump(), "time_per_sample_s":
                       teacher.time_per_sample_s, "failed_samples": teacher.failed_samples},
               "table": rows, "runs": records}
        atomic_write_text(out / "results.json", json.dumps(_clean(doc), indent=1,
                                                       allow_nan=False))
        (out / "report.md").write_text(_report(job, ds, opts, teacher, rows))
    return records


def _report(job: JobSpec, ds: Any, opts: NNMHEOptions, teacher: Any,
            rows: list[dict[str, Any]]) -> str:
    n_tr = int(round(opts.train_fraction * ds.T))
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Dataset `{ds.name}`: {ds.T} samples; the first {n_tr} train, the rest "
             f"validate. Teacher: MHE (N = {opts.N}, {teacher.extra.get('solver')}) at "
             f"{teacher.time_per_sample_s:.3g} s/sample, {teacher.failed_samples} failed "
             f"samples. Scores of {opts.target} against the MHE estimate. "
             "\"batched\": one forward pass over all information vectors (the MHE's priors); "
             "\"closed loop\": the estimator's own priors, blocks of N+1 samples.", "",
             "| neurons | time/sample batched [s] | time/sample closed loop [s] | RMSE val | "
             "R² val | R² train | R² val closed loop | epochs |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['neurons']} | {r['time_batched_s']:.2e} | "
                     f"{r['time_closed_loop_s']:.2e} | {r['rmse_val']:.3e} | "
                     f"{r['r2_val']:.5f} | {r['r2_train']:.5f} | "
                     f"{r['r2_val_closed_loop']:.5f} | {r['epochs']} |")
    lines += ["", "Published (thesis Table 9.4, NASA data, MATLAB): 10 neurons best, R² 0.98466 "
              "(train 0.99811), RMSE 3.4e-4, 4.3e-3 s/sample, MHSE ≈ 10× slower.", ""]
    if job.reproduces:
        lines += [f"Reproduces: {', '.join(job.reproduces)}.", ""]
    return "\n".join(lines)
