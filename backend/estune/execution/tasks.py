"""The units of work sent to workers. Module-level functions of plain picklable payloads, so
the local pool and Dask run exactly the same code as ``estune run``."""

from __future__ import annotations

from typing import Any


def run_estimation_units(runs: list[Any]) -> list[tuple[Any, str | None]]:
    """Runs of one estimation job that share their data source, as ``(RunResult, dataset
    checksum)`` pairs. experiments.runner.execute_group builds each realisation once and
    batches Monte Carlo runs through CasADi map."""
    from estune.experiments.runner import build_dataset, execute_group

    checksums: dict[str, str | None] = {}
    for r in runs:
        if r.dataset_key not in checksums:
            try:
                ds = build_dataset(r.dataset, r.noise, r.seed, r.max_samples)
                checksums[r.dataset_key] = ds.checksum()
            except Exception:  # the run itself reports why its data could not be built
                checksums[r.dataset_key] = None
    results = execute_group(runs)
    return [(res, getattr(res, "dataset_checksum", None) or checksums.get(r.dataset_key))
            for r, res in zip(runs, results, strict=True)]


def run_whole_job(spec: dict[str, Any]) -> list[dict[str, Any]]:
    """A job kind without per-run expansion: its JOB_KINDS handler runs as one unit and its
    results come back as JSON records."""
    import importlib

    from estune.experiments.runner import JOB_KINDS, load_job

    job = load_job(spec)
    module, fn = JOB_KINDS[job.kind].split(":")
    results = getattr(importlib.import_module(module), fn)(job, None, None, None)
    out = []
    for i, r in enumerate(results or []):
        rec = r.record() if hasattr(r, "record") else dict(r)
        rec.setdefault("run_id", f"{job.job}-{i}")
        out.append(rec)
    return out
