"""Jobs spread over several workers: a job kind with ``fans_out`` (experiments/kinds.py) and
``fan_out(job, context) -> [part]``, ``run_part(job, part) -> result`` and ``combine(job,
out_dir, [result]) -> records`` (e.g. experiments/tuning_job.py: one part per worker, each
running trials of the same Optuna study) is run by the manager as one unit per part plus a
final combine unit, all with the usual retry, cancel and time-limit handling. A new kind only
defines the three methods; the manager needs no change.

``fan_out`` runs in the manager's thread (keep it cheap: database work, no estimator runs);
parts and combine run on the executor. A lost worker's part is submitted again as it was:
parts must be safe to repeat (the tuning study's trial queue makes them so)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class FanOut:
    """One fanned-out job in flight: its parts, the results so far, lost-worker counts."""

    spec: dict[str, Any]  # the job spec as JSON (what workers load)
    run_id: str  # the job's single store row ("<job id>:job")
    parts: list[Any]
    results: dict[int, Any] = field(default_factory=dict)
    losses: dict[tuple[str, int], int] = field(default_factory=dict)

    def payload(self, stage: str, part: int, data_dir: str) -> tuple[Any, tuple[Any, ...],
                                                                       dict[str, Any]]:
        """The ``tasks.call`` payload of a part or of the combine step."""
        from .tasks import run_job_combine, run_job_part

        if stage == "combine":
            ordered = [self.results[i] for i in range(len(self.parts))]
            return (run_job_combine, (self.spec, ordered), {"data_dir": data_dir})
        return (run_job_part, (self.spec, self.parts[part]), {"data_dir": data_dir})

    def lost(self, stage: str, part: int) -> int:
        """Count a lost worker for this part (or the combine step); returns the count."""
        key = (stage, part)
        self.losses[key] = self.losses.get(key, 0) + 1
        return self.losses[key]

    def describe(self, part: int) -> str:
        res = self.results.get(part)
        if isinstance(res, dict) and "trials" in res:
            return f"{res['trials']} trials on {res.get('worker', '?')}"
        return "done"


def start(spec: Any, run_id: str, context: dict[str, Any]) -> FanOut | str | None:
    """The parts of a job whose kind fans out; None if it does not (runs as one unit), or a
    message when ``fan_out`` fails (bad options, storage unreachable)."""
    from estune.experiments.kinds import job_kind

    kind = job_kind(spec.kind)
    if not kind.fans_out:
        return None
    try:
        parts = list(kind.fan_out(spec, context))
    except Exception as exc:  # reported on the job, never kills the manager loop
        return f"fan_out: {exc}"
    if not parts:
        return "fan_out: the job has no parts to run"
    return FanOut(spec.model_dump(mode="json"), run_id, parts)
