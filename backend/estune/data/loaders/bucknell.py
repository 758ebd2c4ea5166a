"""Bucknell University experimental EV logs (Beal & Brennan 2021; Beal & Boyd 2019).

No copy of the Bucknell data could be obtained for this project: the loader is written to the
channels the thesis used, and tested on synthetic logs and on a simulated stand-in.

* ``PRESET``: the column mapping for the thesis's channels — four wheel-encoder speeds
  (``omega1..omega4`` [rad/s], 1–2 front, 3–4 rear), longitudinal speed ``v`` [m/s] (GPS/IMU),
  rear motor currents ``i3``, ``i4`` [A] (front wheels unpowered: ``i1 = i2 = 0``), sampled at
  0.002 s. A log with other column names is loaded with a mapping that names them, e.g.
  ``{"columns": {"time": "Time_s", "v": "U_gps", "omega3": "w_RL", ...},
  "scale": {"omega3": 0.10472}}`` (rpm → rad/s).
* The straight-line clipping rule of the thesis: keep samples with ``v > v_min`` (0) and a
  non-zero rear current (``|i3| + |i4| > i_min``, optionally ``|steer| <= steer_max`` when the
  log has a steering channel); the dataset is the longest contiguous run of kept samples
  (``segment`` selects another one).
* ``simulated_standin()``: a dataset with the same channels made by the EV model (SPEC
  Table 8.1) through the ``ev-friction`` simulator, named ``bucknell-ev-simulated`` and
  marked as simulated in its provenance. It is not Bucknell data.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from estune.data.columns import ColumnMapping, build_dataset
from estune.data.schema import Dataset, DatasetImportError

CHANNELS = ("time", "v", "omega1", "omega2", "omega3", "omega4", "i3", "i4")
UNITS = {"v": "m/s", "omega1": "rad/s", "omega2": "rad/s", "omega3": "rad/s",
         "omega4": "rad/s", "i1": "A", "i2": "A", "i3": "A", "i4": "A"}
STANDIN_NAME = "bucknell-ev-simulated"


class BucknellMapping(BaseModel):
    """Column names of a Bucknell log and the clipping rule."""

    model_config = ConfigDict(extra="forbid")

    columns: dict[str, str] = Field(default_factory=dict,
                                    description="channel -> column; default: the channel name")
    steer: str | None = Field(default=None, description="steering-angle column, if logged")
    scale: dict[str, float] = Field(default_factory=dict, description="unit factors")
    dt: float = Field(default=0.002, gt=0, description="grid step [s]")
    v_min: float = Field(default=0.0, ge=0, description="keep v > v_min [m/s]")
    i_min: float = Field(default=0.0, ge=0, description="keep |i3| + |i4| > i_min [A]")
    steer_max: float | None = Field(default=None, gt=0, description="keep |steer| <= this")
    min_samples: int = Field(default=50, ge=2)
    segment: Literal["longest"] | int = "longest"
    nonfinite: Literal["reject", "interpolate"] = "reject"


PRESET = BucknellMapping()


def parse_bucknell_mapping(raw: dict[str, Any] | BucknellMapping | None) -> BucknellMapping:
    if isinstance(raw, BucknellMapping):
        return raw
    try:
        m = BucknellMapping.model_validate(dict(raw or {}))
    except ValidationError as exc:
        err = exc.errors()[0]
        raise DatasetImportError(
            f"mapping.{'.'.join(str(p) for p in err['loc'])}: {err['msg']}") from None
    unknown = set(m.columns) - set(CHANNELS)
    if unknown:
        raise DatasetImportError(f"mapping.columns: unknown channel(s) {sorted(unknown)}; "
                                 f"channels are {', '.join(CHANNELS)}")
    return m


def clip_segments(v: np.ndarray, i3: np.ndarray, i4: np.ndarray, *, v_min: float = 0.0,
                  i_min: float = 0.0, steer: np.ndarray | None = None,
                  steer_max: float | None = None, min_samples: int = 2) -> list[tuple[int, int]]:
    """``(start, stop)`` of every run of samples with v > v_min and |i3| + |i4| > i_min
    (and |steer| <= steer_max), at least ``min_samples`` long, in order."""
    keep = (v > v_min) & (np.abs(i3) + np.abs(i4) > i_min)
    if steer is not None and steer_max is not None:
        keep &= np.abs(steer) <= steer_max
    edges = np.diff(np.r_[0, keep.astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True) if b - a >= min_samples]


def dataset_from_columns(cols: dict[str, np.ndarray], name: str,
                         mapping: dict[str, Any] | BucknellMapping | None = None,
                         provenance: dict[str, Any] | None = None,
                         nonfinite: Literal["reject", "interpolate"] | None = None) -> Dataset:
    """Apply the preset (or ``mapping``), the clipping rule, and build the EV dataset."""
    m = parse_bucknell_mapping(mapping)
    colname = {c: m.columns.get(c, c) for c in CHANNELS}
    data: dict[str, np.ndarray] = {}
    for ch, col in colname.items():
        if col not in cols:
            raise DatasetImportError(
                f"mapping.columns: column {col!r} for channel {ch!r} not found in the file "
                f"(columns: {', '.join(sorted(cols)[:20])})")
        try:
            data[ch] = np.asarray(cols[col], dtype=float) * m.scale.get(ch, 1.0)
        except (TypeError, ValueError):
            raise DatasetImportError(f"column {col!r}: not numeric") from None
    steer = None
    if m.steer is not None:
        if m.steer not in cols:
            raise DatasetImportError(f"mapping.steer: column {m.steer!r} not found in the file")
        steer = np.asarray(cols[m.steer], dtype=float)
    n = len(data["time"])
    for ch, arr in data.items():
        if len(arr) != n:
            raise DatasetImportError(f"column {colname[ch]!r}: {len(arr)} values, time has {n}")
    with np.errstate(invalid="ignore"):
        segs = clip_segments(np.nan_to_num(data["v"], nan=-1.0), np.nan_to_num(data["i3"]),
                             np.nan_to_num(data["i4"]), v_min=m.v_min, i_min=m.i_min,
                             steer=steer, steer_max=m.steer_max, min_samples=m.min_samples)
    if not segs:
        raise DatasetImportError(
            f"clipping: no run of at least {m.min_samples} samples with v > {m.v_min} m/s and "
            "non-zero rear current")
    if m.segment == "longest":
        k = int(np.argmax([b - a for a, b in segs]))
    else:
        if not 0 <= m.segment < len(segs):
            raise DatasetImportError(f"mapping.segment: {m.segment} out of range "
                                     f"(0..{len(segs) - 1})")
        k = m.segment
    a, b = segs[k]
    sub = {ch: x[a:b] for ch, x in data.items()}
    sub["zero"] = np.zeros(b - a)
    tab = {"time": "time", "inputs": {"i1": "zero", "i2": "zero", "i3": "i3", "i4": "i4"},
           "outputs": {c: c for c in ("v", "omega1", "omega2", "omega3", "omega4")},
           "units": dict(UNITS), "dt": m.dt, "nonfinite": nonfinite or m.nonfinite}
    meta = {"clipping": {"rule": f"v > {m.v_min} m/s and |i3|+|i4| > {m.i_min} A"
                         + (f" and |steer| <= {m.steer_max}" if m.steer_max else ""),
                         "segments": segs, "used": k, "samples_in_file": n,
                         "t_start_s": float(data["time"][a])}}
    ds = build_dataset(sub, tab, name, provenance=provenance, meta=meta)
    ds.t = ds.t - ds.t[0]
    return ds


def load_bucknell(path: str | Path, name: str,
                  mapping: dict[str, Any] | BucknellMapping | None = None, *,
                  fmt: str = "bucknell", provenance: dict[str, Any] | None = None,
                  nonfinite: Literal["reject", "interpolate"] | None = None) -> Dataset:
    """Loader of bucknell (``data.loaders``): read a Bucknell log (CSV, Parquet or MAT v5)
    with the preset or ``mapping``."""
    from estune.data.loaders.tabular import read_columns

    if isinstance(mapping, ColumnMapping):
        raise DatasetImportError("mapping: a Bucknell log takes a Bucknell mapping "
                                 "(columns, scale, clipping), not a column mapping")

    p = Path(path)
    n = p.name.lower()
    fmt = "mat" if n.endswith(".mat") else "parquet" if n.endswith((".parquet", ".pq")) \
        else "csv"
    prov = {"source": "Bucknell University experimental EV log", **(provenance or {})}
    return dataset_from_columns(read_columns(p, fmt), name, mapping, prov, nonfinite)


def simulated_standin(seed: int = 0, noise: float = 0.01, duration: float = 10.0,
                      **options: Any) -> Dataset:
    """``bucknell-ev-simulated``: the EV model (SPEC Table 8.1) on Bucknell-like rear currents,
    friction ramping dry → wet, noise on v only — made by the ``ev-friction`` simulator. It has
    the Bucknell channels and true states, and is **simulated, not measured**."""
    from estune.data.simulate import simulate

    ds = simulate("ev-friction", seed=seed, noise=noise, duration=duration, **options)
    ds.name = STANDIN_NAME
    ds.provenance = {**ds.provenance, "standin_for": "Bucknell University experimental EV "
                     "(no public copy could be obtained)",
                     "note": "SIMULATED stand-in with the Bucknell channels; not real data"}
    ds.meta = {**ds.meta, "channels_as_bucknell": {"v": "longitudinal speed",
               "omega1..4": "wheel-encoder speeds", "i3, i4": "rear motor currents"}}
    return ds
