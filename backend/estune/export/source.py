"""What to export: a tuning file, a stored tuning or a stored run, resolved to one request.

A job file (``jobs/*.yaml``) gives one of its estimator entries (``label``). A tuning file is
JSON or YAML ``{model: NAME | {name, params, Ts, substeps}, dataset: NAME,
config: {estimator: ..., ...}, metrics: {...}?, model_params: {...}?}`` (the shape the
dashboard's "Save tuning" stores). Anything that is not a file is looked up in the service
store (``ESTUNE_DATA_DIR`` / ``ESTUNE_DATABASE_URL``): a tuning by id or name, else a run by id.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: estimators with a C export path
EXPORTABLE = ("ekf", "ukf")
#: estimators whose export is planned (issue 9) but not written yet
NOT_YET = ("mhe", "nnmhe")


class ExportError(ValueError):
    """A bad export request; the message starts with the field it concerns."""


class SourceNotFoundError(ExportError):
    """No tuning file, stored tuning or run of that name."""


class NotExportableError(ExportError):
    """The estimator has no export path (yet)."""


@dataclass
class ExportRequest:
    """A tuned estimator to export, and where it came from."""

    model: str
    config: dict[str, Any]
    dataset: str | None = None
    model_params: dict[str, Any] = field(default_factory=dict)
    Ts: float | None = None
    substeps: int | None = None
    metrics: dict[str, Any] | None = None
    #: "file:<path>", "tuning:<id>" or "run:<id>"
    origin: str = ""


def check_exportable(estimator: str) -> None:
    """Raise ``NotExportableError`` with a one-line reason unless ``estimator`` can be exported."""
    if estimator in EXPORTABLE:
        return
    if estimator in NOT_YET:
        raise NotExportableError(f"config.estimator: {estimator} export is not implemented yet "
                            f"(C export exists for {', '.join(EXPORTABLE)})")
    raise NotExportableError(f"config.estimator: {estimator or 'missing'!s} has no export path "
                        f"(C export exists for {', '.join(EXPORTABLE)})")


def from_dict(data: Any, origin: str) -> ExportRequest:
    """Validate a tuning document into a request."""
    if not isinstance(data, dict):
        raise ExportError(f"{origin}: expected a mapping with model, dataset and config")
    unknown = sorted(set(data) - {"model", "dataset", "config", "metrics", "model_params",
                                  "name", "notes", "estimator", "id", "created_at"})
    if unknown:
        raise ExportError(f"{unknown[0]}: unknown field in {origin}")
    model = data.get("model")
    if not isinstance(data.get("model_params") or {}, dict):
        raise ExportError("model_params: must be a mapping of parameter values")
    params = dict(data.get("model_params") or {})
    Ts = substeps = None
    if isinstance(model, dict):
        extra = sorted(set(model) - {"name", "params", "Ts", "substeps"})
        if extra:
            raise ExportError(f"model.{extra[0]}: unknown field")
        if not isinstance(model.get("params") or {}, dict):
            raise ExportError("model.params: must be a mapping of parameter values")
        params.update(model.get("params") or {})
        Ts, substeps = model.get("Ts"), model.get("substeps")
        if Ts is not None and (isinstance(Ts, bool) or not isinstance(Ts, int | float)
                               or not Ts > 0):
            raise ExportError("model.Ts: must be a positive number of seconds")
        if substeps is not None and (isinstance(substeps, bool) or not isinstance(substeps, int)
                                     or substeps < 1):
            raise ExportError("model.substeps: must be a positive integer")
        model = model.get("name")
    if not isinstance(model, str) or not model:
        raise ExportError("model: required (a model name or {name, params, Ts, substeps})")
    config = data.get("config")
    if not isinstance(config, dict):
        raise ExportError("config: required (the estimator config, with its estimator field)")
    dataset = data.get("dataset")
    if dataset is not None and not isinstance(dataset, str):
        raise ExportError("dataset: must be a dataset name")
    metrics = data.get("metrics")
    return ExportRequest(model=model, config=dict(config), dataset=dataset, model_params=params,
                         Ts=None if Ts is None else float(Ts),
                         substeps=None if substeps is None else int(substeps),
                         metrics=metrics if isinstance(metrics, dict) else None, origin=origin)


def from_job(data: dict[str, Any], origin: str, label: str | None) -> ExportRequest:
    """One estimator entry of a job file (``--label``, or the job's only entry)."""
    entries = data.get("estimators") or []
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ExportError(f"estimators: {origin} has no list of estimator entries")
    labels = [str(e.get("label") or str(e.get("estimator", "")).upper()) for e in entries]
    if label is not None:
        if label not in labels:
            raise ExportError(f"label: no estimator labelled {label!r} in {origin}; labels: "
                              f"{labels}")
        entry = entries[labels.index(label)]
    elif len(entries) == 1:
        entry = entries[0]
    else:
        raise ExportError(f"label: {origin} has {len(entries)} estimators; pick one with "
                          f"--label (labels: {labels})")
    if entry.get("match_noise"):
        raise ExportError("match_noise: the job sets R from its simulated noise; export a "
                          "tuning with R given explicitly")
    config = {**(entry.get("config") or {}), "estimator": entry.get("estimator", "")}
    fixed = (data.get("x0") or {}).get("fixed") if isinstance(data.get("x0"), dict) else None
    if fixed is not None and config.get("x0") is None:
        config["x0"] = fixed  # the job's initial estimate becomes the export's
    ds = data.get("dataset")
    dataset = ds.get("name") if isinstance(ds, dict) else None
    return from_dict({"model": data.get("model"), "dataset": dataset, "config": config},
                     origin)


def read_file(path: Path, label: str | None = None) -> ExportRequest:
    """A tuning JSON/YAML file, or a job file (one of its estimator entries)."""
    text = path.read_text()
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as exc:  # json.JSONDecodeError, yaml.YAMLError
        raise ExportError(f"{path}: not valid JSON/YAML ({str(exc).splitlines()[0]})") from None
    if isinstance(data, dict) and "job" in data and "estimators" in data:
        return from_job(data, f"file:{path}", label)
    return from_dict(data, f"file:{path}")


def from_store(key: str, database_url: str | None = None, db: Any = None) -> ExportRequest:
    """A stored tuning (id or name) or a stored run (id) of the service: in ``db`` (an open
    ``estune.store.Database``), else in the store at ``database_url`` or the settings'."""
    from estune.settings import get_settings
    from estune.store.db import Database

    if db is not None:
        return _lookup(key, db)
    url = database_url or get_settings().db_url
    if url.startswith("sqlite:///") and not Path(url.removeprefix("sqlite:///")).exists():
        # no service store yet: do not create one just to look a name up
        raise SourceNotFoundError(f"source: {key!r} is no tuning file, and there is no "
                                  f"service store ({url}) with stored tunings or runs")
    own = Database(url)
    try:
        return _lookup(key, own)
    finally:
        own.dispose()


def _lookup(key: str, db: Any) -> ExportRequest:
    from sqlalchemy import select

    from estune.store.tables import Job, Run, Tuning

    with db.session() as s:
        t = s.get(Tuning, key) or s.scalars(select(Tuning).where(Tuning.name == key)).first()
        if t is not None:
            return from_dict({"model": t.model, "dataset": t.dataset, "config": t.config,
                              "model_params": t.model_params, "metrics": t.metrics},
                             f"tuning:{t.id}")
        r = s.get(Run, key)
        if r is None:
            raise SourceNotFoundError(f"source: {key!r} is no tuning file, stored tuning "
                                      "or run")
        if r.config is None:
            raise ExportError(f"source: run {key} has no estimator config")
        model: dict[str, Any] = {"name": r.model}
        if r.job_id is not None:
            job = s.get(Job, r.job_id)
            spec_model = (job.spec or {}).get("model") if job is not None else None
            if isinstance(spec_model, dict) and spec_model.get("name") == r.model:
                model = {k: v for k, v in spec_model.items()
                         if k in ("name", "params", "Ts", "substeps") and v is not None}
        metrics = (r.record or {}).get("metrics")
        return from_dict({"model": model, "dataset": r.dataset, "config": r.config,
                          "metrics": metrics}, f"run:{r.id}")


def resolve(source: str, database_url: str | None = None,
            label: str | None = None) -> ExportRequest:
    """A tuning or job file path (``label`` picks a job's estimator entry), else a stored
    tuning/run id (or tuning name)."""
    path = Path(source)
    if path.is_file():
        return read_file(path, label)
    if path.suffix.lower() in (".json", ".yaml", ".yml") or "/" in source:
        raise SourceNotFoundError(f"source: no such file {source}")
    return from_store(source, database_url)
