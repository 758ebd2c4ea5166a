"""``estune tune jobs/tune-*.yaml [--out DIR] [--trials N]``: run a tuning job.

Exit codes: 0 done, 2 the job file is invalid (one line naming the field, no traceback)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)


@app.callback()
def _group() -> None:
    """Automatic tuning (merged into the top-level ``estune`` command)."""


@app.command("tune")
def tune_cmd(
    job_file: Path = typer.Argument(..., help="tuning job file, e.g. jobs/tune-battery.yaml"),
    out: Path = typer.Option(None, "--out", "-o", help="output folder (default: results/<job>)"),
    trials: int = typer.Option(None, "--trials", "-n", min=1,
                               help="total trials of the study (overrides the job's n_trials)"),
    storage: str = typer.Option(None, "--storage",
                                help="Optuna RDB URL (default: sqlite in ESTUNE_DATA_DIR)"),
    fresh: bool = typer.Option(False, "--fresh", help="delete a stored study of that name first"),
    quick: bool = typer.Option(False, "--quick", help="reduced run (the job's quick: section)"),
) -> None:
    """Tune an estimator as the job says; write results.json and report.md into --out."""
    from estune.experiments.runner import load_job, run_job
    from estune.experiments.spec import JobError

    try:
        job = load_job(job_file)
        if job.kind != "tuning":
            raise JobError(f"kind: {job.kind!r} is not a tuning job (use `estune run`)")
        options: dict[str, Any] = dict(job.options)
        tune = dict(options.get("tune") or {})
        if trials is not None:
            tune["n_trials"] = trials
        if storage is not None:
            tune["storage"] = storage
        options["tune"] = tune
        if fresh:
            options["fresh"] = True
        job = job.model_copy(update={"options": options})
        out_dir = out or Path("results") / job.job
        records = run_job(job, out_dir, quick=quick)
    except JobError as exc:
        typer.echo(f"error: {job_file}: {exc}", err=True)
        raise typer.Exit(2) from None
    for r in records:
        typer.echo(f"{r['run_id']}: score {r['metrics']['score']}")
    typer.echo(f"wrote {out_dir}/results.json and {out_dir}/report.md")
