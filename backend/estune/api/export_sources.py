"""Export sources kept by the service: a stored tuning (id or name), a stored run (id) or a
stored ``nnmhe`` job (id; its saved networks), looked up in the store and turned into an
``estune.export.source.ExportRequest``. ``resolve`` is the command line's: files and folders
through ``export.source.resolve``, anything else from the store."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from estune.export.source import (
    ExportError,
    ExportRequest,
    SourceNotFoundError,
    from_dict,
    from_model_dir,
)
from estune.export.source import resolve as resolve_path


def from_store(key: str, database_url: str | None = None, db: Any = None,
               label: str | None = None, artifacts_dir: Path | None = None) -> ExportRequest:
    """A stored tuning (id or name), a stored run (id) or a stored NNMHE job (id; ``label``
    picks the network, e.g. ``n10``) of the service: in ``db`` (an open
    ``estune.store.Database``), else in the store at ``database_url`` or the settings'.
    NNMHE model folders are read from ``artifacts_dir`` (default: the settings')."""
    from estune.settings import get_settings
    from estune.store.db import Database

    artifacts = artifacts_dir or get_settings().artifacts_dir
    if db is not None:
        return _lookup(key, db, label, artifacts)
    url = database_url or get_settings().db_url
    if url.startswith("sqlite:///") and not Path(url.removeprefix("sqlite:///")).exists():
        # no service store yet: do not create one just to look a name up
        raise SourceNotFoundError(f"source: {key!r} is no tuning file, and there is no "
                                  f"service store ({url}) with stored tunings or runs")
    own = Database(url)
    try:
        return _lookup(key, own, label, artifacts)
    finally:
        own.dispose()


def _lookup(key: str, db: Any, label: str | None, artifacts: Path) -> ExportRequest:
    from sqlalchemy import select

    from estune.store.tables import Job, Run, Tuning

    with db.session() as s:
        t = s.get(Tuning, key) or s.scalars(select(Tuning).where(Tuning.name == key)).first()
        if t is not None:
            return from_dict({"model": t.model, "dataset": t.dataset, "config": t.config,
                              "model_params": t.model_params, "metrics": t.metrics},
                             f"tuning:{t.id}")
        r = s.get(Run, key)
        job = s.get(Job, key) if r is None else None
        if job is not None and job.kind == "nnmhe":
            return _nnmhe_job(job, label, artifacts)
        if r is None:
            raise SourceNotFoundError(f"source: {key!r} is no tuning file, stored tuning "
                                      "or run")
        if r.config is None:
            raise ExportError(f"source: run {key} has no estimator config")
        model: dict[str, Any] = {"name": r.model}
        simulated = None
        if r.job_id is not None:
            job = s.get(Job, r.job_id)
            spec = (job.spec or {}) if job is not None else {}
            spec_model = spec.get("model")
            if isinstance(spec_model, dict) and spec_model.get("name") == r.model:
                model = {k: v for k, v in spec_model.items()
                         if k in ("name", "params", "Ts", "substeps") and v is not None}
            spec_data = spec.get("dataset")
            if isinstance(spec_data, dict) and spec_data.get("simulate"):
                simulated = {"spec": spec_data, "noise": float(r.noise or 0),
                             "seed": int(r.seed or 0)}
        from estune.experiments.results import read_record

        metrics = (read_record(r.record) or {}).get("metrics")  # schema-2 names
        req = from_dict({"model": model, "dataset": None if simulated else r.dataset,
                         "config": r.config, "metrics": metrics}, f"run:{r.id}")
        req.simulated = simulated
        return req


def _nnmhe_job(job: Any, label: str | None, artifacts: Path) -> ExportRequest:
    """One network of a stored ``nnmhe`` job: its model folder among the job's outputs."""
    folder = artifacts / "jobs" / job.id / "output" / "models"
    names = sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
    if not names:
        raise ExportError(f"source: nnmhe job {job.id} has no stored model folders")
    if label is None:
        if len(names) != 1:
            raise ExportError(f"label: job {job.id} has {len(names)} networks; pick one with "
                              f"--label (labels: {names})")
        label = names[0]
    # "n10", "NNMHE 10 neurons" or the record's run id "<job>-n10"
    words = label.split()
    name = (f"n{words[1]}" if len(words) == 3 and words[1].isdigit()
            else label.rsplit("-", 1)[-1])
    if name not in names:
        raise ExportError(f"label: job {job.id} has no network {label!r}; labels: {names}")
    path = folder / name
    if not (path / "model.pt").is_file():
        raise ExportError(f"source: job {job.id} stored no weights for {name} (no model.pt "
                          "among its outputs, e.g. a job run before the service kept them); "
                          "export the model folder `estune run` writes instead")
    return from_model_dir(path, origin=f"job:{job.id}/{name}")


def resolve(source: str, database_url: str | None = None,
            label: str | None = None) -> ExportRequest:
    """A tuning or job file path (``label`` picks a job's estimator entry), an NNMHE model
    folder, else a stored tuning/run/NNMHE job id (or tuning name)."""
    path = Path(source)
    if path.exists() or path.suffix.lower() in (".json", ".yaml", ".yml") or "/" in source:
        return resolve_path(source, label)
    return from_store(source, database_url, label=label)
