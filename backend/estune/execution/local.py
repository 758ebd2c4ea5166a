"""A pool of worker processes that, unlike concurrent.futures' pool, survives a worker's
death (its task fails with WorkerLostError and a fresh worker takes its place) and can stop a
running task by terminating its worker (cancel, time limits).

Workers are started with "spawn": the server has threads, and forking a threaded process is
unsafe. Only our own task payloads (RunSpecs) are pickled; nothing from a client."""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import threading
import traceback
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from multiprocessing.connection import Connection, wait
from typing import Any

from .base import WorkerLostError

log = logging.getLogger("estune.execution")


def _worker_main(conn: Connection) -> None:
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        key, fn, arg = task
        try:
            conn.send((key, True, fn(arg)))
        except BaseException as exc:  # report, never die on a task's error
            msg = f"{type(exc).__name__}: {exc}"
            log.debug("task %s failed\n%s", key, traceback.format_exc())
            conn.send((key, False, msg))


class _Worker:
    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True,
                                name="estune-worker")
        self.proc.start()
        child.close()
        self.task: tuple[str, Future[Any]] | None = None
        self.urgent = False  # its task is an urgent one (it may be the spare worker)


class LocalPool:
    """``capacity`` workers for runs, plus one spare for urgent tasks (a finished job's report
    and figures), so that drawing never waits behind an hour-long run; workers start when
    first needed."""

    #: its workers run on this machine and see the artifact store: the job manager has them
    #: draw reports and figures
    draws_locally = True

    def __init__(self, workers: int) -> None:
        self.capacity = max(1, workers)
        self._ctx = mp.get_context("spawn")
        self._workers: list[_Worker] = []
        self._queue: deque[tuple[str, Callable[[Any], Any], Any, Future[Any]]] = deque()
        self._urgent: deque[tuple[str, Callable[[Any], Any], Any, Future[Any]]] = deque()
        self._lock = threading.Lock()
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name="estune-pool", daemon=True)
        self._thread.start()

    # ---- public -----------------------------------------------------------------------------
    def submit(self, key: str, fn: Callable[[Any], Any], arg: Any,
               urgent: bool = False) -> Future[Any]:
        """Queue ``fn(arg)``; ``urgent`` tasks go first and may also use the spare worker."""
        fut: Future[Any] = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("pool is closed")
            (self._urgent if urgent else self._queue).append((key, fn, arg, fut))
        self._wake()
        return fut

    def cancel(self, key: str) -> None:
        with self._lock:
            for q in (self._urgent, self._queue):
                for item in list(q):
                    if item[0] == key:
                        q.remove(item)
                        item[3].cancel()
            for w in self._workers:
                if w.task is not None and w.task[0] == key:
                    w.proc.terminate()  # the loop sees it die and fails the future
        self._wake()

    def pids(self) -> list[int]:
        with self._lock:
            return [w.proc.pid for w in self._workers if w.proc.pid is not None]

    def close(self) -> None:
        with self._lock:
            self._closed = True
            queued = list(self._urgent) + list(self._queue)
            self._queue.clear()
            self._urgent.clear()
        for *_, fut in queued:
            fut.cancel()
        self._wake()
        self._thread.join(timeout=10)
        for w in self._workers:
            with contextlib.suppress(OSError):
                w.conn.send(None)
        for w in self._workers:
            w.proc.join(timeout=2)
            if w.proc.is_alive():
                w.proc.terminate()
                w.proc.join(timeout=2)
            if w.task is not None and not w.task[1].done():
                w.task[1].set_exception(WorkerLostError("pool closed while the task ran"))

    # ---- loop -------------------------------------------------------------------------------
    def _wake(self) -> None:
        with contextlib.suppress(OSError):
            self._wake_w.send_bytes(b"x")

    def _assign(self) -> None:
        with self._lock:
            for q, urgent in ((self._urgent, True), (self._queue, False)):
                while q:
                    runs = sum(1 for w in self._workers if w.task is not None and not w.urgent)
                    if not urgent and runs >= self.capacity:
                        break  # the spare worker is kept for urgent tasks
                    idle = next((w for w in self._workers if w.task is None), None)
                    if idle is None:
                        if len(self._workers) >= self.capacity + 1:
                            break
                        idle = _Worker(self._ctx)
                        self._workers.append(idle)
                    key, fn, arg, fut = q.popleft()
                    if not fut.set_running_or_notify_cancel():
                        continue
                    idle.task, idle.urgent = (key, fut), urgent
                    try:
                        idle.conn.send((key, fn, arg))
                    except OSError as exc:
                        idle.task = None
                        fut.set_exception(WorkerLostError(f"cannot reach worker: {exc}"))

    def _loop(self) -> None:
        while True:
            with self._lock:
                if self._closed:
                    return
            self._assign()
            with self._lock:
                conns = {w.conn: w for w in self._workers}
                sentinels = {w.proc.sentinel: w for w in self._workers}
            ready = wait([self._wake_r, *conns, *sentinels], timeout=1.0)
            for r in ready:
                if r is self._wake_r:
                    while self._wake_r.poll():
                        self._wake_r.recv_bytes()
                elif r in conns:
                    self._receive(conns[r])  # type: ignore[index]
            for r in ready:
                if r in sentinels:
                    self._replace(sentinels[r])  # type: ignore[index]

    def _receive(self, w: _Worker) -> None:
        try:
            key, ok, value = w.conn.recv()
        except (EOFError, OSError):
            return  # the sentinel reports the death
        with self._lock:
            task, w.task = w.task, None
        if task is None or task[1].done():
            return
        if ok:
            task[1].set_result(value)
        else:
            task[1].set_exception(RuntimeError(value))

    def _replace(self, w: _Worker) -> None:
        if w.proc.is_alive():
            return
        w.proc.join(timeout=1)
        with self._lock:
            if w in self._workers:
                self._workers.remove(w)
            task, w.task = w.task, None
        if task is not None and not task[1].done():
            task[1].set_exception(WorkerLostError(
                f"worker process exited with code {w.proc.exitcode} during the run"))
