"""Rerun recording of a control job (rerun-sdk, imported lazily): every controller's signals
against their references on one ``time`` timeline, and for vehicle paths a 2-D top view with
the cone lanes, the reference path and the vehicle footprint replayed over time.

Built in memory and returned as bytes (the caller writes the file); series are decimated to
at most ``max_points`` samples so a 10 000-sample run stays small.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

_PALETTE = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189]]
_REF = [20, 20, 20]


def _part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", str(name)).strip("_") or "x"


def control_recording(job_id: str, runs: dict[str, dict[str, Any]],
                      references: dict[str, np.ndarray] | None = None,
                      path: dict[str, Any] | None = None, max_points: int = 2000) -> bytes:
    """``runs``: label → {"t": (T,), "series": {group: {name: (T,)}}} (+ "pose": (T, 3) of
    X, Y, ψ for a path); ``references``: {group/name: (T,)} on the first run's time grid;
    ``path``: {"lanes": [...], "reference": (K, 2), "width": w, "length": l}."""
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("estune", recording_id=f"control-{job_id}", send_properties=False)
    mem = rec.memory_recording()
    groups: list[str] = []

    def series(entity: str, t: np.ndarray, y: np.ndarray, name: str, color: list[int]) -> None:
        step = max(1, int(np.ceil(len(t) / max_points)))
        rec.log(entity, rr.SeriesLines(colors=[color], names=[name], widths=[1.5]),
                static=True)
        rec.send_columns(entity, indexes=[rr.TimeColumn("time", duration=t[::step])],
                         columns=rr.Scalars.columns(scalars=np.asarray(y, float)[::step]))

    first_t = next(iter(runs.values()))["t"]
    for key, y in (references or {}).items():
        group, name = key.split("/", 1)
        series(f"{_part(group)}/reference/{_part(name)}", first_t, y, f"{name} reference", _REF)
    for i, (label, run) in enumerate(runs.items()):
        color = _PALETTE[i % len(_PALETTE)]
        for group, items in run["series"].items():
            if group not in groups:
                groups.append(group)
            for name, y in items.items():
                series(f"{_part(group)}/{_part(label)}/{_part(name)}", run["t"], y,
                       f"{label} {name}", color)
    views: list[Any] = [rrb.TimeSeriesView(origin=_part(g), name=g) for g in groups]
    if path is not None:
        lanes = [[[ln["x0"], ln["right"]], [ln["x1"], ln["right"]]] for ln in path["lanes"]] + \
                [[[ln["x0"], ln["left"]], [ln["x1"], ln["left"]]] for ln in path["lanes"]]
        rec.log("top/cones", rr.LineStrips2D(lanes, colors=[[255, 140, 0]]), static=True)
        rec.log("top/reference", rr.LineStrips2D([path["reference"]], colors=[_REF]),
                static=True)
        w, l2 = path["width"] / 2, path["length"] / 2
        corners = np.array([[l2, w], [l2, -w], [-l2, -w], [-l2, w], [l2, w]])
        for i, (label, run) in enumerate(runs.items()):
            pose = run.get("pose")
            if pose is None:
                continue
            color = _PALETTE[i % len(_PALETTE)]
            rec.log(f"top/{_part(label)}/path", rr.LineStrips2D([pose[:, :2]], colors=[color]),
                    static=True)
            step = max(1, len(run["t"]) // 200)
            for k in range(0, len(run["t"]), step):
                x, y, psi = pose[k]
                c, s = np.cos(psi), np.sin(psi)
                pts = corners @ np.array([[c, s], [-s, c]]) + [x, y]
                rec.set_time("time", duration=float(run["t"][k]))
                rec.log(f"top/{_part(label)}/vehicle", rr.LineStrips2D([pts], colors=[color]))
        views.insert(0, rrb.Spatial2DView(origin="top", name="top view"))
    rec.send_blueprint(rrb.Blueprint(rrb.Grid(*views), collapse_panels=True))
    rec.flush()
    return bytes(mem.drain_as_bytes())
