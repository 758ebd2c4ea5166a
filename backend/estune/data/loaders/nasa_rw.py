"""NASA PCoE Randomized Battery Usage cells (``RWxx.mat`` layout or the original ``.Rda``).

A cell record is a list of steps (comment, type C/D/R, date, and per-sample time, relative
time, voltage, current (discharge > 0), temperature), sampled non-uniformly (1 s in pulses,
10–60 s in rests and charges). This module gives:

* ``load_record(path)``: the steps, concatenated into flat arrays (cached per file);
* ``step_table(rec)``: one row per step, filterable by comment;
* ``capacity_table(rec)``: charge delivered by each "reference discharge" (1 A to 3.2 V);
* ``coulomb_soc(rec)``: a Coulomb-counting SOC on the raw samples, anchored at SOC = 1 at the
  end of every full charge or rest at >= 4.19 V, and normalised by the capacity of the
  nearest reference discharges (interpolated in time);
* ``ocv_points(rec)`` / ``fit_record_ocv(rec)``: rest-end voltages of the pulsed-load tests
  (10 min at 1 A, 20 min rest, down to 3.2 V), SOC counted within each test and normalised
  by the charge that test delivered, and an OCV(SOC) polynomial fitted to them (or, where a
  cell has low-current discharges, the voltage along them: ``low_current_points``);
* ``extract(rec, selection)``: a uniform-grid ``Dataset`` (input ``i`` [A], output ``U_t``
  [V], truth ``SOC`` [-] as the only state column) for a selection such as
  ``{"start_step": 37, "hours": 9, "dt": 10}``; current is averaged over each sample
  interval (charge is conserved), voltage and SOC are interpolated.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from estune.data.ocv import fit_ocv
from estune.data.resample import resample_linear, resample_mean, running_integral, uniform_grid
from estune.data.schema import Dataset, DatasetImportError

FULL_CHARGE_V = 4.19
LICENCE = ("NASA Ames Prognostics Center of Excellence, Randomized Battery Usage Data Set "
           "(B. Bole, C. Kulkarni, M. Daigle, 2014). NASA open data: acknowledge the data set "
           "and cite Bole et al., Annual Conference of the PHM Society, 2014.")

#: selections that reproduce the thesis's extracts (≈ 9 h at 10 s; 32 667 samples for NNMHE)
PRESETS: dict[str, dict[str, Any]] = {
    "thesis-9h": {"hours": 9.0, "dt": 10.0},
    "nnmhe-32667": {"samples": 32667, "dt": 10.0},
}


@dataclass
class RwRecord:
    """One cell: per-step metadata and the samples of all steps in flat arrays."""

    cell: str
    procedure: str
    description: str
    comments: list[str]
    types: list[str]
    dates: list[str]
    first: np.ndarray  # index of each step's first sample in the flat arrays
    count: np.ndarray  # samples per step
    time: np.ndarray
    relative_time: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    temperature: np.ndarray

    @property
    def n_steps(self) -> int:
        return len(self.comments)

    def step_slice(self, k: int) -> slice:
        return slice(int(self.first[k]), int(self.first[k] + self.count[k]))

    def step_index(self) -> np.ndarray:
        """Step number of every sample."""
        return np.repeat(np.arange(self.n_steps), self.count)


# ---- reading --------------------------------------------------------------------------------
def _cell_name(path: Path) -> str:
    m = re.search(r"(RW\d+)", path.name, re.IGNORECASE)
    return m.group(1).upper() if m else path.stem


def _as_str(v: Any) -> str:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, list):
        v = v[0] if v else ""
    return "" if v is None else str(v)


def _build(cell: str, procedure: Any, description: Any, steps: list[dict[str, Any]]) -> RwRecord:
    if not steps:
        raise DatasetImportError("step: the record has no steps")
    fields = ("time", "relativeTime", "voltage", "current", "temperature")
    arrays: dict[str, list[np.ndarray]] = {f: [] for f in fields}
    counts = []
    for k, s in enumerate(steps):
        if not isinstance(s, dict):
            raise DatasetImportError(f"step: step {k} is not a record")
        n = None
        for f in fields:
            if f not in s:
                raise DatasetImportError(f"step.{f}: missing in step {k}")
            try:
                a = np.atleast_1d(np.asarray(s[f], dtype=float)).ravel()
            except (TypeError, ValueError):
                raise DatasetImportError(f"step.{f}: not numeric in step {k}") from None
            if n is not None and len(a) != n:
                raise DatasetImportError(
                    f"step.{f}: {len(a)} samples in step {k}, other fields have {n}")
            n = len(a)
            arrays[f].append(a)
        counts.append(n or 0)
    count = np.asarray(counts, dtype=np.int64)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    cat = {f: np.concatenate(arrays[f]) for f in fields}
    return RwRecord(
        cell=cell, procedure=_as_str(procedure), description=_as_str(description),
        comments=[_as_str(s.get("comment")) for s in steps],
        types=[_as_str(s.get("type")) for s in steps],
        dates=[_as_str(s.get("date")) for s in steps],
        first=first, count=count, time=cat["time"], relative_time=cat["relativeTime"],
        voltage=cat["voltage"], current=cat["current"], temperature=cat["temperature"])


def _read_mat(path: Path) -> RwRecord:
    import scipy.io as sio

    try:
        raw = sio.loadmat(path, squeeze_me=True, struct_as_record=False)
    except Exception as exc:  # scipy raises ValueError, MatReadError, NotImplementedError ...
        raise DatasetImportError(f"file: cannot read {path.name} as a MATLAB v5 file: {exc}") \
            from None
    data = raw.get("data")
    if data is None or not hasattr(data, "step"):
        raise DatasetImportError(f"file: {path.name} has no 'data.step' struct (NASA RWxx layout)")
    st = np.atleast_1d(data.step)
    steps = [{f: getattr(s, f) for f in s._fieldnames} for s in st]
    return _build(_cell_name(path), getattr(data, "procedure", ""),
                  getattr(data, "description", ""), steps)


def _read_rda(path: Path) -> RwRecord:
    from estune.data.loaders.rdata import RDataError, read_rdata, to_python

    try:
        objs = read_rdata(path)
    except RDataError as exc:
        raise DatasetImportError(str(exc)) from None
    if "steps" not in objs:
        raise DatasetImportError(f"file: {path.name} has no 'steps' data frame (NASA RWxx layout)")
    df = to_python(objs["steps"])
    if not isinstance(df, dict) or "time" not in df:
        raise DatasetImportError("steps: not a data frame with a 'time' column")
    try:
        n = len(df["time"])
        steps = [{k: df[k][i] for k in df} for i in range(n)]
    except (TypeError, IndexError, KeyError):
        raise DatasetImportError("steps: the columns of the steps data frame do not line up") \
            from None
    return _build(_cell_name(path), to_python(objs.get("procedure")),
                  to_python(objs.get("description")), steps)


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> RwRecord:
    p = Path(path)
    if p.suffix.lower() in (".rda", ".rdata"):
        return _read_rda(p)
    return _read_mat(p)


def load_record(path: str | Path) -> RwRecord:
    """Read a cell from ``RWxx.mat`` or ``RWxx.Rda`` (cached on path, size and mtime)."""
    p = Path(path).resolve()
    if not p.is_file():
        raise DatasetImportError(f"file: {p} does not exist")
    st = p.stat()
    return _load_cached(str(p), st.st_mtime_ns, st.st_size)


# ---- analysis -------------------------------------------------------------------------------
def step_table(rec: RwRecord, comments: list[str] | None = None) -> Any:
    """One row per step (optionally only steps whose comment is in ``comments``)."""
    import pandas as pd

    ends = rec.first + rec.count - 1
    Q = _step_charge_ah(rec)
    df = pd.DataFrame({
        "step_index": np.arange(rec.n_steps), "comment": rec.comments, "type": rec.types,
        "date": rec.dates, "n_samples": rec.count, "t_start_s": rec.time[rec.first],
        "t_end_s": rec.time[ends], "v_end": rec.voltage[ends], "charge_ah": Q})
    if comments is not None:
        df = df[df["comment"].isin(comments)]
    return df


def _step_charge_ah(rec: RwRecord) -> np.ndarray:
    out = np.empty(rec.n_steps)
    for k in range(rec.n_steps):
        s = rec.step_slice(k)
        out[k] = np.trapezoid(rec.current[s], rec.time[s]) / 3600.0 if rec.count[k] > 1 else 0.0
    return out


def capacity_table(rec: RwRecord) -> list[dict[str, Any]]:
    """Capacity [Ah] of every "reference discharge" step (1 A to 3.2 V), in order."""
    rows = []
    for k, c in enumerate(rec.comments):
        if c != "reference discharge":
            continue
        s = rec.step_slice(k)
        t, i = rec.time[s], rec.current[s]
        rows.append({"step": k, "date": rec.dates[k], "t_start_s": float(t[0]),
                     "day": float(t[0] / 86400.0),
                     "capacity_ah": float(np.trapezoid(i, t) / 3600.0),
                     "duration_s": float(t[-1] - t[0]), "v_end": float(rec.voltage[s][-1])})
    return rows


def _capacity_at(rec: RwRecord, t: np.ndarray) -> np.ndarray:
    rows = capacity_table(rec)
    if not rows:
        raise DatasetImportError("step.comment: no 'reference discharge' step, no capacity")
    tc = np.array([r["t_start_s"] for r in rows])
    cc = np.array([r["capacity_ah"] for r in rows])
    return np.interp(t, tc, cc)


def record_gaps(rec: RwRecord, min_gap_s: float = 300.0) -> list[dict[str, Any]]:
    """Stretches without samples longer than ``min_gap_s`` (the regular maximum is 60 s).
    In RW26 these are the 14 unlogged charges before the pulsed-load tests."""
    d = np.diff(rec.time)
    st = rec.step_index()
    return [{"t_start_s": float(rec.time[k]), "duration_s": float(d[k]),
             "after_step": int(st[k]), "before_step": int(st[k + 1])}
            for k in np.flatnonzero(d > min_gap_s)]


def full_charge_ends(rec: RwRecord) -> np.ndarray:
    """Sample index of the end of every charge or rest step that ends fully charged
    (>= 4.19 V). Rests count too: some records lack the charge before a pulsed-load test,
    and the rested 4.2 V cell at its start is the only sign of it."""
    ends = []
    for k, ty in enumerate(rec.types):
        last = int(rec.first[k] + rec.count[k] - 1)
        if ty in ("C", "R") and rec.voltage[last] >= FULL_CHARGE_V:
            ends.append(last)
    return np.asarray(ends, dtype=np.int64)


def coulomb_soc(rec: RwRecord) -> np.ndarray:
    """SOC on every raw sample: 1 at the end of each full charge, then
    ``1 − ∫ i dt / C(t)`` with C(t) the reference-discharge capacity interpolated in time.
    NaN before the first full charge."""
    Q = running_integral(rec.time, rec.current) / 3600.0
    C = _capacity_at(rec, rec.time)
    soc = np.full(len(Q), np.nan)
    anchors = full_charge_ends(rec)
    bounds = np.r_[anchors, len(Q) - 1]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        seg = slice(int(a), int(b) + 1)
        soc[seg] = 1.0 - (Q[seg] - Q[a]) / C[seg]
    return soc


def ocv_points(rec: RwRecord, include_cutoff: bool = False) -> dict[str, np.ndarray]:
    """Rest-end voltages of every pulsed-load test with its SOC and test number.

    A test runs from its first "pulsed load (rest)" (a rested, fully charged cell) to its
    "rest post pulsed load"; SOC = 1 − (charge so far) / (charge of the whole test).
    The rest after the 3.2 V cut-off (SOC = 0) is left out unless ``include_cutoff``: it lies
    on the near-vertical end of the curve, where its voltage wanders from 3.44 to 3.58 V over
    the cell's ageing, so it would dominate a least-squares fit."""
    soc, volt, group, tt = [], [], [], []
    k, test = 0, 0
    n = rec.n_steps
    while k < n:
        if rec.comments[k] != "pulsed load (rest)" or (k > 0 and rec.comments[k - 1].startswith(
                "pulsed load")):
            k += 1
            continue
        j = k
        while j < n and rec.comments[j].startswith("pulsed load"):
            j += 1
        if j >= n or rec.comments[j] != "rest post pulsed load":
            k = j
            continue
        steps = list(range(k, j + 1))
        charge = np.array([np.trapezoid(rec.current[rec.step_slice(s)],
                                        rec.time[rec.step_slice(s)]) for s in steps]) / 3600.0
        total = float(np.sum(charge))
        done = np.cumsum(charge)
        if total > 0.5:  # a test that delivered a real discharge
            for pos, s in enumerate(steps):
                if rec.types[s] != "R" or (s == j and not include_cutoff):
                    continue
                last = int(rec.first[s] + rec.count[s] - 1)
                soc.append(1.0 - done[pos] / total)
                volt.append(float(rec.voltage[last]))
                group.append(test)
                tt.append(float(rec.time[last]))
            test += 1
        k = j + 1
    return {"soc": np.clip(np.array(soc), 0.0, 1.0), "ocv": np.array(volt),
            "test": np.array(group), "t": np.array(tt)}


LOW_CURRENT_RE = re.compile(r"low current discharge", re.IGNORECASE)


def low_current_points(rec: RwRecord, per_step: int = 200) -> dict[str, np.ndarray]:
    """Voltage along every low-current discharge step (some NASA cells have 0.04 A ones),
    which stays within a few mV of the OCV; SOC = 1 − (charge so far) / (charge of the step).
    ``per_step`` points are taken evenly in charge from each step."""
    soc, volt, group, tt = [], [], [], []
    for k, c in enumerate(rec.comments):
        if not LOW_CURRENT_RE.search(c) or rec.count[k] < 10:
            continue
        sl = rec.step_slice(k)
        t, i, v = rec.time[sl], rec.current[sl], rec.voltage[sl]
        q = np.r_[0.0, np.cumsum(0.5 * (i[1:] + i[:-1]) * np.diff(t))]
        if q[-1] <= 0:
            continue
        pick = np.unique(np.searchsorted(q, np.linspace(0, q[-1], per_step)).clip(0, len(q) - 1))
        soc += list(1.0 - q[pick] / q[-1])
        volt += list(v[pick])
        group += [k] * len(pick)
        tt += list(t[pick])
    return {"soc": np.array(soc), "ocv": np.array(volt), "test": np.array(group),
            "t": np.array(tt)}


def fit_record_ocv(rec: RwRecord, order: int = 9, holdout_every: int = 4,
                   source: str = "auto") -> dict[str, Any]:
    """OCV(SOC) fit from the cell's own data; every ``holdout_every``-th test is held out for
    the reported RMS, the stored coefficients use all tests.

    ``source``: ``"low-current"`` (voltage along low-current discharges), ``"pulsed"``
    (rest-end voltages of the pulsed-load tests; the RMS including the cut-off rests, which
    are not fitted, is reported as ``rms_with_cutoff_v``), or ``"auto"``: low-current
    discharges where the cell has at least two, else the pulsed-load rests."""
    from estune.data.ocv import ocv_eval

    if source not in ("auto", "pulsed", "low-current"):
        raise DatasetImportError(f"selection.ocv_source: {source!r} is not auto, pulsed or "
                                 "low-current")
    low = low_current_points(rec) if source in ("auto", "low-current") else None
    use_low = low is not None and len(np.unique(low["test"])) >= 2
    if source == "low-current" and not use_low:
        raise DatasetImportError("selection.ocv_source: the cell has fewer than two "
                                 "low-current discharges")
    pts = low if use_low and low is not None else ocv_points(rec)
    kind = "low-current discharges" if use_low else "pulsed-load rests"
    if len(pts["soc"]) <= order or len(np.unique(pts["test"])) < 2:
        raise DatasetImportError(
            f"step.comment: {len(pts['soc'])} points from {kind}, too few for an OCV fit")
    out = fit_ocv(pts["soc"], pts["ocv"], pts["test"], order=order, holdout_every=holdout_every)
    out["soc_range"] = [float(pts["soc"].min()), float(pts["soc"].max())]
    if use_low:
        out["source"] = ("voltage along the low-current discharges; SOC counted within each "
                         "discharge and normalised by its total charge")
        return out
    allp = ocv_points(rec, include_cutoff=True)
    out["rms_with_cutoff_v"] = float(np.sqrt(np.mean(
        (ocv_eval(out["coeffs"], allp["soc"]) - allp["ocv"]) ** 2)))
    out["source"] = ("rest-end voltages of the pulsed-load tests (1 A, 10 min pulses, 20 min "
                     "rests); SOC counted within each test and normalised by its total charge")
    return out


def soc_consistency(rec: RwRecord, fit: dict[str, Any],
                    comment: str = "rest post random walk discharge") -> dict[str, Any]:
    """Independent check of the SOC reference: at the end of each rest with ``comment``
    (1 h after every random-walk discharge, never used by the OCV fit), compare the rest
    voltage with OCV(Coulomb-counting SOC). Errors in mV."""
    from estune.data.ocv import ocv_eval

    soc = coulomb_soc(rec)
    ends = np.array([int(rec.first[k] + rec.count[k] - 1)
                     for k, c in enumerate(rec.comments) if c == comment], dtype=np.int64)
    ends = ends[np.isfinite(soc[ends])] if ends.size else ends
    if ends.size == 0:
        return {"rests": 0}
    e = (ocv_eval(fit["coeffs"], soc[ends]) - rec.voltage[ends]) * 1e3
    a = np.abs(e)
    low = soc[ends] < 0.05
    return {"rests": int(ends.size), "comment": comment,
            "median_abs_mv": float(np.median(a)), "p95_abs_mv": float(np.percentile(a, 95)),
            "rms_mv": float(np.sqrt(np.mean(e ** 2))),
            "rms_mv_soc_above_0.05": float(np.sqrt(np.mean(e[~low] ** 2))) if (~low).any()
            else float("nan"),
            "rests_below_soc_0.05": int(low.sum())}


# ---- extracts -------------------------------------------------------------------------------
class Selection(BaseModel):
    """Which part of a cell's record becomes a dataset."""

    model_config = ConfigDict(extra="forbid")

    preset: str | None = Field(default=None, description=f"one of {sorted(PRESETS)}")
    cell: str | None = Field(default=None, description="expected cell name (checked)")
    start_step: int | None = Field(
        default=None, ge=0, description="first step; default: the first random-walk rest "
        "right after a full charge")
    hours: float | None = Field(default=None, gt=0, description="length of the extract [h]")
    samples: int | None = Field(default=None, ge=2, description="length in samples")
    dt: float = Field(default=10.0, gt=0, description="grid step [s]")
    ocv_order: int = Field(default=9, ge=1, le=15)
    ocv_source: str = Field(default="auto", description="auto | pulsed | low-current")
    allow_gaps: bool = Field(
        default=False, description="accept an extract spanning a stretch without samples "
        "(an unlogged charge: its current would read as 0 A)")


def parse_selection(raw: dict[str, Any] | Selection | None) -> Selection:
    if isinstance(raw, Selection):
        return raw
    data = dict(raw or {})
    preset = data.get("preset")
    if preset is not None:
        if preset not in PRESETS:
            raise DatasetImportError(f"selection.preset: {preset!r} is not one of "
                                     f"{', '.join(sorted(PRESETS))}")
        data = {**PRESETS[preset], **data}
    try:
        return Selection.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        raise DatasetImportError(f"selection.{loc}: {err['msg']}") from None


def default_start_step(rec: RwRecord) -> int:
    for k in range(1, rec.n_steps):
        if rec.comments[k] == "rest (random walk)" and rec.types[k - 1] == "C" and \
                rec.voltage[rec.first[k] - 1] >= FULL_CHARGE_V:
            return k
    raise DatasetImportError("selection.start_step: no random-walk rest after a full charge")


def extract(rec: RwRecord, selection: dict[str, Any] | Selection | None = None,
            name: str | None = None, provenance: dict[str, Any] | None = None) -> Dataset:
    """A uniform-grid dataset from ``selection`` (see ``Selection``), with the cell's capacity
    table, the OCV fit and the model parameters it implies in ``meta``."""
    sel = parse_selection(selection)
    if sel.cell is not None and sel.cell.upper() != rec.cell.upper():
        raise DatasetImportError(f"selection.cell: asked for {sel.cell}, the file is {rec.cell}")
    start = sel.start_step if sel.start_step is not None else default_start_step(rec)
    if start >= rec.n_steps:
        raise DatasetImportError(f"selection.start_step: {start} >= {rec.n_steps} steps")
    i0 = int(rec.first[start])
    t0 = float(rec.time[i0])
    if sel.samples is not None:
        t1 = t0 + (sel.samples - 1) * sel.dt
    elif sel.hours is not None:
        t1 = t0 + sel.hours * 3600.0
    else:
        t1 = float(rec.time[-1])
    if t1 > rec.time[-1] + 1e-9:
        raise DatasetImportError(
            f"selection: the extract ends {t1 - rec.time[-1]:.0f} s after the record")
    grid = uniform_grid(t0, t1, sel.dt)
    if sel.samples is not None:
        grid = grid[:sel.samples]
    gaps = [g for g in record_gaps(rec) if t0 <= g["t_start_s"] < grid[-1]]
    if gaps and not sel.allow_gaps:
        g = gaps[0]
        raise DatasetImportError(
            f"selection: the extract spans {len(gaps)} stretch(es) without samples, the first "
            f"{g['duration_s']:.0f} s long after step {g['after_step']} (an unlogged charge); "
            "choose another start or length, or set allow_gaps")
    soc = coulomb_soc(rec)
    if not np.isfinite(soc[i0]):
        raise DatasetImportError("selection.start_step: starts before the first full charge, "
                                 "where the Coulomb-counting SOC is undefined")
    # step boundaries can repeat a time stamp: keep the later sample, which starts the next
    # step and so describes the interval that follows
    t = rec.time
    keep = np.r_[np.diff(t) > 0, True]
    t, cur, volt, soc = t[keep], rec.current[keep], rec.voltage[keep], soc[keep]
    i_g = resample_mean(t, cur, grid)
    v_g = resample_linear(t, volt, grid)
    s_g = resample_linear(t, soc, grid)
    ocv = fit_record_ocv(rec, order=sel.ocv_order, source=sel.ocv_source)
    caps = capacity_table(rec)
    c_now = float(_capacity_at(rec, np.array([t0]))[0])
    meta = {
        "cell": rec.cell, "procedure": rec.procedure,
        "selection": {**sel.model_dump(exclude_none=True), "start_step": start},
        "t0_record_s": t0, "start_date": rec.dates[start],
        "start_current_a": float(rec.current[i0]),
        "gaps": [{**g, "t_start_s": g["t_start_s"] - t0} for g in gaps],
        "capacity_ah": [r["capacity_ah"] for r in caps],
        "capacity_table": caps,
        "ocv": ocv,
        # the fit is in s = 2 SOC - 1 (data/ocv.py); say so, whatever the model's default
        "model_params": {"battery": {"ocv_coeffs": ocv["coeffs"], "ocv_basis": "centered",
                                     "C_n": c_now}},
        "truth": {"SOC": "Coulomb counting on the raw 1 s record, SOC = 1 at the end of every "
                         "full charge, normalised by the reference-discharge capacity "
                         "interpolated in time (C_n in model_params is its value at the start)"},
    }
    prov = {"source": "NASA PCoE Randomized Battery Usage Data Set", "cell": rec.cell,
            "licence": LICENCE, "url": "https://zenodo.org/records/15277374",
            **(provenance or {})}
    return Dataset(
        name=name or f"nasa-{rec.cell.lower()}", t=grid - t0, U=i_g[:, None], Z=v_g[:, None],
        X=s_g[:, None], input_names=["i"], output_names=["U_t"], state_names=["SOC"],
        units={"t": "s", "i": "A", "U_t": "V", "SOC": "1"}, provenance=prov, meta=meta)


def load_extract(path: str | Path, name: str, selection: dict[str, Any] | None, *,
                 fmt: str = "nasa-rw", provenance: dict[str, Any] | None = None,
                 nonfinite: Any = None) -> Dataset:
    """Loader of nasa-rw (``data.loaders``): read a cell file and cut the selected extract
    (``selection``: the import's mapping; ``nonfinite`` does not apply)."""
    return extract(load_record(path), dict(selection or {}), name=name, provenance=provenance)


# ---- report ---------------------------------------------------------------------------------
def write_report(rec: RwRecord, out_dir: str | Path, order: int = 9) -> dict[str, Any]:
    """Capacity-fade table and figure, OCV fit figure and numbers, into ``out_dir``."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from estune.data.ocv import ocv_eval

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    caps = capacity_table(rec)
    lines = ["step,date,day,capacity_ah,duration_s"]
    lines += [f"{r['step']},{r['date']},{r['day']:.3f},{r['capacity_ah']:.4f},{r['duration_s']:.0f}"
              for r in caps]
    (out / "capacity.csv").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([r["day"] for r in caps], [r["capacity_ah"] for r in caps], "o-")
    ax.set_xlabel("time since start of the record [days]")
    ax.set_ylabel("capacity at 1 A to 3.2 V [Ah]")
    ax.set_title(f"{rec.cell}: capacity per reference discharge")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "capacity.png", dpi=120)
    plt.close(fig)

    fit = fit_record_ocv(rec, order=order)
    pts = ocv_points(rec, include_cutoff=True)
    held = np.isin(pts["test"], fit["held_out_groups"])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(pts["soc"][~held], pts["ocv"][~held], ".", label="rest-end voltage (fit tests)")
    ax.plot(pts["soc"][held], pts["ocv"][held], "x", label="rest-end voltage (held-out tests)")
    s = np.linspace(0, 1, 201)
    ax.plot(s, ocv_eval(fit["coeffs"], s), "k-", label=f"order-{order} fit")
    ax.set_xlabel("SOC [-]")
    ax.set_ylabel("OCV [V]")
    ax.set_title(f"{rec.cell}: OCV(SOC), held-out RMS {1e3 * fit['rms_holdout_v']:.1f} mV")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "ocv.png", dpi=120)
    plt.close(fig)
    summary = {"cell": rec.cell, "steps": rec.n_steps, "samples": int(len(rec.time)),
               "capacity_ah": [round(r["capacity_ah"], 4) for r in caps],
               "ocv": {k: v for k, v in fit.items()},
               "soc_reference_check": soc_consistency(rec, fit),
               "gaps": record_gaps(rec)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str] | None = None) -> None:
    """``python -m estune.data.loaders.nasa_rw RWxx.mat --out DIR``: write the cell report."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("path")
    ap.add_argument("--out", required=True)
    ap.add_argument("--order", type=int, default=9)
    a = ap.parse_args(argv)
    s = write_report(load_record(a.path), a.out, order=a.order)
    caps = s["capacity_ah"]
    print(f"{s['cell']}: {len(caps)} reference discharges, {caps[0]} -> {caps[-1]} Ah; OCV "
          f"order {a.order}: held-out RMS {1e3 * s['ocv']['rms_holdout_v']:.2f} mV, "
          f"fit RMS {1e3 * s['ocv']['rms_fit_v']:.2f} mV; SOC reference check: "
          f"{s['soc_reference_check']}")


if __name__ == "__main__":
    main()
