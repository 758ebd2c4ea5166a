"""The executor interface the job manager uses."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, Protocol


class WorkerLostError(RuntimeError):
    """The process or Dask worker running a task died; the task may be retried."""


class Executor(Protocol):
    #: how many tasks it runs at once (the manager keeps about this many in flight)
    capacity: int
    # optional ``draws_locally = True``: its workers share this machine's artifact store, so
    # the manager hands them the drawing of reports and figures, with ``submit(...,
    # urgent=True)`` (LocalPool: ahead of queued runs, on a spare worker; not Dask)

    def submit(self, key: str, fn: Callable[[Any], Any], arg: Any) -> Future[Any]:
        """Run ``fn(arg)`` somewhere; the future fails with WorkerLostError if the worker dies."""
        ...

    def cancel(self, key: str) -> None:
        """Stop a task: drop it if queued, stop its worker if it is running (best effort)."""
        ...

    def close(self) -> None: ...
