"""What every control scenario shares (``experiments/control_job.py`` dispatches to them):
the plant and controller models, compute-time statistics, and the outputs ``results.json``,
``trajectory_<label>.parquet`` and ``control.rrd``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .results import SCHEMA_VERSION
from .spec import JobError, JobSpec


def plant_and_controller_models(job: JobSpec, opts: Any) -> tuple[Any, Any]:
    """The plant (the job's model) and the controller's own model (the plant's params with
    ``options.controller_params`` over them); bad params are a one-line JobError."""
    from estune.models import get_model

    name, params = job.model.name, job.model.params
    try:
        plant = get_model(name, params, Ts=job.model.Ts, substeps=job.model.substeps)
        ctrl = get_model(name, {**params, **opts.controller_params}, Ts=job.model.Ts,
                         substeps=job.model.substeps)
    except (ValidationError, ValueError) as exc:
        raise JobError(f"options.controller_params: {exc}".splitlines()[0]) from None
    return plant, ctrl


def stats(a: np.ndarray) -> dict[str, float]:
    """mean, p50, p95, max and n of the finite values (compute times of a control run)."""
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"mean": float("nan"), "p50": float("nan"), "p95": float("nan"),
                "max": float("nan"), "n": 0}
    return {"mean": float(a.mean()), "p50": float(np.median(a)),
            "p95": float(np.percentile(a, 95)), "max": float(a.max()), "n": int(a.size)}


def slug(s: str) -> str:
    """A label as a file-name part (lower case, dashes)."""
    out = "".join(ch.lower() if ch.isalnum() else "-" for ch in s).strip("-")
    while "--" in out:
        out = out.replace("--", "-")
    return out or "controller"


def write_results(out: Path, job: JobSpec, scenario: str, plant: Any,
                  records: list[dict[str, Any]], **extra: Any) -> tuple[float, ...]:
    """``results.json`` of a control job: the fields every scenario has, then ``extra``.
    Returns the load average it recorded (the report quotes it beside the compute times)."""
    from .runner import _clean, atomic_write_text

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    # current metric names: without a version readers take the document for v1
    doc = {"schema_version": SCHEMA_VERSION, "job": job.job, "title": job.title,
           "kind": job.kind, "reproduces": job.reproduces, "spec": job.model_dump(mode="json"),
           "scenario": scenario, "sample_time_s": plant.Ts, **extra,
           "load_average": list(load), "cpu_count": os.cpu_count(), "runs": records}
    atomic_write_text(out / "results.json", json.dumps(_clean(doc), indent=1, allow_nan=False))
    return tuple(load)


def write_trajectory(out: Path, job: JobSpec, plant: Any, label: str,
                     tr: dict[str, Any]) -> str:
    """The closed-loop states of one run as ``trajectory_<label>.parquet`` in ``out``
    (atomic): ``t`` and ``x:<state>`` columns with ``estune-trace`` metadata, the layout of a
    stored run trace (store/traces.py), so the service stores it as the run's trace (Rerun
    recording; 3-D replay for vehicle models). Returns the file name."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from estune.files import atomic_path

    names = [v.name for v in plant.states]
    cols: dict[str, Any] = {"t": np.asarray(tr["t"], dtype=float)}
    cols.update({f"x:{n}": np.asarray(tr["X"][:, j], dtype=float)
                 for j, n in enumerate(names)})
    meta = {"estimator": "control", "label": label, "dataset": "closed loop",
            "model": plant.name, "job": job.job, "units": {}, "state_names": [],
            "truth_names": names, "output_names": [], "input_names": []}
    table = pa.table(cols).replace_schema_metadata({"estune-trace": json.dumps(meta)})
    name = f"trajectory_{slug(label)}.parquet"
    with atomic_path(out / name) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return name


def write_recording(out: Path, job: JobSpec, runs: dict[str, dict[str, Any]],
                    references: dict[str, np.ndarray] | None = None,
                    path: dict[str, Any] | None = None) -> str:
    """Write ``control.rrd`` (see ``control.recording``) and return its file name."""
    from estune.control.recording import control_recording

    data = control_recording(job.job, runs, references, path)
    tmp = out / ".control.rrd.tmp"
    tmp.write_bytes(data)
    tmp.replace(out / "control.rrd")
    return "control.rrd"
