"""The Dataset type: one record on a uniform time grid, stored as Parquet.

Columns are ``t``, ``u:<name>`` for inputs, ``z:<name>`` for measured outputs and ``x:<name>``
for the optional ground-truth states. Units, provenance and free metadata travel in the Parquet
schema metadata under the key ``estune``.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

FORMAT_VERSION = 1


class DatasetError(ValueError):
    """A dataset that cannot be built or read; the message names the offending field."""


class DatasetImportError(DatasetError):
    """A file or mapping that cannot be imported; the message names the field or column."""


@dataclass
class Dataset:
    name: str
    t: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    input_names: list[str]
    output_names: list[str]
    X: np.ndarray | None = None
    state_names: list[str] = field(default_factory=list)
    units: dict[str, str] = field(default_factory=dict)
    #: source, licence, url, generator command, model, noise, seed, ...
    provenance: dict[str, Any] = field(default_factory=dict)
    #: anything else a loader wants to keep (e.g. the OCV fit of a battery cell)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.U = _as_2d(self.U, len(self.t), "U")
        self.Z = _as_2d(self.Z, len(self.t), "Z")
        if self.X is not None:
            self.X = _as_2d(self.X, len(self.t), "X")
        self.validate()

    # ---- checks -----------------------------------------------------------------------------
    def validate(self) -> None:
        T = len(self.t)
        if T < 2:
            raise DatasetError("t: a dataset needs at least 2 samples")
        if not np.all(np.isfinite(self.t)):
            raise DatasetError("t: contains NaN or Inf")
        dt = np.diff(self.t)
        if np.any(dt <= 0):
            raise DatasetError("t: time must be strictly increasing")
        if np.max(np.abs(dt - dt.mean())) > 1e-6 * max(1.0, abs(dt.mean())):
            raise DatasetError("t: the time grid is not uniform (resample on import)")
        if self.U.shape[1] != len(self.input_names):
            raise DatasetError(
                f"input_names: {len(self.input_names)} names for {self.U.shape[1]} input columns")
        if self.Z.shape[1] != len(self.output_names):
            raise DatasetError(
                f"output_names: {len(self.output_names)} names for {self.Z.shape[1]} outputs")
        if self.X is not None and self.X.shape[1] != len(self.state_names):
            raise DatasetError(
                f"state_names: {len(self.state_names)} names for {self.X.shape[1]} state columns")
        if not np.all(np.isfinite(self.U)):
            raise DatasetError("U: inputs contain NaN or Inf")

    # ---- properties -------------------------------------------------------------------------
    @property
    def T(self) -> int:
        return len(self.t)

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    @property
    def has_truth(self) -> bool:
        return self.X is not None

    def slice(self, start: int = 0, stop: int | None = None, name: str | None = None) -> Dataset:
        s = slice(start, stop)
        return Dataset(
            name=name or self.name, t=self.t[s], U=self.U[s], Z=self.Z[s],
            X=None if self.X is None else self.X[s], input_names=list(self.input_names),
            output_names=list(self.output_names), state_names=list(self.state_names),
            units=dict(self.units), provenance=dict(self.provenance), meta=dict(self.meta))

    def checksum(self) -> str:
        """SHA-256 of the numeric content (grid, inputs, outputs, truth), independent of I/O."""
        h = hashlib.sha256()
        for a in (self.t, self.U, self.Z) + (() if self.X is None else (self.X,)):
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
        for names in (self.input_names, self.output_names, self.state_names):
            h.update(json.dumps(names).encode())
        return h.hexdigest()

    def summary(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "samples": self.T,
            "dt": self.dt,
            "duration_s": float(self.t[-1] - self.t[0]),
            "inputs": [{"name": n, "unit": self.units.get(n, "")} for n in self.input_names],
            "outputs": [{"name": n, "unit": self.units.get(n, "")} for n in self.output_names],
            "states": [{"name": n, "unit": self.units.get(n, "")} for n in self.state_names],
            "has_truth": self.has_truth,
            "provenance": self.provenance,
            "checksum": self.checksum(),
        }

    # ---- Parquet ----------------------------------------------------------------------------
    def to_table(self) -> Any:
        import pyarrow as pa

        cols: dict[str, np.ndarray] = {"t": self.t}
        cols.update({f"u:{n}": self.U[:, i] for i, n in enumerate(self.input_names)})
        cols.update({f"z:{n}": self.Z[:, i] for i, n in enumerate(self.output_names)})
        if self.X is not None:
            cols.update({f"x:{n}": self.X[:, i] for i, n in enumerate(self.state_names)})
        meta = {"format": FORMAT_VERSION, "name": self.name, "units": self.units,
                "provenance": self.provenance, "meta": self.meta,
                "input_names": self.input_names, "output_names": self.output_names,
                "state_names": self.state_names}
        table = pa.table(cols)
        return table.replace_schema_metadata({"estune": json.dumps(meta, default=_json_default)})

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write atomically (temp file + rename) so a reader never sees half a file."""
        import pyarrow.parquet as pq

        from estune.files import atomic_path

        path = Path(path)
        with atomic_path(path) as tmp:
            pq.write_table(self.to_table(), tmp, compression="zstd")
        return path

    @classmethod
    def from_parquet(cls, path: str | os.PathLike[str]) -> Dataset:
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except Exception as exc:  # pyarrow raises many types for unreadable files
            # the file's name only: messages reach API clients, server paths must not
            why = str(exc).replace(str(path), Path(path).name)
            raise DatasetError(f"file: cannot read Parquet file {Path(path).name}: {why}") \
                from exc
        raw = (table.schema.metadata or {}).get(b"estune")
        if raw is None:
            raise DatasetError(
                f"file: {Path(path).name} is not an estune dataset (no 'estune' metadata)")
        meta = json.loads(raw)
        data = {c: table.column(c).to_numpy() for c in table.column_names}

        def stack(prefix: str, names: list[str]) -> np.ndarray:
            if not names:
                return np.zeros((len(data["t"]), 0))
            return np.column_stack([data[f"{prefix}:{n}"] for n in names])

        X = stack("x", meta["state_names"]) if meta["state_names"] else None
        return cls(name=meta["name"], t=data["t"], U=stack("u", meta["input_names"]),
                   Z=stack("z", meta["output_names"]), X=X,
                   input_names=meta["input_names"], output_names=meta["output_names"],
                   state_names=meta["state_names"], units=meta.get("units", {}),
                   provenance=meta.get("provenance", {}), meta=meta.get("meta", {}))


def _as_2d(a: Any, T: int, field_name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1) if arr.size == T else arr.reshape(T, -1)
    if arr.ndim != 2 or arr.shape[0] != T:
        raise DatasetError(f"{field_name}: expected {T} rows, got shape {arr.shape}")
    return arr


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o)}")
