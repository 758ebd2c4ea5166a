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
    workers: int = typer.Option(1, "--workers", "-j", min=1,
                                help="parallel workers sharing the study (local processes, "
                                "or the Dask cluster at ESTUNE_DASK_ADDRESS)"),
    server: str = typer.Option(None, "--server",
                               help="submit to a running estune server at this URL instead "
                               "(like `estune submit`; the study runs on its workers)"),
    token: str = typer.Option(None, envvar="ESTUNE_API_TOKEN", help="the server's token"),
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
        out_dir = out or Path("results") / job.job
        # the report names the command that made it
        flags = [f"--out {out_dir}"] + ([f"--trials {trials}"] if trials is not None else []) \
            + (["--storage URL"] if storage is not None else []) \
            + (["--fresh"] if fresh else []) + (["--quick"] if quick else []) \
            + ([f"-j {workers}"] if workers > 1 else [])
        options["command"] = f"estune tune {job_file} {' '.join(flags)}"
        job = job.model_copy(update={"options": options})
        if server:
            if quick or storage is not None or out is not None or workers > 1:
                raise JobError("--server: --quick, --storage, --out and -j are the server's "
                               "business; give --trials and --fresh only")
            raise typer.Exit(_submit(job, server, token))
        executor = _executor(workers) if workers > 1 else None
        try:
            records = run_job(job, out_dir, quick=quick, executor=executor)
        finally:
            if executor is not None:
                executor.close()
    except JobError as exc:
        typer.echo(f"error: {job_file}: {exc}", err=True)
        raise typer.Exit(2) from None
    for r in records:
        typer.echo(f"{r['run_id']}: score {r['metrics']['score']}")
    typer.echo(f"wrote {out_dir}/results.json and {out_dir}/report.md")


def _submit(job: Any, server: str, token: str | None) -> int:
    """POST the job to the server, follow it like ``estune submit``, print the best trial;
    the exit code (0 = the job succeeded)."""
    import httpx

    from estune.remote import detail, follow

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    base = server.rstrip("/")
    spec = job.model_dump(mode="json")
    study = spec["options"]["tune"].get("study_name", job.job)
    try:
        with httpx.Client(base_url=base, headers=headers, timeout=30) as c:
            r = c.post("/api/jobs", json={"spec": spec})
            if r.status_code >= 400:
                typer.echo(f"error: {detail(r)}", err=True)
                return 1
            job_id = r.json()["id"]
            typer.echo(f"{job_id} (study {study}: GET {base}/api/tuning/{study})")
            status = follow(c, job_id)
            view = c.get(f"/api/tuning/{study}").json()
    except httpx.HTTPError as exc:
        typer.echo(f"error: server: cannot reach {base}: {exc}", err=True)
        return 1
    best = view.get("best") or {}
    if best:
        typer.echo(f"best: trial {best['number']}, score {best['value']}")
    return 0 if status == "succeeded" else 1


class _MapOver:
    """``map`` over one of the service's executors (the tuning job's fan-out calls it)."""

    def __init__(self, executor: Any) -> None:
        self.executor = executor
        self.capacity = executor.capacity

    def map(self, fn: Any, *iterables: Any) -> list[Any]:
        (items,) = iterables  # one argument per task, as the executors take it
        futures = [self.executor.submit(f"tune-{i}", fn, it) for i, it in enumerate(items)]
        return [f.result() for f in futures]

    def close(self) -> None:
        self.executor.close()


def _executor(workers: int) -> _MapOver:
    """The Dask cluster at ESTUNE_DASK_ADDRESS (all its threads), else ``workers`` local
    processes."""
    import os

    address = os.environ.get("ESTUNE_DASK_ADDRESS")
    if address:
        from estune.execution.dask import DaskExecutor

        return _MapOver(DaskExecutor(address))
    from estune.execution.local import LocalPool

    return _MapOver(LocalPool(workers))
