"""Imports of user files into the registry, with validation and clear errors.

``import_file(path, name, format=..., mapping=...)`` reads a CSV, Parquet or MATLAB v5 file (or
a NASA random-walk cell, a tyre test or a Bucknell log), checks it, resamples it onto a uniform
grid and saves it atomically. Every problem with the file or the mapping raises
``DatasetImportError`` whose message starts with the field or column at fault; nothing is
written unless the whole import succeeds.
"""

from __future__ import annotations

import json
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from estune.data.resample import is_uniform, resample, uniform_grid
from estune.data.schema import Dataset, DatasetError

FORMATS = ("nasa-rw", "bucknell", "tyre-ttc", "csv", "parquet", "mat")
#: default size limit of an imported file (the service passes its own, smaller one)
DEFAULT_MAX_BYTES = 512 * 1024 * 1024


class DatasetImportError(DatasetError):
    """A file or mapping that cannot be imported; the message names the field or column."""


#: short alias used by callers that mirror the builtin name
ImportError_ = DatasetImportError


class ColumnMapping(BaseModel):
    """Which file column is time and which are inputs, outputs and truth.

    ``inputs``/``outputs``/``truth`` are either a list of column names (the channel keeps the
    column's name) or ``{channel: column}``. They are separate namespaces: truth for a state
    may share an output's name (the EV's measured and true ``v``). ``model`` names a
    registered model the mapping is checked against (and whose channel names fill roles left
    empty); ``model_params`` are parameters that travel with the dataset
    (``data/mapping_model.py``).
    """

    model_config = ConfigDict(extra="forbid")

    time: str = Field(default="t", description="name of the time column")
    time_scale: float = Field(default=1.0, gt=0,
                              description="factor turning the time column into s")
    inputs: list[str] | dict[str, str] = Field(default_factory=list)
    outputs: list[str] | dict[str, str] = Field(default_factory=list)
    truth: list[str] | dict[str, str] = Field(default_factory=list)
    units: dict[str, str] = Field(default_factory=dict, description="unit of each channel")
    dt: float | None = Field(default=None, gt=0, description="grid step [s]; default: median step")
    resample: dict[str, Literal["linear", "mean"]] = Field(
        default_factory=dict, description="per-channel resampling rule (default linear)")
    nonfinite: Literal["reject", "interpolate"] = Field(
        default="reject",
        description="NaN/Inf in a channel: reject the file or interpolate in time")
    model: str | None = Field(default=None, description="registered model the mapping is "
                              "checked against; its channel names fill empty roles")
    model_params: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="parameters carried by the dataset, per model name")

    @field_validator("inputs", "outputs", "truth")
    @classmethod
    def _names_ok(cls, v: list[str] | dict[str, str]) -> list[str] | dict[str, str]:
        names = list(v) if isinstance(v, dict) else v
        dup = next((n for i, n in enumerate(names) if n in names[:i]), None)
        if dup is not None:
            raise ValueError(f"channel {dup!r} is named twice")
        return v

    def pairs(self, role: str) -> list[tuple[str, str]]:
        """``(channel, column)`` pairs of ``inputs``, ``outputs`` or ``truth``."""
        v = getattr(self, role)
        return list(v.items()) if isinstance(v, dict) else [(c, c) for c in v]


def parse_mapping(raw: ColumnMapping | MappingABC[str, Any] | None) -> ColumnMapping:
    """Validate a mapping given as a model or a dict; errors name the mapping field."""
    if raw is None:
        return ColumnMapping()
    if isinstance(raw, ColumnMapping):
        return raw
    try:
        return ColumnMapping.model_validate(dict(raw))
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        raise DatasetImportError(f"mapping.{loc}: {err['msg']}") from None
    except (TypeError, ValueError) as exc:
        raise DatasetImportError(f"mapping: {exc}") from None


def load_mapping_file(path: str | Path) -> dict[str, Any]:
    """Read a mapping (or selection) file: JSON, or YAML if the name ends in .yaml/.yml."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise DatasetImportError(f"mapping: cannot read {p}: {exc.strerror}") from None
    try:
        if p.suffix.lower() in (".yaml", ".yml"):
            from estune.yamlio import load

            data = load(text, p.name)
        else:
            data = json.loads(text)
    except Exception as exc:  # yaml and json raise their own error types
        raise DatasetImportError(f"mapping: {p.name} is not valid JSON/YAML: {exc}") from None
    if not isinstance(data, dict):
        raise DatasetImportError(f"mapping: {p.name} must hold an object (key: value pairs)")
    return data


def check_file(path: str | Path, max_bytes: int = DEFAULT_MAX_BYTES) -> Path:
    """The file exists, is a regular file and is not over the size limit."""
    p = Path(path)
    if not p.is_file():
        raise DatasetImportError(f"file: {p} does not exist or is not a file")
    size = p.stat().st_size
    if size > max_bytes:
        raise DatasetImportError(
            f"file: {p.name} is {size} bytes, over the size limit of {max_bytes} bytes")
    if size == 0:
        raise DatasetImportError(f"file: {p.name} is empty")
    return p


# ---- validation of a column table -----------------------------------------------------------
def _fill_nonfinite(t: np.ndarray, y: np.ndarray, column: str) -> np.ndarray:
    ok = np.isfinite(y)
    if not ok.any():
        raise DatasetImportError(f"column {column!r}: has no finite values")
    if ok.all():
        return y
    return np.interp(t, t[ok], y[ok])


def _numeric(columns: MappingABC[str, Any], column: str, role: str) -> np.ndarray:
    if column not in columns:
        avail = ", ".join(sorted(map(str, columns))[:20])
        raise DatasetImportError(
            f"mapping.{role}: column {column!r} not found in the file (columns: {avail})")
    try:
        a = np.asarray(columns[column], dtype=float)
    except (TypeError, ValueError):
        raise DatasetImportError(f"column {column!r}: not numeric") from None
    if a.ndim != 1:
        a = a.reshape(-1) if a.size == max(a.shape, default=0) else a
    if a.ndim != 1:
        raise DatasetImportError(f"column {column!r}: expected a vector, got shape {a.shape}")
    return a


def check_time(t: np.ndarray, column: str) -> None:
    """Time must be finite and strictly increasing; errors name the first bad row."""
    if len(t) < 2:
        raise DatasetImportError(f"column {column!r}: need at least 2 samples, got {len(t)}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DatasetImportError(f"column {column!r}: NaN/Inf time at row {bad[0]}")
    d = np.diff(t)
    dup = np.flatnonzero(d == 0)
    if dup.size:
        raise DatasetImportError(
            f"column {column!r}: duplicate time {float(t[dup[0]]):g} at rows {dup[0]} and "
            f"{dup[0] + 1}")
    back = np.flatnonzero(d < 0)
    if back.size:
        raise DatasetImportError(
            f"column {column!r}: time is not increasing at row {back[0] + 1} "
            f"({float(t[back[0]]):g} then {float(t[back[0] + 1]):g})")


def build_dataset(columns: MappingABC[str, Any], mapping: ColumnMapping | dict[str, Any] | None,
                  name: str, *, provenance: dict[str, Any] | None = None,
                  meta: dict[str, Any] | None = None,
                  nonfinite: Literal["reject", "interpolate"] | None = None) -> Dataset:
    """Turn named columns into a validated ``Dataset`` on a uniform grid."""
    m = parse_mapping(mapping)
    policy = nonfinite or m.nonfinite
    carried: dict[str, dict[str, Any]] = {}
    if m.model_params or m.model:
        from estune.data.mapping_model import apply_model, validate_model_params

        carried = validate_model_params(m.model_params)
        if m.model:
            m = apply_model(m, columns, carried.get(m.model))
    if not m.inputs and not m.outputs:
        raise DatasetImportError("mapping.outputs: name at least one input or output column")
    t = _numeric(columns, m.time, "time") * m.time_scale
    check_time(t, m.time)
    chans: dict[str, list[tuple[str, np.ndarray]]] = {}
    for role in ("inputs", "outputs", "truth"):
        chans[role] = []
        for chan, col in m.pairs(role):
            y = _numeric(columns, col, role)
            if len(y) != len(t):
                raise DatasetImportError(
                    f"column {col!r}: {len(y)} values, but time column {m.time!r} has {len(t)}")
            bad = np.flatnonzero(~np.isfinite(y))
            if bad.size:
                if policy == "reject":
                    raise DatasetImportError(
                        f"column {col!r}: {bad.size} NaN/Inf value(s), first at row {bad[0]} "
                        "(use nonfinite='interpolate' to fill them from their neighbours)")
                y = _fill_nonfinite(t, y, col)
            chans[role].append((chan, y))

    resampled_from = None
    from estune.data import limits as size_limits

    size_limits.check_samples(len(t), f"column {m.time!r}")
    if not is_uniform(t):
        dt = m.dt or float(np.median(np.diff(t)))
        grid = uniform_grid(float(t[0]), float(t[-1]), dt)
        if len(grid) < 2:
            raise DatasetImportError(f"mapping.dt: {dt} s leaves fewer than 2 samples")
        resampled_from = {"samples": len(t), "median_dt": float(np.median(np.diff(t)))}

        def rs(pairs: list[tuple[str, np.ndarray]]) -> list[tuple[str, np.ndarray]]:
            return [(c, resample(t, y, grid, m.resample.get(c, "linear"))[:, 0]) for c, y in pairs]

        chans = {r: rs(p) for r, p in chans.items()}
        t = grid
    elif m.dt is not None and abs(m.dt - (t[1] - t[0])) > 1e-9 * m.dt:
        grid = uniform_grid(float(t[0]), float(t[-1]), m.dt)
        chans = {r: [(c, resample(t, y, grid, m.resample.get(c, "linear"))[:, 0]) for c, y in p]
                 for r, p in chans.items()}
        resampled_from = {"samples": len(t), "median_dt": float(t[1] - t[0])}
        t = grid

    def stack(pairs: list[tuple[str, np.ndarray]]) -> np.ndarray:
        return np.column_stack([y for _, y in pairs]) if pairs else np.zeros((len(t), 0))

    units = {"t": "s", **m.units}
    md = dict(meta or {})
    md["mapping"] = m.model_dump()
    if carried:
        md["model_params"] = {**md.get("model_params", {}), **carried}
    if resampled_from:
        md["resampled_from"] = resampled_from
    try:
        return Dataset(
            name=name, t=t, U=stack(chans["inputs"]), Z=stack(chans["outputs"]),
            X=stack(chans["truth"]) if chans["truth"] else None,
            input_names=[c for c, _ in chans["inputs"]],
            output_names=[c for c, _ in chans["outputs"]],
            state_names=[c for c, _ in chans["truth"]],
            units=units, provenance=dict(provenance or {}), meta=md)
    except DatasetImportError:
        raise
    except DatasetError as exc:
        raise DatasetImportError(str(exc)) from None


# ---- the dispatcher -------------------------------------------------------------------------
def guess_format(path: Path) -> str:
    """Format from the file name (``.mat`` files are looked into: NASA cell, tyre test or
    plain MAT)."""
    n = path.name.lower()
    if n.endswith((".csv", ".csv.gz", ".txt", ".tsv")):
        return "csv"
    if n.endswith((".parquet", ".pq")):
        return "parquet"
    if n.endswith((".rda", ".rdata")):
        return "nasa-rw"
    if n.endswith(".mat"):
        from estune.data.loaders.tabular import mat_variable_names

        names = mat_variable_names(path)
        if "data" in names and len(names) <= 3:
            return "nasa-rw"
        if {"SA", "FZ", "FY"} <= set(names):
            return "tyre-ttc"
        return "mat"
    raise DatasetImportError(
        f"format: cannot tell the format of {path.name}; pass one of {', '.join(FORMATS)}")


def read_file(path: str | Path, name: str, format: str | None = None,
              mapping: dict[str, Any] | ColumnMapping | None = None, *,
              nonfinite: Literal["reject", "interpolate"] | None = None,
              max_bytes: int = DEFAULT_MAX_BYTES, source_name: str | None = None,
              limits: Any = None) -> Dataset:
    """Read and validate a file into a ``Dataset`` without storing it, within ``limits``
    (``data.limits.ImportLimits``; None: the library's defaults): a file that would expand past
    them raises ``limits.ImportTooLargeError`` before it is parsed."""
    from estune.data import limits as size_limits

    with size_limits.applied(limits):
        size_limits.check_file(check_file(path, max_bytes))
        ds = _read_file(path, name, format, mapping, nonfinite=nonfinite, max_bytes=max_bytes,
                        source_name=source_name)
        size_limits.check_dataset(ds)
    return ds


def _read_file(path: str | Path, name: str, format: str | None = None,
               mapping: dict[str, Any] | ColumnMapping | None = None, *,
               nonfinite: Literal["reject", "interpolate"] | None = None,
               max_bytes: int = DEFAULT_MAX_BYTES, source_name: str | None = None) -> Dataset:
    """Read and validate a file into a ``Dataset`` without storing it.

    ``mapping`` is a column mapping for csv/parquet/mat/bucknell, a selection spec for
    nasa-rw (see ``loaders.nasa_rw.Selection``) or tyre options for tyre-ttc.
    ``source_name`` is the original file name (uploads arrive as temporary files).
    """
    from estune.data.registry import validate_name

    validate_name(name)
    p = check_file(path, max_bytes)
    fmt = format or guess_format(p)
    if fmt not in FORMATS:
        raise DatasetImportError(f"format: {fmt!r} is not one of {', '.join(FORMATS)}")
    # loaders of known sources name the source themselves; a plain table is the user's
    prov: dict[str, Any] = {"file": source_name or p.name, "format": fmt}
    try:
        if fmt in ("csv", "parquet", "mat"):
            from estune.data.loaders.tabular import load_tabular

            return load_tabular(p, fmt, mapping, name, provenance={"source": "user import",
                                                                   **prov},
                                nonfinite=nonfinite)
        if fmt == "nasa-rw":
            from estune.data.loaders.nasa_rw import load_extract

            return load_extract(p, dict(mapping or {}), name, provenance=prov)
        if fmt == "tyre-ttc":
            from estune.data.loaders.tyre_test import load_tyre_dataset

            return load_tyre_dataset(p, name, provenance=prov)
        from estune.data.loaders.bucknell import load_bucknell

        if isinstance(mapping, ColumnMapping):
            raise DatasetImportError("mapping: a Bucknell log takes a Bucknell mapping "
                                     "(columns, scale, clipping), not a column mapping")
        return load_bucknell(p, name, mapping, provenance=prov, nonfinite=nonfinite)
    except DatasetImportError:
        raise
    except DatasetError as exc:
        raise DatasetImportError(str(exc)) from None


def import_file(path: str | Path, name: str, format: str | None = None,
                mapping: dict[str, Any] | ColumnMapping | None = None, *,
                nonfinite: Literal["reject", "interpolate"] | None = None,
                max_bytes: int = DEFAULT_MAX_BYTES, overwrite: bool = False,
                source_name: str | None = None, limits: Any = None,
                licence: str | None = None) -> Dataset:
    """Read, validate and store a file as dataset ``name``; nothing is stored on failure.
    ``licence`` (the data's terms of use, e.g. "CC-BY-4.0") is kept in the provenance."""
    from estune.data.registry import DatasetExistsError, dataset_exists, save_dataset

    if not overwrite and dataset_exists(name):
        raise DatasetExistsError(f"name: a dataset called {name!r} exists (use overwrite)")
    ds = read_file(path, name, format, mapping, nonfinite=nonfinite, max_bytes=max_bytes,
                   source_name=source_name, limits=limits)
    if licence and licence.strip():
        ds.provenance["licence"] = licence.strip()
    save_dataset(ds, overwrite=overwrite)
    return ds
