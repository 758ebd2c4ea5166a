"""``estune run JOB.yaml --out DIR``: run a job file, print the results table.

Exit codes: 0 all runs ok, 1 some runs failed, 2 the job file is invalid (one line, no
traceback)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

import typer

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)


@app.callback()
def _group() -> None:
    """Run job files (merged into the top-level ``estune`` command)."""


@app.command("run")
def run_cmd(
    job_file: Path = typer.Argument(..., help="job file (YAML), e.g. jobs/quarter-car-slip.yaml"),
    out: Path = typer.Option(None, "--out", "-o",
                             help="output folder (default: results/<job>)"),
    quick: bool = typer.Option(False, "--quick", help="reduced run (the job's quick: section)"),
    workers: int = typer.Option(1, "--workers", "-j", min=1,
                                help="processes for the runs (1 = in this process)"),
) -> None:
    """Run a job file and write results.json, report.md and figures into --out."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    from .runner import load_job, run_job
    from .spec import JobError

    err = Console(stderr=True)
    try:
        job = load_job(job_file)
    except JobError as exc:
        typer.echo(f"error: {job_file}: {exc}", err=True)  # one line, never wrapped
        raise typer.Exit(2) from None
    out_dir = out or Path("results") / job.job
    command = "estune run " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 2 else f"estune run {job_file} --out {out_dir}"
    failures: list[Any] = []
    with Progress("[progress.description]{task.description}", BarColumn(),
                  MofNCompleteColumn(), TimeElapsedColumn(), console=err,
                  transient=False) as bar:
        task = bar.add_task(job.job, total=None)

        def progress(done: int, total: int, res: Any) -> None:
            bar.update(task, completed=done, total=total)
            if getattr(res, "status", "ok") != "ok":
                failures.append(res)

        executor = None
        if workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            executor = ProcessPoolExecutor(max_workers=workers)
        try:
            results = run_job(job, out_dir, progress=progress, executor=executor, quick=quick,
                              command=command)
        except JobError as exc:  # job-kind options are checked when the kind runs
            typer.echo(f"error: {job_file}: {exc}", err=True)
            raise typer.Exit(2) from None
        finally:
            if executor is not None:
                executor.shutdown()
    _print_table(job, results)
    Console().print(f"wrote {out_dir}/results.json and {out_dir}/report.md")
    if failures:
        for f in failures[:5]:
            typer.echo(f"failed: {f.run.estimator.label} noise={f.run.noise:g} "
                       f"seed={f.run.seed}: {f.reason}", err=True)
        raise typer.Exit(1)


def _print_table(job: Any, results: list[Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    from .prose import fmt
    from .results import DEFINITIONS
    from .runner import summarise

    # the conventional ARMSE always; any metric with a published value beside it
    rows = [r for r in summarise(job, results)
            if r["metric"] in ("armse", "error_pct", "time_per_sample_s")
            or r.get("published") is not None]
    table = Table(title=job.title or job.job, caption=DEFINITIONS.replace("`", ""))
    for col in ("label", "noise", "variable", "metric", "mean", "std", "n", "published",
                "ratio"):
        table.add_column(col, no_wrap=col in ("label", "metric"))
    for r in rows:
        table.add_row(r["label"], fmt(r["noise"]), r["variable"] or "–", r["metric"],
                      fmt(r["mean"]), fmt(r["std"]), str(r["n"]), fmt(r["published"]),
                      fmt(r["ratio"]))
    console = Console()
    console.width = max(console.width, 130)  # a pipe reports 80 columns: keep rows whole
    console.print(table)
