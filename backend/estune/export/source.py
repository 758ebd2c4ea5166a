"""What to export: a tuning file, a stored tuning or a stored run, resolved to one request.

A job file (``jobs/*.yaml``) gives one of its estimator entries (``label``). A tuning file is
JSON or YAML ``{model: NAME | {name, params, Ts, substeps}, dataset: NAME,
config: {estimator: ..., ...}, metrics: {...}?, model_params: {...}?}`` (the shape the
dashboard's "Save tuning" stores). An NNMHE model folder (``NNMHE.save``) is a source of its
own. Stored sources (a tuning by id or name, a run by id, an ``nnmhe`` job by id) are looked up
in the service store by ``estune.api.export_sources``: this package never imports the store.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: export targets; which estimators each has a path for is their ``Capabilities.export_targets``
TARGETS: tuple[str, ...] = ("c", "onnx")


def targets() -> dict[str, list[str]]:
    """Each target and the registered estimators that declare it."""
    from estune.estimators import capabilities_of, estimator_names

    declared = {n: capabilities_of(n).export_targets for n in estimator_names()}
    return {t: [n for n, ts in declared.items() if t in ts] for t in TARGETS}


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
    #: a stored run on simulated data: its job's dataset spec, noise and seed, so the
    #: export regenerates the run's realisation ({"spec": {...}, "noise": x, "seed": n})
    simulated: dict[str, Any] | None = None
    #: "file:<path>", "tuning:<id>" or "run:<id>"
    origin: str = ""


def check_exportable(estimator: str, config: dict[str, Any] | None = None,
                     target: str = "c") -> None:
    """Raise ``NotExportableError`` with a one-line reason (starting with the field) unless
    ``estimator`` with ``config`` can be exported to ``target``: the estimator declares the
    target (``Capabilities.export_targets``) and its ``export_check`` accepts the config
    (e.g. MHE only with ``solver: gn``)."""
    from estune.estimators import capabilities_of, estimator_names

    if target not in TARGETS:
        raise NotExportableError(f"target: {target!r} is not an export target (available: "
                                 f"{', '.join(TARGETS)})")
    caps = capabilities_of(estimator) if estimator in estimator_names() else None
    if caps is None or target not in caps.export_targets:
        names = targets()[target]
        others = list(caps.export_targets) if caps else []
        hint = f"; {estimator} exports to {', '.join(others)}" if others else ""
        raise NotExportableError(f"config.estimator: {estimator or 'missing'!s} has no "
                                 f"{target} export path ({target} export exists for "
                                 f"{', '.join(names)}){hint}")
    if caps.export_check is not None:
        try:
            caps.export_check(config or {}, target)
        except ValueError as exc:
            raise NotExportableError(str(exc)) from None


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
            from estune.yamlio import load

            data = load(text, path.name)
    except Exception as exc:  # json.JSONDecodeError, yamlio.YamlError
        raise ExportError(f"{path}: not valid JSON/YAML ({str(exc).splitlines()[0]})") from None
    if isinstance(data, dict) and "job" in data and "estimators" in data:
        return from_job(data, f"file:{path}", label)
    return from_dict(data, f"file:{path}")


def from_model_dir(path: Path, origin: str | None = None) -> ExportRequest:
    """An NNMHE model folder (``NNMHE.save``: model.pt, normalisation.json, config.json)."""
    for name in ("model.pt", "normalisation.json", "config.json"):
        if not (path / name).is_file():
            raise ExportError(f"source: {path} is no NNMHE model folder (no {name})")
    try:
        saved = json.loads((path / "config.json").read_text())
    except (json.JSONDecodeError, OSError) as exc:
        raise ExportError(f"source: {path}/config.json is not valid JSON ({exc})") from None
    if not isinstance(saved, dict) or not isinstance(saved.get("model"), str):
        raise ExportError(f"source: {path}/config.json names no model")
    dataset = saved.get("dataset")
    return ExportRequest(model=saved["model"],
                         config={"estimator": "nnmhe", "model_dir": str(path.resolve())},
                         dataset=dataset if isinstance(dataset, str) else None,
                         metrics={"training": saved["history"]}
                         if isinstance(saved.get("history"), dict) else None,
                         origin=origin or f"model_dir:{path}")


def resolve(source: str, label: str | None = None) -> ExportRequest:
    """A tuning or job file path (``label`` picks a job's estimator entry) or an NNMHE model
    folder. Stored tunings, runs and NNMHE jobs of the service are resolved by
    ``estune.api.export_sources.resolve``, which falls back to this for paths."""
    path = Path(source)
    if path.is_file():
        return read_file(path, label)
    if path.is_dir():
        return from_model_dir(path)
    raise SourceNotFoundError(f"source: no such file {source}")
