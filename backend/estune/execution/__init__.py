"""Where runs execute: a local pool of worker processes (default) or a Dask cluster, behind
one small interface, and the job manager that drives them from the store."""

from .base import Executor, WorkerLostError

__all__ = ["Executor", "WorkerLostError"]
