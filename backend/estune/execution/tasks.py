"""The units of work sent to workers. Module-level functions of plain picklable payloads
(``(args, kwargs)`` via :func:`call`), so the local pool and Dask run exactly the same code
as ``estune run``."""

from __future__ import annotations

import os
from typing import Any


def _use_data_dir(data_dir: str | None) -> None:
    # registry datasets are found through ESTUNE_DATA_DIR; a Dask worker started elsewhere
    # (same machine or a shared volume) gets the API's folder from the task itself
    if data_dir:
        os.environ["ESTUNE_DATA_DIR"] = data_dir


def run_estimation_units(runs: list[Any], data_dir: str | None = None,
                         live_dir: str | None = None) -> list[tuple[Any, str | None]]:
    """Runs of one estimation job that share their data source, as ``(RunResult, dataset
    checksum)`` pairs. experiments.runner.execute_group builds each realisation once and
    batches Monte Carlo runs through CasADi map.

    With ``live_dir``, the slow runs (estimators.live.streams) run one at a time, each
    streaming its trace to ``<live_dir>/<run_id>.jsonl`` (execution/live_worker.py)."""
    from estune.estimators.live import streams
    from estune.experiments.runner import build_dataset, execute_group

    from .live_worker import streaming

    _use_data_dir(data_dir)

    checksums: dict[str, str | None] = {}
    datasets: dict[str, Any] = {}
    for r in runs:
        if r.dataset_key not in checksums:
            try:
                ds = datasets[r.dataset_key] = build_dataset(r.dataset, r.noise, r.seed,
                                                             r.max_samples)
                checksums[r.dataset_key] = ds.checksum()
            except Exception:  # the run itself reports why its data could not be built
                checksums[r.dataset_key] = None
    live = {r.run_id for r in runs
            if live_dir and streams(r.estimator.estimator, r.estimator.config)}
    rest = [r for r in runs if r.run_id not in live]
    by_id = dict(zip([r.run_id for r in rest], execute_group(rest), strict=True)) \
        if rest else {}
    for r in runs:
        if r.run_id in live:
            with streaming(live_dir, r.run_id, datasets.get(r.dataset_key)):
                by_id[r.run_id] = execute_group([r])[0]
    results = [by_id[r.run_id] for r in runs]
    return [(res, getattr(res, "dataset_checksum", None) or checksums.get(r.dataset_key))
            for r, res in zip(runs, results, strict=True)]


#: files of a handler's out_dir sent back to the API as job artifacts
#: (".pt": NNMHE weights, read back only with torch.load(weights_only=True))
OUTPUT_SUFFIXES = (".md", ".png", ".json", ".parquet", ".rrd", ".pt")
MAX_OUTPUT_BYTES = 200_000_000


def run_whole_job(spec: dict[str, Any], data_dir: str | None = None,
                  live_dir: str | None = None) -> dict[str, Any]:
    """A job kind without per-run expansion: its ``run`` (experiments/kinds.py) as one unit with a
    scratch out_dir. Returns ``{"records": [...], "files": {relative name: bytes}}``: the
    results as JSON records and what the handler wrote (report, figures, trajectories), which
    the API stores as the job's artifacts (a Dask worker may not share the API's disk)."""
    from estune.experiments.kinds import job_kind
    from estune.experiments.runner import load_job

    from .live_worker import streaming

    _use_data_dir(data_dir)
    job = load_job(spec)
    with streaming(live_dir, "job"):  # what its estimators report streams as the run "job"
        return _with_outputs(job, lambda out_dir: job_kind(job.kind).run(job, out_dir))


def run_job_part(spec: dict[str, Any], part: Any, data_dir: str | None = None) -> Any:
    """One part of a fanned-out job (``run_part`` of its kind)."""
    from estune.experiments.kinds import job_kind
    from estune.experiments.runner import load_job

    _use_data_dir(data_dir)
    job = load_job(spec)
    return job_kind(job.kind).run_part(job, part)


def run_job_combine(spec: dict[str, Any], results: list[Any], data_dir: str | None = None
                    ) -> dict[str, Any]:
    """The last step of a fanned-out job (``combine`` of its kind) with a scratch out_dir;
    answers like :func:`run_whole_job`."""
    from estune.experiments.kinds import job_kind
    from estune.experiments.runner import load_job

    _use_data_dir(data_dir)
    job = load_job(spec)
    return _with_outputs(job, lambda out_dir: job_kind(job.kind).combine(job, out_dir, results))


def _with_outputs(job: Any, handler: Any) -> dict[str, Any]:
    """Run ``handler(out_dir)`` in a scratch folder; its records and the files it wrote."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory(prefix="estune-job-") as tmp:
        out_dir = Path(tmp)
        results = handler(out_dir)
        files: dict[str, bytes] = {}
        total = 0
        for f in sorted(out_dir.rglob("*")):
            if f.is_file() and f.suffix in OUTPUT_SUFFIXES and not f.name.startswith("."):
                total += f.stat().st_size
                if total > MAX_OUTPUT_BYTES:
                    break  # the records still arrive; the biggest outputs are left out
                files[f.relative_to(out_dir).as_posix()] = f.read_bytes()
    out = []
    for i, r in enumerate(results or []):
        rec = r.record() if hasattr(r, "record") else dict(r)
        rec.setdefault("run_id", f"{job.job}-{i}")
        out.append(rec)
    return {"records": out, "files": files}


def call(payload: tuple[Any, tuple[Any, ...], dict[str, Any]]) -> Any:
    """``fn(*args, **kwargs)`` from one picklable payload (executors take one argument)."""
    fn, args, kwargs = payload
    return fn(*args, **kwargs)
