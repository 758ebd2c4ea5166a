"""Named columns to a ``Dataset``: the column mapping (``ColumnMapping``: which column is time
and which are inputs, outputs and truth), its file, and ``build_dataset`` (checks, non-finite
handling, resampling onto a uniform grid). The loaders (``data/loaders/``) build through it;
``data/importer.py`` dispatches a file to its loader."""

from __future__ import annotations

import json
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from estune.data.resample import is_uniform, resample, uniform_grid
from estune.data.schema import Dataset, DatasetError, DatasetImportError

#: default size limit of an imported file (the service passes its own, smaller one)
DEFAULT_MAX_BYTES = 512 * 1024 * 1024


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
