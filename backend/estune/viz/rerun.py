"""Rerun recordings (rerun-sdk 0.33.0, pinned with the web viewer of the dashboard).

``run_recording`` turns one stored run trace into a ``.rrd``: truth, measurements, estimates
with ±2σ bands, innovations, residuals, the error and RMSE(t) of every state, and the solver
time per sample, all logged column-wise with ``send_columns`` on a ``time`` timeline, under a
blueprint that lays out estimate-vs-truth, residuals and RMSE(t). ``job_recording`` puts every
run of a job into one recording: estimates of each tuning against the truth and RMSE(t) over
the realisations of each tuning and noise level.

Recordings are built in memory and returned as bytes (the caller writes them atomically); the
SDK's own servers are never used (they bind every interface).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

import numpy as np

MEDIA_TYPE = "application/x-rerun"

# colours: truth black, estimate blue, band light blue, measurement grey
_TRUTH = [20, 20, 20]
_EST = [31, 119, 180]
_BAND = [158, 202, 225]
_MEAS = [150, 150, 150]
_PALETTE = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
            [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]]


def _part(name: str) -> str:
    """An entity-path-safe version of a name (labels may contain spaces, dots, slashes)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", str(name)).strip("_") or "x"


class _Writer:
    def __init__(self, rec: Any, t: np.ndarray) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.time = rr.TimeColumn("time", duration=np.asarray(t, dtype=float))

    def series(self, path: str, y: np.ndarray, name: str, color: list[int],
               width: float = 1.5) -> None:
        rr = self.rr
        self.rec.log(path, rr.SeriesLines(colors=[color], names=[name], widths=[width]),
                     static=True)
        self.rec.send_columns(path, indexes=[self.time],
                              columns=rr.Scalars.columns(scalars=np.asarray(y, dtype=float)))


def _fit(t: np.ndarray) -> dict[str, Any]:
    """TimeSeriesView arguments that open a plot fitted to the whole record (the x axis spans
    first to last sample, every sample visible), not on the viewer's default window at t = 0."""
    import rerun.blueprint as rrb

    tt = np.asarray(t, dtype=float)
    tt = tt[np.isfinite(tt)]
    if tt.size < 2:
        return {}
    b = rrb.TimeRangeBoundary
    return {"axis_x": rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(
                start=b.absolute(seconds=float(tt[0])), end=b.absolute(seconds=float(tt[-1])))),
            "time_ranges": rrb.VisibleTimeRange("time", start=b.infinite(), end=b.infinite())}


def _unit_label(unit: str) -> str:
    u = " ".join(str(unit or "").split())
    return "1" if u in ("", "-", "1") else u


def _finish(rec: Any, mem: Any, blueprint: Any) -> bytes:
    rec.send_blueprint(blueprint)
    rec.flush()
    return bytes(mem.drain_as_bytes())


def run_recording(cols: dict[str, np.ndarray], meta: dict[str, Any], run_id: str) -> bytes:
    """The .rrd bytes of one run (columns as written by store.traces / the job manager).
    Every plot opens fitted to the whole run; RMSE(t) has one panel per unit
    (``meta["units"]``: variable -> unit; undeclared units share the dimensionless panel)."""
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("estune", recording_id=f"run-{run_id}", send_properties=False)
    mem = rec.memory_recording()
    w = _Writer(rec, cols["t"])
    # a closed-loop control run has no estimate: its plant states are stored as the truth
    states = list(meta.get("state_names") or meta.get("truth_names", []))
    outputs = list(meta.get("output_names", []))
    units = dict(meta.get("units") or {})
    fit = _fit(cols["t"])
    rmse_units: list[str] = []
    rows = []
    for v in states:
        p = _part(v)
        if f"x:{v}" in cols:
            w.series(f"states/{p}/truth", cols[f"x:{v}"], f"{v} truth", _TRUTH)
        if f"xhat:{v}" in cols:
            w.series(f"states/{p}/estimate", cols[f"xhat:{v}"], f"{v} estimate", _EST)
            if f"xstd:{v}" in cols and np.any(np.isfinite(cols[f"xstd:{v}"])):
                sd = cols[f"xstd:{v}"]
                w.series(f"states/{p}/plus_2sigma", cols[f"xhat:{v}"] + 2 * sd, "+2σ", _BAND,
                         0.8)
                w.series(f"states/{p}/minus_2sigma", cols[f"xhat:{v}"] - 2 * sd, "−2σ", _BAND,
                         0.8)
            if f"x:{v}" in cols:
                e = cols[f"xhat:{v}"] - cols[f"x:{v}"]
                w.series(f"errors/{p}", e, f"{v} error", _EST)
                # RMSE(t) of a single realisation is |e(t)| (eq. 4-46 with one run)
                unit = _unit_label(units.get(v, ""))
                if unit not in rmse_units:
                    rmse_units.append(unit)
                colour = _PALETTE[len([x for x in states[:states.index(v)]
                                       if _unit_label(units.get(x, "")) == unit])
                                  % len(_PALETTE)]
                w.series(f"rmse/{_part(unit)}/{p}", np.abs(e), f"{v} RMSE(t) [{unit}]", colour)
        unit = _unit_label(units.get(v, ""))
        rows.append(rrb.TimeSeriesView(origin=f"states/{p}", name=f"{v} [{unit}]", **fit))
    resid_views = []
    for n in outputs:
        p = _part(n)
        if f"z:{n}" in cols:
            w.series(f"outputs/{p}/measured", cols[f"z:{n}"], f"{n} measured", _MEAS, 1.0)
        if f"resid:{n}" in cols:
            w.series(f"residuals/{p}", cols[f"resid:{n}"], f"{n} residual", _EST)
        if f"innov:{n}" in cols:
            w.series(f"innovations/{p}", cols[f"innov:{n}"], f"{n} innovation", _PALETTE[1])
    if any(k.startswith("z:") for k in cols):
        resid_views.append(rrb.TimeSeriesView(origin="outputs", name="measurements", **fit))
    if any(k.startswith("resid:") for k in cols):
        resid_views.append(rrb.TimeSeriesView(origin="residuals", name="residuals", **fit))
    if any(k.startswith("innov:") for k in cols):
        resid_views.append(rrb.TimeSeriesView(origin="innovations", name="innovations", **fit))
    if "nis" in cols:
        w.series("consistency/nis", cols["nis"], "NIS", _PALETTE[4])
    if "sample_time_s" in cols and np.any(np.isfinite(cols["sample_time_s"])):
        w.series("timing/sample_time_s", cols["sample_time_s"], "solver time per sample [s]",
                 _PALETTE[2])
    bottom = [rrb.TimeSeriesView(origin=f"rmse/{_part(u)}", name=f"RMSE(t) [{u}]", **fit)
              for u in rmse_units]
    if "sample_time_s" in cols:
        bottom.append(rrb.TimeSeriesView(origin="timing", name="time per sample", **fit))
    parts: list[Any] = [rrb.Grid(*rows, name="estimate vs truth")] if rows else []
    if resid_views:
        parts.append(rrb.Horizontal(*resid_views, name="residuals"))
    if bottom:
        parts.append(rrb.Horizontal(*bottom, name="errors"))
    blueprint = rrb.Blueprint(rrb.Vertical(*parts), collapse_panels=True)
    return _finish(rec, mem, blueprint)


def job_recording(job_id: str, runs: Iterable[tuple[dict[str, Any],
                                                    dict[str, np.ndarray]]]) -> bytes:
    """One recording of a whole job. ``runs`` yields (run record, trace columns) pairs; the
    truth of each (noise, seed) is logged once, each run's estimate under its tuning, and the
    RMSE(t) over the realisations of each (tuning, noise) per variable."""
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("estune", recording_id=f"job-{job_id}", send_properties=False)
    mem = rec.memory_recording()
    colours: dict[str, list[int]] = {}
    errors: dict[tuple[str, str, str], list[np.ndarray]] = {}
    times: dict[tuple[str, str, str], np.ndarray] = {}
    truths_done: set[tuple[str, str, str]] = set()
    variables: list[str] = []
    for record, cols in runs:
        label = str(record.get("label", "run"))
        colour = colours.setdefault(label, _PALETTE[len(colours) % len(_PALETTE)])
        noise, seed = f"{record.get('noise', '')}", f"{record.get('seed', '')}"
        w = _Writer(rec, cols["t"])
        for key in cols:
            if not key.startswith("xhat:"):
                continue
            v = key[5:]
            if v not in variables:
                variables.append(v)
            p = _part(v)
            base = f"estimates/{p}/noise_{_part(noise)}"
            w.series(f"{base}/{_part(label)}/seed_{_part(seed)}", cols[key], label, colour)
            if f"x:{v}" in cols:
                if (v, noise, seed) not in truths_done:  # runs of one realisation share it
                    truths_done.add((v, noise, seed))
                    w.series(f"{base}/truth/seed_{_part(seed)}", cols[f"x:{v}"], "truth",
                             _TRUTH)
                ek = (v, label, noise)
                errors.setdefault(ek, []).append(cols[key] - cols[f"x:{v}"])
                times[ek] = cols["t"]
    for (v, label, noise), errs in errors.items():
        if len({e.shape for e in errs}) != 1:
            continue
        from estune.analysis.metrics import rmse_t

        w = _Writer(rec, times[(v, label, noise)])
        w.series(f"rmse/{_part(v)}/noise_{_part(noise)}/{_part(label)}",
                 rmse_t(np.stack(errs)), f"{label} RMSE(t), {len(errs)} runs", colours[label])
    views = []
    fit = _fit(next(iter(times.values()))) if times else {}
    for v in variables:
        views.append(rrb.TimeSeriesView(origin=f"estimates/{_part(v)}", name=f"{v} estimates",
                                        **fit))
        views.append(rrb.TimeSeriesView(origin=f"rmse/{_part(v)}", name=f"{v} RMSE(t)", **fit))
    blueprint = rrb.Blueprint(rrb.Grid(*views, grid_columns=2) if views else rrb.Vertical(),
                              collapse_panels=True)
    return _finish(rec, mem, blueprint)
