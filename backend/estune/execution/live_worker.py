"""Worker side of live traces: the chunks of a running run (estimators.live.TraceChunker) are
appended as JSON lines to ``<live dir>/<run_id>.jsonl`` under the API's data directory,
which the local workers and the Dask workers share with the API (the same assumption as
imported datasets). The API tails these files (``execution/live_tail.py``).

A file is created fresh (new inode, via rename) for every attempt, so the tail can tell a
retried run from a grown file. The last line of a finished attempt is ``{"kind": "end"}``.
Writing must never fail a run: an unwritable folder just means no live view.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

log = logging.getLogger("estune.live")


class JsonLines:
    """Append-only JSON lines, flushed per line (the reader only takes whole lines)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh: IO[str] | None = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text("")
            os.replace(tmp, path)
            self._fh = open(path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            log.warning("live: cannot write %s: %s", path, exc)

    def __call__(self, obj: dict[str, Any]) -> None:
        if self._fh is None:
            return
        try:
            self._fh.write(json.dumps(obj, allow_nan=False, separators=(",", ":")) + "\n")
            self._fh.flush()
        except (OSError, ValueError) as exc:
            log.warning("live: cannot append to %s: %s", self.path, exc)
            self.close()

    def close(self) -> None:
        if self._fh is not None:
            with contextlib.suppress(OSError):
                self._fh.close()
            self._fh = None


def _truth(dataset: Any) -> dict[str, np.ndarray] | None:
    if dataset is None or getattr(dataset, "X", None) is None:
        return None
    X = np.asarray(dataset.X, dtype=float)
    return {n: X[:, i] for i, n in enumerate(dataset.state_names)}


@contextlib.contextmanager
def streaming(live_dir: str | None, run_id: str, dataset: Any = None) -> Iterator[Any]:
    """Within the block, estimators.live reports of this context go to the run's file.
    ``dataset`` (when known) gives the time axis and the truth of the chunks."""
    from estune.estimators import live

    if not live_dir:
        yield None
        return
    out = JsonLines(Path(live_dir) / f"{run_id}.jsonl")
    chunker = live.TraceChunker(out, t=None if dataset is None else dataset.t,
                                truth=_truth(dataset))
    try:
        with live.using(chunker):
            yield chunker
    finally:
        out({"kind": "end"})
        out.close()
