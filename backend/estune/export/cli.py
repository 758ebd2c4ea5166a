"""``estune export``: write a tuned estimator as portable code.

Errors are one line on stderr: exit 1 for a bad request (unknown tuning/run, bad file or
config), 2 for an estimator, configuration or target without an export path.
"""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)


@app.command("export")
def export_cmd(
    source: str = typer.Argument(..., metavar="SOURCE",
                                 help="a tuning JSON/YAML file {model, dataset, config}, a job "
                                      "file (with --label), an NNMHE model folder, the id or "
                                      "name of a stored tuning, a stored run id, or a stored "
                                      "nnmhe job id (with --label n10)"),
    target: str = typer.Option("c", "--target",
                               help="c (EKF, UKF, NNMHE, MHE with solver gn) or onnx (NNMHE)"),
    out: Path = typer.Option(..., "--out", help="output directory (created)"),
    dataset: str | None = typer.Option(None, "--dataset",
                                       help="tuning dataset (overrides the source's)"),
    label: str | None = typer.Option(None, "--label",
                                     help="the estimator entry of a job file, or the network "
                                          "of a stored nnmhe job, to export"),
    measure: bool = typer.Option(True, "--measure/--no-measure",
                                 help="build once to put code size, stack use and step time "
                                      "in the README (needs a C compiler)"),
) -> None:
    """Export a tuned estimator: C99 (a dependency-free library with a header, a Makefile, an
    example program, a manifest and a README) or ONNX (the NNMHE network)."""
    # stored tunings and runs live in the service's store: the CLI, the outermost layer, asks it
    from estune.api.export_sources import resolve

    from .source import ExportError, NotExportableError, check_exportable
    from .targets import export

    try:
        req = resolve(source, label=label)
        if dataset is not None:
            req.dataset = dataset
        check_exportable(str(req.config.get("estimator", "")), req.config, target)
        manifest = export(req, out, target=target, measure=measure)
    except NotExportableError as exc:
        _fail(str(exc), 2)
    except (ExportError, ValueError, OSError) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, 1)
    m = manifest.get("measured")
    extra = (f"; step {m['step_ns']:.0f} ns, .text {m['text_bytes']} B, stack "
             f"{m['stack_bytes']} B" if m else "")
    typer.echo(f"exported {manifest['estimator']} of {manifest['model']['name']} "
               f"({target}) to {out}{extra}")


def _fail(msg: str, code: int) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(code)
