"""Live progress of long estimator runs.

A long loop (the IPOPT/sqp MHE's per-sample solves, NNMHE training) calls :func:`report`
or :func:`progress` as it goes. Nothing happens unless a sink has been set for the current
context with :func:`using` (the job worker does that, see ``execution/live_worker.py``): one
ContextVar lookup per call, so library use, tests and the fast compiled paths pay nothing.

:class:`TraceChunker` is the sink the worker uses: it turns the growing estimate array into
JSON-ready chunks of every ``stride``-th sample (``stride`` chosen from the run length so a
whole run stays at most ``max_points`` points), at most one chunk per ``min_interval_s``,
plus the last samples when the run ends. NaN/Inf become None (JSON null).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, Protocol

import numpy as np


class Sink(Protocol):
    def trace(self, done: int, total: int, x_hat: np.ndarray, flags: np.ndarray | None,
              state_names: Sequence[str]) -> None:
        """Samples ``[0, done)`` of ``x_hat`` (T×nx, filled so far) are final."""
        ...

    def progress(self, done: int, total: int, message: str | None) -> None:
        """Work without a trace (e.g. training epochs): ``done`` of ``total`` units."""
        ...


_SINK: ContextVar[Sink | None] = ContextVar("estune_live_sink", default=None)


def report(done: int, total: int, x_hat: np.ndarray, flags: np.ndarray | None = None,
           state_names: Sequence[str] = ()) -> None:
    """Tell the live sink (if any) that samples ``[0, done)`` of ``x_hat`` are final."""
    sink = _SINK.get()
    if sink is not None:
        sink.trace(done, total, x_hat, flags, state_names)


def progress(done: int, total: int, message: str | None = None) -> None:
    """Tell the live sink (if any) how far a job without a per-sample trace is."""
    sink = _SINK.get()
    if sink is not None:
        sink.progress(done, total, message)


def active() -> bool:
    """True when a sink is set (a loop may then do extra work to report, e.g. chunking)."""
    return _SINK.get() is not None


@contextmanager
def using(sink: Sink | None) -> Iterator[Sink | None]:
    """Set the live sink for the code inside the ``with`` block (this context only)."""
    token = _SINK.set(sink)
    try:
        yield sink
    finally:
        _SINK.reset(token)


# only runs slow enough to watch stream: the others (EKF/UKF, gn MHE, NNMHE inference) finish
# in milliseconds and are batched over realisations, which running them one by one would undo
def streams(estimator: str, config: Mapping[str, Any]) -> bool:
    """Whether a job run of this estimator and config reports live: its declared
    ``Capabilities.streams_live`` (e.g. the NLP MHE, one solve per sample)."""
    from . import capabilities_of

    return capabilities_of(estimator).streams(config)


def finite_list(a: np.ndarray) -> list[float | None]:
    """Floats with NaN/Inf as None (JSON has no NaN)."""
    return [v if math.isfinite(v) else None for v in np.asarray(a, dtype=float).tolist()]


class TraceChunker:
    """A :class:`Sink` that emits trace chunks as dicts (see the module docstring).

    A chunk: ``{"kind": "trace", "done", "total", "start", "stride", "t", "state_names",
    "x_hat": [[...] per state], "x_true": [[...] per state] | None, "flags"}`` with the
    samples ``start, start + stride, … < done``; ``start == 0`` after the first chunk means
    the run started over (a second estimator run in the same context, or a retry).
    ``t`` is the dataset time of those samples (the sample index when unknown); ``x_true``
    comes from ``truth`` (state name -> array; states without truth are all None)."""

    def __init__(self, emit: Callable[[dict[str, Any]], None], t: np.ndarray | None = None,
                 truth: Mapping[str, np.ndarray] | None = None, max_points: int = 2000,
                 min_interval_s: float = 0.25,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.emit = emit
        self.t = None if t is None else np.asarray(t, dtype=float)
        self.truth = dict(truth) if truth else None
        self.max_points = max(1, int(max_points))
        self.min_interval_s = float(min_interval_s)
        self.clock = clock
        self._next = 0  # first sample index not yet sent
        self._done = 0
        self._total = -1
        self._stride = 1
        self._last = -math.inf
        self._last_progress = -math.inf

    def stride_for(self, total: int) -> int:
        return max(1, math.ceil(total / self.max_points))

    def trace(self, done: int, total: int, x_hat: np.ndarray, flags: np.ndarray | None,
              state_names: Sequence[str]) -> None:
        if done < self._done or total != self._total:  # a new run in this context
            self._next, self._total, self._stride = 0, total, self.stride_for(total)
            self._last = -math.inf
        self._done = done
        now = self.clock()
        if done < total and now - self._last < self.min_interval_s:
            return
        idx = np.arange(self._next, done, self._stride)
        if idx.size == 0:
            return
        self._last = now
        self._next = int(idx[-1]) + self._stride
        X = np.asarray(x_hat, dtype=float)[idx]
        names = list(state_names) or [f"x{i}" for i in range(X.shape[1])]
        t = self.t[idx] if self.t is not None and self.t.shape[0] >= done else idx
        x_true = None
        if self.truth is not None:
            x_true = [finite_list(self.truth[n][idx]) if n in self.truth
                      else [None] * idx.size for n in names]
        self.emit({"kind": "trace", "done": int(done), "total": int(total),
                   "start": int(idx[0]), "stride": self._stride, "t": finite_list(t),
                   "state_names": names, "x_hat": [finite_list(X[:, j])
                                                   for j in range(X.shape[1])],
                   "x_true": x_true,
                   "flags": [0] * idx.size if flags is None
                   else np.asarray(flags)[idx].astype(int).tolist()})

    def progress(self, done: int, total: int, message: str | None) -> None:
        now = self.clock()
        if done < total and now - self._last_progress < self.min_interval_s:
            return
        self._last_progress = now
        out: dict[str, Any] = {"kind": "progress", "done": int(done), "total": int(total)}
        if message:
            out["message"] = str(message)
        self.emit(out)
