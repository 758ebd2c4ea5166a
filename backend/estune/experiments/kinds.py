"""Job kinds: what the command line and the job service need from each ``kind:`` of job file.

A kind is a class registered in :data:`KINDS` (``"module:Class"``, imported on first use) that
satisfies :class:`JobKind`. It declares a pydantic ``Options`` model for the job's ``options``
mapping, validated in full when the job is loaded (``runner.validate_job``: at submit, a bad
option is a 422 naming the field, e.g. ``options.scenario: ...``). Kinds that run as one unit
derive from :class:`WholeJobKind`; ``estimation`` (``runner.EstimationKind``) expands into
runs that the service schedules, stores and summarises one by one.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar, runtime_checkable

from pydantic import BaseModel, ConfigDict, ValidationError

from ..entries import is_entry, resolve
from .spec import JobError, JobSpec, format_validation_error

#: kind name -> "module:Class"; :func:`register_kind` adds one
KINDS: dict[str, str] = {
    "estimation": "estune.experiments.runner:EstimationKind",
    "identification": "estune.experiments.identification:IdentificationKind",
    "observability": "estune.experiments.observability_job:ObservabilityKind",
    "nnmhe": "estune.experiments.nnmhe_job:NNMHEKind",
    "window_sweep": "estune.experiments.window_sweep_job:WindowSweepKind",
    "control": "estune.experiments.control_job:ControlKind",
    "tuning": "estune.experiments.tuning_job:TuningKind",
}
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

Progress = Callable[[int, int, Any], None]
O = TypeVar("O", bound=BaseModel)


def validate_options(cls: type[O], job: JobSpec) -> O:
    """``job.options`` as ``cls`` (validators see the job as ``info.context["job"]``);
    ``JobError`` naming the field (``options.<key>: ...``)."""
    try:
        return cls.model_validate(job.options, context={"job": job})
    except ValidationError as exc:
        raise JobError(format_validation_error(exc, "options")) from None


@runtime_checkable
class JobKind(Protocol):
    """One kind of job. ``expand`` gives the runs the service stores one row each (``[]``: the
    job is one unit, run by ``run`` or, when ``fans_out``, by ``fan_out`` parts each run by
    ``run_part`` and a final ``combine``)."""

    name: str
    Options: type[BaseModel]
    #: True when ``fan_out``/``run_part``/``combine`` spread the job over several workers
    fans_out: bool

    def options(self, job: JobSpec) -> BaseModel:
        """The job's validated options; ``JobError`` naming the field (``options.<key>``)."""
        ...

    def server_limits(self, job: JobSpec, settings: Any) -> None:
        """Refuse (``JobError`` naming the field) what is over a server's limits (counted,
        nothing built): ``settings`` has ``max_runs_per_job`` and ``max_monte_carlo``."""
        ...

    def expand(self, job: JobSpec) -> list[Any]: ...

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        """The whole job in one process; with ``out_dir``, its results.json, report, figures
        and any other files."""
        ...

    def write_outputs(self, job: JobSpec, results: list[Any], out_dir: Path,
                      command: str = "") -> None:
        """What ``run`` left to write into ``out_dir`` (the CLI's ``command`` for the
        report)."""
        ...

    def fan_out(self, job: JobSpec, context: dict[str, Any]) -> list[Any]: ...

    def run_part(self, job: JobSpec, part: Any) -> Any: ...

    def combine(self, job: JobSpec, out_dir: Path | None, results: list[Any]) -> list[Any]: ...

    def summarise(self, job: JobSpec, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """The ``summary`` rows of a finished job from its run records."""
        ...

    def extra_runs(self, records: list[dict[str, Any]], stored: set[str]) -> list[dict[str, Any]]:
        """Records of a whole-job unit that become runs of their own (``stored``: the names
        of the unit's files the service stored), e.g. control trajectories for the 3-D view.
        Each has ``run_id`` and ``trace`` (the stored file name) beside its record fields."""
        ...


class NoOptions(BaseModel):
    """A kind without options: any key given is an error naming it."""

    model_config = ConfigDict(extra="forbid")


class WholeJobKind:
    """Base of kinds that run as one unit: ``Options`` validated with the job as context
    (``info.context["job"]`` in validators), no runs, no summary rows, no extra runs."""

    name: ClassVar[str] = ""
    Options: ClassVar[type[BaseModel]] = NoOptions
    fans_out: ClassVar[bool] = False

    def options(self, job: JobSpec) -> BaseModel:
        return validate_options(self.Options, job)

    def server_limits(self, job: JobSpec, settings: Any) -> None:
        return None

    def expand(self, job: JobSpec) -> list[Any]:
        return []

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        raise NotImplementedError(f"job kind {self.name!r} has no run()")

    def write_outputs(self, job: JobSpec, results: list[Any], out_dir: Path,
                      command: str = "") -> None:
        return None  # ``run`` wrote them

    def fan_out(self, job: JobSpec, context: dict[str, Any]) -> list[Any]:
        raise NotImplementedError(f"job kind {self.name!r} does not fan out")

    def run_part(self, job: JobSpec, part: Any) -> Any:
        raise NotImplementedError(f"job kind {self.name!r} does not fan out")

    def combine(self, job: JobSpec, out_dir: Path | None, results: list[Any]) -> list[Any]:
        raise NotImplementedError(f"job kind {self.name!r} does not fan out")

    def summarise(self, job: JobSpec, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return []

    def extra_runs(self, records: list[dict[str, Any]], stored: set[str]) -> list[dict[str, Any]]:
        return []


def register_kind(name: str, entry: str, *, replace: bool = False) -> None:
    """Register a job kind (``entry``: ``"module:Class"``); a malformed name or entry or a
    name taken (without ``replace``) raises ``ValueError``."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"kind: {name!r} must match {_NAME.pattern}")
    if not is_entry(entry):
        raise ValueError(f"kind {name}: entry {entry!r} must be 'module:Class'")
    if name in KINDS and not replace:
        raise ValueError(f"kind: {name!r} is registered already")
    KINDS[name] = entry
    job_kind.cache_clear()


@functools.cache
def job_kind(name: str) -> JobKind:
    """The registered kind ``name``; ``JobError`` naming ``kind`` when there is none, and a
    loud ``ImportError`` naming the entry when it does not resolve."""
    if name not in KINDS:
        raise JobError(f"kind: unknown job kind {name!r}; known: {sorted(KINDS)}")
    kind = resolve(KINDS[name], f"job kind {name!r}")()
    if not isinstance(kind, JobKind) or kind.name != name:
        raise TypeError(f"kind {name}: {KINDS[name]} is not a JobKind named {name!r}")
    return kind  # type: ignore[no-any-return]
