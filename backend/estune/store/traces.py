"""A run's trace as a self-contained Parquet artifact: time, inputs, measurements, truth and
the estimator's outputs, so recordings and plots never need the (possibly simulated) dataset
again. Columns: ``t``, ``u:<n>``, ``z:<n>``, ``x:<n>`` (truth), ``xhat:<n>``, ``xstd:<n>``,
``innov:<n>``, ``resid:<n>``, ``nis``, ``status``, ``sample_time_s``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .artifacts import ArtifactStore


def trace_table(ds: Any, trace: Any) -> Any:
    import pyarrow as pa

    cols: dict[str, np.ndarray] = {"t": np.asarray(ds.t, dtype=float)}
    cols.update({f"u:{n}": ds.U[:, i] for i, n in enumerate(ds.input_names)})
    cols.update({f"z:{n}": ds.Z[:, i] for i, n in enumerate(ds.output_names)})
    if ds.X is not None:
        cols.update({f"x:{n}": ds.X[:, i] for i, n in enumerate(ds.state_names)})
    for i, n in enumerate(trace.state_names):
        cols[f"xhat:{n}"] = trace.x_hat[:, i]
        if trace.x_std is not None:
            cols[f"xstd:{n}"] = trace.x_std[:, i]
    for j, n in enumerate(ds.output_names):
        if trace.innovations is not None and j < trace.innovations.shape[1]:
            cols[f"innov:{n}"] = trace.innovations[:, j]
        if trace.residuals is not None and j < trace.residuals.shape[1]:
            cols[f"resid:{n}"] = trace.residuals[:, j]
    for key in ("nis", "sample_time_s", "iterations"):
        v = getattr(trace, key, None)
        if v is not None:
            cols[key] = np.asarray(v, dtype=float)
    if trace.status is not None:
        cols["status"] = np.asarray(trace.status, dtype=np.int64)
    meta = {"estimator": trace.estimator, "dataset": ds.name, "units": ds.units,
            "state_names": list(trace.state_names), "output_names": list(ds.output_names),
            "input_names": list(ds.input_names), "truth_names": list(ds.state_names)}
    table = pa.table(cols)
    return table.replace_schema_metadata({"estune-trace": json.dumps(meta, default=str)})


def write_trace(store: ArtifactStore, rel: str, ds: Any, trace: Any) -> str:
    import pyarrow.parquet as pq

    table = trace_table(ds, trace)
    return store.write_with(rel, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def read_trace(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(columns, metadata) of a stored trace."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(b"estune-trace", b"{}"))
    return {c: table.column(c).to_numpy() for c in table.column_names}, meta


def from_columns(cols: dict[str, np.ndarray], meta: dict[str, Any]) -> tuple[Any, Any]:
    """(dataset-like, trace-like) views of stored columns, shaped like the objects that
    produced them, so one downsampling/recording code path serves live and stored runs."""
    from types import SimpleNamespace

    def block(prefix: str, names: list[str]) -> np.ndarray | None:
        have = [n for n in names if f"{prefix}:{n}" in cols]
        if not have or len(have) != len(names):
            return None
        return np.column_stack([cols[f"{prefix}:{n}"] for n in names])

    states = list(meta.get("state_names", []))
    outputs = list(meta.get("output_names", []))
    truth = list(meta.get("truth_names", []))
    t = cols["t"]
    ds = SimpleNamespace(name=meta.get("dataset", ""), t=t, T=len(t), units=meta.get("units", {}),
                         input_names=list(meta.get("input_names", [])), output_names=outputs,
                         state_names=truth, X=block("x", truth) if truth else None,
                         Z=block("z", outputs) if outputs else np.zeros((len(t), 0)),
                         U=block("u", list(meta.get("input_names", []))))
    tr = SimpleNamespace(estimator=meta.get("estimator", ""), state_names=states,
                         x_hat=block("xhat", states), x_std=block("xstd", states),
                         innovations=block("innov", outputs), residuals=block("resid", outputs),
                         nis=cols.get("nis"), status=cols.get("status"),
                         sample_time_s=cols.get("sample_time_s"))
    return ds, tr
