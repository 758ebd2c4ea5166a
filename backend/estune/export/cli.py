"""``estune export``: write a tuned estimator as portable code.

Errors are one line on stderr: exit 1 for a bad request (unknown tuning/run, bad file or
config), 2 for an estimator or target without an export path yet.
"""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)

TARGETS = ("c",)


@app.command("export")
def export_cmd(
    source: str = typer.Argument(..., metavar="TUNING_FILE_OR_ID",
                                 help="a tuning JSON/YAML file {model, dataset, config}, a job "
                                      "file (with --label), the id or name of a stored "
                                      "tuning, or a stored run id"),
    target: str = typer.Option("c", "--target", help="what to write: c (EKF/UKF)"),
    out: Path = typer.Option(..., "--out", help="output directory (created)"),
    dataset: str | None = typer.Option(None, "--dataset",
                                       help="tuning dataset (overrides the source's)"),
    label: str | None = typer.Option(None, "--label",
                                     help="the estimator entry of a job file to export"),
    measure: bool = typer.Option(True, "--measure/--no-measure",
                                 help="build once to put code size, stack use and step time "
                                      "in the README (needs a C compiler)"),
) -> None:
    """Export a tuned EKF/UKF as a dependency-free C99 library with a header, a Makefile, an
    example program, a manifest and a README."""
    from .source import ExportError, NotExportableError, resolve

    if target not in TARGETS:
        _fail(f"--target: {target!r} is not implemented yet (available: {', '.join(TARGETS)})",
              2)
    try:
        req = resolve(source, label=label)
        if dataset is not None:
            req.dataset = dataset
        from .c_export import export_c

        manifest = export_c(req, out, measure=measure)
    except NotExportableError as exc:
        _fail(str(exc), 2)
    except (ExportError, ValueError, OSError) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 1)
    m = manifest.get("measured")
    extra = (f"; step {m['step_ns']:.0f} ns, .text {m['text_bytes']} B, stack "
             f"{m['stack_bytes']} B" if m else "")
    typer.echo(f"exported {manifest['estimator']} of {manifest['model']['name']} to {out}{extra}")


def _fail(msg: str, code: int) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(code)
