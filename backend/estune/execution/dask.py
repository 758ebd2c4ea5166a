"""Runs on a Dask cluster (``ESTUNE_DASK_ADDRESS``): the same task functions, submitted with
``distributed.Client``. Dask reschedules a task whose worker dies; when it gives up
(KilledWorker) the run is reported as WorkerLostError so the manager's retry limit applies."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from .base import WorkerLostError


class DaskExecutor:
    def __init__(self, address: str, timeout_s: float = 10.0) -> None:
        from distributed import Client

        self.client = Client(address, timeout=timeout_s, set_as_default=False)
        info = self.client.scheduler_info()
        threads = sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values())
        self.capacity = max(1, threads)
        self._futures: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._n = 0

    def submit(self, key: str, fn: Callable[[Any], Any], arg: Any) -> Future[Any]:
        out: Future[Any] = Future()
        out.set_running_or_notify_cancel()
        with self._lock:
            self._n += 1
            dkey = f"estune-{key}-{self._n}"
        fut = self.client.submit(fn, arg, key=dkey, pure=False)
        with self._lock:
            self._futures[key] = fut

        def done(f: Any) -> None:
            with self._lock:
                self._futures.pop(key, None)
            if out.done():
                return
            try:
                out.set_result(f.result())
            except Exception as exc:
                from distributed.scheduler import KilledWorker

                if isinstance(exc, KilledWorker) or f.status == "lost":
                    out.set_exception(WorkerLostError(f"dask worker lost: {exc}"))
                elif f.cancelled():
                    out.set_exception(WorkerLostError("cancelled"))
                else:
                    out.set_exception(RuntimeError(f"{type(exc).__name__}: {exc}"))

        fut.add_done_callback(done)
        return out

    def cancel(self, key: str) -> None:
        with self._lock:
            fut = self._futures.pop(key, None)
        if fut is not None:
            self.client.cancel(fut)

    def close(self) -> None:
        self.client.close(timeout=5)
