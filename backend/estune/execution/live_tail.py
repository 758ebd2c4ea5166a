"""API side of live traces: one thread tails the JSON-lines files the workers append for their
running runs (``execution/live_worker.py``) and publishes each chunk as a job event:

* ``{"type": "trace", "run_id", "label", "seq", "done", "total", "start", "stride", "t",
  "state_names", "x_hat", "x_true", "flags"}``: samples ``start, start + stride, … < done``
  are new; ``start == 0`` after earlier chunks means the run started over (a retry);
* ``{"type": "run_progress", "run_id", "done", "total"}`` (+ ``"message"`` for work without a
  trace, e.g. training epochs).

It keeps every run's chunks merged (the connect-time snapshot of late clients) and, when a
viewer asks for ``/api/runs/{id}/live.rrd``, a growing Rerun recording of them
(viz/rerun_live.py). The manager calls :meth:`LiveTail.finish` when a unit's task has
returned, before it stores the results, so a run's last chunk precedes its "run" event.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

log = logging.getLogger("estune.live")

TRACE_FIELDS = ("done", "total", "start", "stride", "t", "state_names", "x_hat", "x_true",
                "flags")


@dataclass
class _RunTail:
    job_id: str
    run_id: str
    label: str
    path: Path
    fh: IO[bytes] | None = None
    buf: bytes = b""
    merged: dict[str, Any] | None = None
    seq: int = 0
    ended: bool = False
    watching: bool = True
    recording: Any = None  # viz.rerun_live.LiveRecording once a viewer asked
    closed: bool = False  # the recording got its footer: nothing more will be appended


class LiveTail:
    def __init__(self, data_dir: Path, publish: Callable[[str, dict[str, Any]], None],
                 interval_s: float = 0.2) -> None:
        self.root = Path(data_dir) / "live"
        self.publish = publish
        self.interval_s = interval_s
        self._runs: dict[tuple[str, str], _RunTail] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def job_dir(self, job_id: str) -> Path:
        return self.root / job_id

    # ---- lifecycle ---------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="estune-live", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        with self._lock:
            for r in self._runs.values():
                self._close_file(r)
                self._close_recording(r)

    def _loop(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                self.poll()
            except Exception:  # the tail must survive anything (a bad line, a full disk)
                log.exception("live tail poll failed")

    # ---- what the manager tells it -----------------------------------------------------------
    def watch(self, job_id: str, runs: list[tuple[str, str]]) -> None:
        """Start tailing these runs, ``(run_id, label)`` pairs, of a job."""
        with self._lock:
            for run_id, label in runs:
                key = (job_id, run_id)
                r = self._runs.get(key)
                if r is None:
                    self._runs[key] = _RunTail(job_id, run_id, label,
                                               self.job_dir(job_id) / f"{run_id}.jsonl")
                elif not r.watching:  # re-queued (a lost worker): a new attempt, new files
                    r.watching, r.ended, r.closed, r.recording = True, False, False, None

    def finish(self, job_id: str, run_ids: list[str]) -> None:
        """The task of these runs returned: read their last lines, stop tailing them and drop
        their merged chunks (a finished run has its stored trace). Never raises: the manager
        stores the results right after."""
        with self._lock:
            for run_id in run_ids:
                r = self._runs.get((job_id, run_id))
                if r is None or not r.watching:
                    continue
                try:
                    self._read(r)
                except Exception:
                    log.exception("live: last read of %s failed", r.path)
                r.watching, r.merged = False, None
                self._close_file(r)
                self._close_recording(r)

    def forget_job(self, job_id: str) -> None:
        """The job is final: drop its state and files (never raises)."""
        with self._lock:
            for key in [k for k in self._runs if k[0] == job_id]:
                r = self._runs.pop(key)
                self._close_file(r)
                self._close_recording(r)
        shutil.rmtree(self.job_dir(job_id), ignore_errors=True)

    def remove_stale(self, active: set[str]) -> int:
        """Delete the live files of jobs that are not active (a server that died after a job
        ended left them); returns how many jobs' folders went."""
        if not self.root.is_dir():
            return 0
        stale = [d for d in self.root.iterdir() if d.is_dir() and d.name not in active]
        for d in stale:
            shutil.rmtree(d, ignore_errors=True)
        return len(stale)

    # ---- what clients read -------------------------------------------------------------------
    def snapshot(self, job_id: str) -> dict[str, dict[str, Any]]:
        """``{run_id: one trace event of every chunk so far}`` of the runs still running
        (copies)."""
        out: dict[str, dict[str, Any]] = {}
        with self._lock:
            for (jid, run_id), r in self._runs.items():
                if jid != job_id or r.merged is None:
                    continue
                m = r.merged
                out[run_id] = {"type": "trace", "job_id": job_id, "run_id": run_id,
                               "label": r.label, "seq": r.seq, **m, "start": 0,
                               "t": list(m["t"]), "flags": list(m["flags"]),
                               "x_hat": [list(v) for v in m["x_hat"]],
                               "x_true": None if m["x_true"] is None
                               else [list(v) for v in m["x_true"]]}
        return out

    def recording(self, job_id: str, run_id: str) -> tuple[Path | None, bool]:
        """The growing .rrd of a streamed run (started on first request, with every chunk so
        far) and whether it is complete; ``(None, True)`` for a run not streamed here."""
        with self._lock:
            r = self._runs.get((job_id, run_id))
            if r is None or r.merged is None:
                return None, r is None or not r.watching
            path = self.job_dir(job_id) / f"{run_id}.rrd"
            if r.recording is None and not r.closed:
                from estune.viz.rerun_live import LiveRecording

                r.recording = LiveRecording(path, f"run-{job_id}:{run_id}",
                                            list(r.merged["state_names"]),
                                            r.merged["x_true"] is not None)
                r.recording.append(r.merged)
                if not r.watching:
                    self._close_recording(r)
            return (path if path.exists() else None), r.closed

    # ---- tailing -----------------------------------------------------------------------------
    def poll(self) -> None:
        """One pass over the runs being tailed."""
        with self._lock:
            for r in list(self._runs.values()):
                if r.watching:
                    self._read(r)

    def _read(self, r: _RunTail) -> None:
        try:
            ino = os.stat(r.path).st_ino
        except OSError:
            return  # not started yet (or the worker cannot write the folder)
        if r.fh is not None and os.fstat(r.fh.fileno()).st_ino != ino:
            r.fh.close()  # a new attempt made a fresh file
            r.fh, r.buf = None, b""
        if r.fh is None:
            try:
                r.fh = open(r.path, "rb")  # noqa: SIM115 - kept open while tailing
            except OSError:
                return
        data = r.fh.read()
        if not data:
            return
        r.buf += data
        *lines, r.buf = r.buf.split(b"\n")
        for line in lines:
            if line.strip():
                try:
                    self._handle(r, json.loads(line))
                except (ValueError, KeyError, TypeError) as exc:
                    log.warning("live: bad line in %s: %s", r.path, exc)

    def _handle(self, r: _RunTail, msg: dict[str, Any]) -> None:
        kind = msg.get("kind")
        if kind == "end":
            r.ended = True
            return
        if kind == "progress":
            ev = {"type": "run_progress", "run_id": r.run_id, "done": msg["done"],
                  "total": msg["total"]}
            if msg.get("message"):
                ev["message"] = msg["message"]
            self.publish(r.job_id, ev)
            return
        if kind != "trace":
            return
        chunk = {k: msg[k] for k in TRACE_FIELDS}
        if r.merged is None or chunk["start"] == 0:  # the first chunk, or a run starting over
            r.merged = {**chunk, "t": list(chunk["t"]), "flags": list(chunk["flags"]),
                        "x_hat": [list(v) for v in chunk["x_hat"]],
                        "x_true": None if chunk["x_true"] is None
                        else [list(v) for v in chunk["x_true"]]}
        else:
            m = r.merged
            m["t"].extend(chunk["t"])
            m["flags"].extend(chunk["flags"])
            for acc, new in zip(m["x_hat"], chunk["x_hat"], strict=False):
                acc.extend(new)
            if m["x_true"] is not None and chunk["x_true"] is not None:
                for acc, new in zip(m["x_true"], chunk["x_true"], strict=False):
                    acc.extend(new)
            m["done"], m["total"], m["stride"] = chunk["done"], chunk["total"], chunk["stride"]
        r.seq += 1
        if r.recording is not None and not r.closed:
            try:
                r.recording.append(chunk)
            except Exception as exc:  # the viewer's copy is an extra; the events go on
                log.warning("live: recording of %s failed: %s", r.run_id, exc)
                self._close_recording(r)
        # published under the lock: a run's chunks and its "run" event keep their order
        self.publish(r.job_id, {"type": "trace", "run_id": r.run_id, "label": r.label,
                                "seq": r.seq, **chunk})
        self.publish(r.job_id, {"type": "run_progress", "run_id": r.run_id,
                                "done": chunk["done"], "total": chunk["total"]})

    @staticmethod
    def _close_file(r: _RunTail) -> None:
        if r.fh is not None:
            with contextlib.suppress(OSError):
                r.fh.close()
            r.fh = None

    @staticmethod
    def _close_recording(r: _RunTail) -> None:
        """Write the recording's footer (once a viewer asked for it); nothing follows."""
        if r.recording is not None and not r.closed:
            with contextlib.suppress(Exception):
                r.recording.close()
        r.closed = True
