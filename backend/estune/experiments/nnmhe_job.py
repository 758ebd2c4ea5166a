"""Job kind ``nnmhe``: train NNMHE networks on MHE estimates and sweep the hidden-layer width
(thesis Table 9.4: time per sample, RMSE and R² of the monitored state against the MHE).

Job options::

    options:
      N: 20                       # window of the information vector (= the MHE's)
      neurons: [10, 20, 30, 40, 50]
      train_fraction: 0.6157      # thesis: first 20 114 of 32 667 samples train
      target: SOC                 # the monitored state reported in the table
      mhe: {rho: [...], solver: gn}   # the teacher (N is taken from above)
      train: {max_epochs: 3000, patience: 200, lr: 3.0e-3, target: increment, skip: true}
      variants:                   # extra trainings at one width, e.g. the earlier settings
        - {label: "state target, no skip", neurons: 10, train: {target: state, skip: false}}
      source:                     # import the registered dataset when it is missing
        file: nasa_randomized_battery_rw26/RW26.mat   # under the shared datasets folder
        format: nasa-rw
        mapping: {preset: nnmhe-32667}
      torch_threads: 1
      timing_repeats: 5

The record is the job's dataset (first noise level, base seed); x0 from the job's ``x0``.
``train`` defaults to the increment target with the linear skip path (``estimators/nnmhe.py``).
The shared datasets folder is ``$ESTUNE_SHARED_DATASETS``, else ``../shared/datasets`` beside
the repository. Writes ``results.json``, ``report.md`` and one model folder per width under
``models/``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .kinds import Progress, WholeJobKind, validate_options
from .results import SCHEMA_VERSION
from .spec import JobError, JobSpec, format_validation_error

#: thesis Table 9.4 (NASA data, MATLAB, i7 2.6 GHz): neurons -> (s/sample, RMSE, R²)
PUBLISHED_T94: dict[int, tuple[float, float, float]] = {
    10: (0.0043, 3.4173e-4, 0.98466), 20: (0.0042, 4.8560e-4, 0.96903),
    30: (0.0042, 4.3652e-4, 0.97497), 40: (0.0042, 10.8460e-4, 0.84548),
    50: (0.0043, 6.7308e-3, 0.94049)}

DEFAULT_TRAIN: dict[str, Any] = {"target": "increment", "skip": True}


class SourceSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    #: path relative to the shared datasets folder (no absolute paths, no '..')
    file: str
    format: str = "nasa-rw"
    mapping: dict[str, Any] = Field(default_factory=dict)


class VariantSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    label: str
    neurons: int = Field(10, ge=1, le=4096)
    train: dict[str, Any] = Field(default_factory=dict)


class NNMHEOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    N: int = Field(20, ge=1, le=500)
    neurons: list[int] = Field(default_factory=lambda: [10, 20, 30, 40, 50])
    train_fraction: float = Field(0.6157, gt=0.05, lt=0.98)
    target: str = "SOC"
    mhe: dict[str, Any] = Field(default_factory=dict)
    train: dict[str, Any] = Field(default_factory=dict)
    variants: list[VariantSpec] = Field(default_factory=list)
    source: SourceSpec | None = None
    torch_threads: int = Field(1, ge=1, le=64)
    #: timings are the best of this many runs
    timing_repeats: int = Field(5, ge=1, le=100)
    #: free text for the report (what was tried and why the settings are what they are)
    notes: str = ""

    @model_validator(mode="after")
    def _configs(self) -> NNMHEOptions:
        from estune.estimators import nnmhe

        try:
            self.mhe_config()
        except ValidationError as exc:
            raise ValueError(f"mhe: {format_validation_error(exc)}") from None
        for where, train in [("train", self.train)] + [
                (f"variants[{i}].train", v.train) for i, v in enumerate(self.variants)]:
            try:
                nnmhe.TrainConfig(N=self.N, **{**self.train_options(), **train})
            except ValidationError as exc:
                raise ValueError(f"{where}: {format_validation_error(exc)}") from None
        return self

    def mhe_config(self) -> Any:
        """The teacher MHE's config (window ``N``)."""
        from estune.estimators import mhe

        return mhe.Config.model_validate({**self.mhe, "N": self.N, "estimator": "mhe"})

    def train_options(self) -> dict[str, Any]:
        return {**DEFAULT_TRAIN, **self.train}


class NNMHEKind(WholeJobKind):
    name = "nnmhe"
    Options = NNMHEOptions

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_nnmhe_job(job, out_dir, progress, executor)


def shared_datasets_dir() -> Path:
    env = os.environ.get("ESTUNE_SHARED_DATASETS")
    if env:
        return Path(env)
    from .reproduce import repo_root

    return repo_root().parent / "shared" / "datasets"


def ensure_dataset(job: JobSpec, source: SourceSpec | None) -> None:
    """Import the job's registered dataset from ``source`` if the registry lacks it; a clear
    ``JobError`` when neither exists."""
    from estune.data.registry import dataset_exists

    name = job.dataset.name
    if name is None or dataset_exists(name):
        return
    if source is None:
        raise JobError(f"dataset.name: no dataset called {name!r}; import it first "
                       "(estune datasets import FILE --name NAME --format nasa-rw --mapping "
                       "SELECTION.json) or give options.source")
    rel = PurePosixPath(source.file)
    if rel.is_absolute() or ".." in rel.parts:
        raise JobError("options.source.file: give a path inside the shared datasets folder "
                       "(relative, without '..')")
    root = shared_datasets_dir()
    path = root / rel
    if not path.is_file():
        raise JobError(f"options.source.file: {source.file} not found under {root} (the real "
                       "data is not part of the repository: put the NASA RW files there, set "
                       "ESTUNE_SHARED_DATASETS, or import the dataset yourself)")
    from estune.data.importer import DatasetImportError, import_file

    try:
        import_file(path, name, format=source.format, mapping=source.mapping)
    except DatasetImportError as exc:
        raise JobError(f"options.source: {exc}") from None


def run_nnmhe_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                  executor: Any = None) -> list[dict[str, Any]]:
    import torch

    from estune.data.binding import bind
    from estune.estimators import mhe, nnmhe
    from estune.estimators.base import initial_state

    from .runner import _clean, atomic_write_text, build_dataset, build_model, draw_x0

    opts = validate_options(NNMHEOptions, job)
    mcfg, train_opts = opts.mhe_config(), opts.train_options()
    torch.set_num_threads(opts.torch_threads)
    ensure_dataset(job, opts.source)
    noise = job.noise[0] if job.noise else 0.0
    ds = build_dataset(job.dataset, noise, job.base_seed, job.limits.max_samples)
    model = build_model(job.model, ds)
    if opts.target not in model.state_names():
        raise JobError(f"options.target: model {model.name!r} has no state {opts.target!r}")
    j = model.state_index(opts.target)
    x0 = draw_x0(job.x0, model, ds, job.base_seed)
    teacher = mhe.run(model, ds, mcfg, x0=x0)
    # the teacher's own start (x0, else the MHE config's, else the truth by name)
    x_init = initial_state(model, ds, mcfg, x0)
    b = bind(model, ds)  # U, Z in model order for training and inference
    records: list[dict[str, Any]] = [{
        "schema_version": SCHEMA_VERSION, "run_id": f"{job.job}-mhe", "status": "ok",
        "estimator": "mhe", "label": "MHSE",
        "noise": noise, "seed": job.base_seed,
        "metrics": {"time_per_sample_s": teacher.time_per_sample_s,
                    "failed_samples": teacher.failed_samples}}]
    priors = nnmhe.priors_from_estimates(model, teacher.x_hat, b.U, opts.N)
    Iv = nnmhe.information_vectors(model, b.U, b.Z, priors, opts.N, x_init)
    plan = [(f"n{h}", f"NNMHE {h} neurons", h, train_opts) for h in opts.neurons]
    plan += [(f"variant{i}", v.label, v.neurons, {**train_opts, **v.train})
             for i, v in enumerate(opts.variants)]
    rows = []
    for key, label, h, topts in plan:
        tcfg = nnmhe.TrainConfig(N=opts.N, hidden=h, train_fraction=opts.train_fraction,
                                 **topts)
        net, rep = nnmhe.train(model, b.U, b.Z, teacher.x_hat, x_init, tcfg)
        row = {"key": key, "label": label, "neurons": h, "variant": key.startswith("variant"),
               "train_config": {k: topts.get(k) for k in ("target", "skip", "optimizer")},
               **_timings(net, model, b, Iv, x_init, opts.timing_repeats),
               "rmse_val": rep["val"]["rmse"][opts.target],
               "r2_val": rep["val"]["r2"][opts.target],
               "r2_train": rep["train"]["r2"][opts.target],
               "epochs": rep["epochs"], "train_s": rep["train_s"]}
        closed = nnmhe.infer(net, model, b.U, b.Z, x_init, clip=True)
        n_tr = rep["n_train"]
        ref = teacher.x_hat[n_tr:, j]
        cl_err = closed[n_tr:, j] - ref
        row["rmse_val_closed_loop"] = float(np.sqrt(np.mean(cl_err**2)))
        row["r2_val_closed_loop"] = 1 - float(np.sum(cl_err**2) /
                                              max(np.sum((ref - ref.mean()) ** 2), 1e-300))
        if h in PUBLISHED_T94 and not row["variant"]:
            row["published"] = dict(zip(("time_per_sample_s", "rmse", "r2"),
                                        PUBLISHED_T94[h], strict=True))
        rows.append(row)
        # rmse is sqrt(mean e²): schema 2 (a record without a version reads as v1)
        records.append({"schema_version": SCHEMA_VERSION, "run_id": f"{job.job}-{key}",
                        "status": "ok", "estimator": "nnmhe",
                        "label": label, "noise": noise, "seed": job.base_seed,
                        "metrics": {"time_per_sample_s": row["time_batched_s"],
                                    "rmse": {opts.target: row["rmse_val"]},
                                    "r2": {opts.target: row["r2_val"]}}})
        if out_dir is not None:
            net.save(Path(out_dir) / "models" / key,
                     extra={"train_config": tcfg.model_dump(), "mhe_config":
                            mcfg.model_dump(), "dataset": ds.name, "job": job.job})
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        n_tr = int(round(opts.train_fraction * ds.T))
        ref = teacher.x_hat[:, j]
        doc = {"schema_version": SCHEMA_VERSION, "job": job.job, "title": job.title,
               "kind": job.kind, "reproduces": job.reproduces,
               "spec": job.model_dump(mode="json"), "dataset": ds.name, "samples": ds.T,
               "target": opts.target,
               "teacher_std": {"train": float(ref[:n_tr].std()),
                               "val": float(ref[n_tr:].std())},
               "mhe": {"config": mcfg.model_dump(), "time_per_sample_s":
                       teacher.time_per_sample_s, "failed_samples": teacher.failed_samples},
               "dt": ds.dt, "N": opts.N, "train_fraction": opts.train_fraction,
               "table": rows, "runs": records}
        doc["mhe"].update(solver=teacher.extra.get("solver"),
                          arrival=teacher.extra.get("arrival", mcfg.arrival))
        if opts.target in b.truth_states:
            truth = b.X[:, j]  # type: ignore[index]
            ok = np.isfinite(truth)
            doc["mhe"]["rmse_vs_reference"] = float(np.sqrt(np.mean((ref - truth)[ok] ** 2)))
        atomic_write_text(out / "results.json", json.dumps(_clean(doc), indent=1,
                                                       allow_nan=False))
        (out / "report.md").write_text(report_from_results(job, doc))
    return records


def _timings(net: Any, model: Any, b: Any, Iv: np.ndarray, x_init: np.ndarray,
             repeats: int = 5) -> dict[str, float]:
    """Seconds per sample, best of ``repeats``: one batched forward pass over every
    information vector, the closed loop (blocks of N+1) and one vector at a time."""
    from estune.estimators import nnmhe

    net.forward(Iv[:10])  # warm up torch before timing

    def best(fn: Any, n: int) -> float:
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts) / n

    single = Iv[:200]
    return {"time_batched_s": best(lambda: net.forward(Iv), len(Iv)),
            "time_closed_loop_s": best(lambda: nnmhe.infer(net, model, b.U, b.Z, x_init,
                                                           clip=True), len(Iv)),
            "time_single_s": best(lambda: [net.forward(single[i:i + 1])
                                           for i in range(len(single))], len(single))}


def _fmt_row(r: dict[str, Any]) -> str:
    pub = r.get("published")
    p = (f"{pub['time_per_sample_s']:.1e} | {pub['rmse']:.3e} | {pub['r2']:.5f}" if pub
         else " | | ")
    return (f"| {r['label']} | {r['time_batched_s']:.2e} | {r['time_single_s']:.2e} | "
            f"{r['time_closed_loop_s']:.2e} | {r['rmse_val']:.3e} | {r['r2_val']:.5f} | "
            f"{r['r2_train']:.5f} | {r['rmse_val_closed_loop']:.3e} | "
            f"{r['r2_val_closed_loop']:.5f} | {r['epochs']} | {p} |")


def report_from_results(job: JobSpec, doc: dict[str, Any]) -> str:
    """``report.md`` from the results document (re-rendered without retraining by
    ``python -m estune.experiments.nnmhe_job JOB.yaml RESULTS_DIR``)."""
    T = int(doc["samples"])
    n_tr = int(round(float(doc.get("train_fraction", 0.6157)) * T))
    target = doc["target"]
    rows = doc["table"]
    std = doc["teacher_std"]
    m = doc["mhe"]
    cfg = m.get("config", {})
    mhe_ref = m.get("rmse_vs_reference")
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Regenerate: `.venv/bin/estune run jobs/{job.job}.yaml --out "
             f"docs/results/{job.job}`.", "",
             f"Dataset `{doc['dataset']}`: {T} samples of {doc.get('dt', 10.0):g} s; the first "
             f"{n_tr} train, the rest validate. Teacher: MHE (N = {doc.get('N', cfg.get('N'))}, "
             f"{m.get('solver', cfg.get('solver'))}, arrival "
             f"{m.get('arrival', cfg.get('arrival', 'fixed'))}) at "
             f"{m['time_per_sample_s']:.3g} s/sample, {m['failed_samples']} flagged "
             "samples (those keep the bounded model prediction and stay in the training set)"
             + (f"; its {target} differs from the dataset's reference by "
                f"{mhe_ref:.3g} RMS" if mhe_ref is not None else "") + ". "
             f"Standard deviation of the teacher's {target}: {std['train']:.3g} (train), "
             f"{std['val']:.3g} (validation).", "",
             f"Scores of {target} against the MHE estimate on the validation part. Times "
             "per sample: \"batched\" = one forward pass over all information vectors (priors "
             "from the MHE, as in training; Table 9.4's setting); \"single\" = one information "
             "vector per call; \"closed loop\" = the estimator itself (`nnmhe.infer`: priors "
             "from its own clipped estimates, one forward pass per block of N+1 samples, model "
             "steps included). Published: thesis Table 9.4 (MATLAB, i7 2.6 GHz).", "",
             "| network | batched [s] | single [s] | closed loop [s] | RMSE val | R² val | "
             "R² train | RMSE val closed loop | R² val closed loop | epochs | published "
             "time [s] | published RMSE | published R² |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [_fmt_row(r) for r in rows]
    lines += ["", f"MHE teacher on the same machine: {m['time_per_sample_s']:.2e} s/sample "
              "(compiled Gauss–Newton, one call for the whole record).", "",
              "Timing: wall-clock (`time.perf_counter`) on the shared 2-core machine while other "
              "jobs ran; network times are the best of 5 repeats after a warm-up, torch with its "
              "default threads, divided by the vectors (or samples) of the call; the teacher's "
              "is one call over the record divided by its samples, setup excluded.", ""]
    lines += _comparison(rows, std["val"])
    notes = str(job.options.get("notes", "")).strip()
    if notes:
        lines += ["## Notes", "", notes, ""]
    if job.reproduces:
        lines += [f"Reproduces: {', '.join(job.reproduces)}.", ""]
    return "\n".join(lines)


def _comparison(rows: list[dict[str, Any]], std_val: float) -> list[str]:
    """Before/after lines and the published RMSE/R² consistency check, from the numbers."""
    out = ["## Before and after", ""]
    main = [r for r in rows if not r["variant"]]
    var = [r for r in rows if r["variant"]]
    for r in var + main[:1]:
        out.append(f"- {r['label']}: RMSE val {r['rmse_val']:.3e}, R² val {r['r2_val']:.5f}; "
                   f"closed loop RMSE {r['rmse_val_closed_loop']:.3e}, R² "
                   f"{r['r2_val_closed_loop']:.5f}.")
    if main:
        best = min(main, key=lambda r: r["rmse_val"])
        worst_cl = min(main, key=lambda r: r["r2_val_closed_loop"])
        out += ["", f"Best width here: {best['neurons']} neurons (RMSE val "
                f"{best['rmse_val']:.3e}); lowest closed-loop R² over the sweep "
                f"{worst_cl['r2_val_closed_loop']:.5f} ({worst_cl['neurons']} neurons)."]
    pub = PUBLISHED_T94[10]
    implied = pub[1] / np.sqrt(1 - pub[2])
    out += ["", "## Published RMSE against R²", "",
            f"RMSE = std(reference) · sqrt(1 − R²). The published 10-neuron pair (RMSE "
            f"{pub[1]:.3e}, R² {pub[2]}) implies a validation SOC standard deviation of "
            f"{implied:.2e}; the teacher's SOC here varies with a standard deviation of "
            f"{std_val:.3g} over the validation part, so R² = {pub[2]} would mean an RMSE of "
            f"{std_val * np.sqrt(1 - pub[2]):.2e} on our record. The R² columns compare; the "
            "RMSE columns only compare on records whose SOC spans the same range.", ""]
    return out


def main(argv: list[str] | None = None) -> int:
    """Re-render report.md from an existing results.json (no retraining)."""
    import sys

    from .runner import load_job

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m estune.experiments.nnmhe_job JOB.yaml RESULTS_DIR",
              file=sys.stderr)
        return 2
    job = load_job(args[0])
    out = Path(args[1])
    doc = json.loads((out / "results.json").read_text())
    (out / "report.md").write_text(report_from_results(job, doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
