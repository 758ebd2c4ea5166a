"""A Rerun recording that grows while a run executes (``/api/runs/{id}/live.rrd``).

The SDK's FileSink (``RecordingStream.save``) writes one continuous .rrd stream: every
``flush`` appends whole messages, so each state of the file is a prefix of the final one, and
the footer is written when the stream is closed. The web viewer (0.33) fetches an http .rrd
with a streaming fetch and decodes messages as bytes arrive, so serving the file as it grows
(routes/live.py) shows the run live. Entities and colours follow ``viz/rerun.run_recording``
(``states/<state>/estimate`` and ``/truth`` on the ``time`` timeline) and the recording id
is the finished recording's, so the viewer files both under the same recording.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .rerun import _EST, _PALETTE, _TRUTH, _part


def _floats(values: list[Any]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


class LiveRecording:
    def __init__(self, path: Path, recording_id: str, state_names: list[str],
                 has_truth: bool) -> None:
        import rerun as rr
        import rerun.blueprint as rrb

        self.rr = rr
        self.names = state_names
        self.rec = rr.RecordingStream("estune", recording_id=recording_id,
                                      send_properties=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.rec.save(str(path))
        for v in state_names:
            p = _part(v)
            self.rec.log(f"states/{p}/estimate",
                         rr.SeriesLines(colors=[_EST], names=[f"{v} estimate"], widths=[1.5]),
                         static=True)
            if has_truth:
                self.rec.log(f"states/{p}/truth", rr.SeriesLines(
                    colors=[_TRUTH], names=[f"{v} truth"], widths=[1.5]), static=True)
        self.rec.log("solver/flagged", rr.SeriesPoints(colors=[_PALETTE[3]],
                                                      names=["status flags set"]), static=True)
        views = [rrb.TimeSeriesView(origin=f"states/{_part(v)}", name=v) for v in state_names]
        views.append(rrb.TimeSeriesView(origin="solver", name="flagged samples"))
        self.rec.send_blueprint(rrb.Blueprint(rrb.Grid(*views), collapse_panels=True))
        self.rec.flush()

    def append(self, chunk: dict[str, Any]) -> None:
        """Log one trace chunk (or a merged trace) and flush it to the file."""
        rr = self.rr
        t = _floats(chunk["t"])
        if t.size == 0:
            return
        time = rr.TimeColumn("time", duration=t)
        for j, v in enumerate(self.names):
            p = _part(v)
            self.rec.send_columns(f"states/{p}/estimate", indexes=[time],
                                  columns=rr.Scalars.columns(scalars=_floats(
                                      chunk["x_hat"][j])))
            if chunk.get("x_true") is not None:
                self.rec.send_columns(f"states/{p}/truth", indexes=[time],
                                      columns=rr.Scalars.columns(scalars=_floats(
                                          chunk["x_true"][j])))
        flags = np.asarray(chunk.get("flags") or [0] * t.size, dtype=np.int64)
        self.rec.send_columns("solver/flagged", indexes=[time], columns=rr.Scalars.columns(
            scalars=np.where(flags != 0, 1.0, 0.0)))
        self.rec.flush()

    def close(self) -> None:
        """Flush and write the footer; the file is then a complete recording."""
        self.rec.flush()
        self.rec.disconnect()
