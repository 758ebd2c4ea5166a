"""``estune models ...``: list the models, add/remove/check user model files.

Errors are one line on stderr: exit 2 for a bad model file or argument, 1 otherwise.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NoReturn

import typer

app = typer.Typer(help="Models: built-in, plugins and your own model files.",
                  invoke_without_command=True, add_completion=False,
                  pretty_exceptions_enable=False)


def _fail(msg: str, code: int = 1) -> NoReturn:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(code)


def _read(file: Path) -> str:
    try:
        return file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        _fail(f"FILE: cannot read {file}: {getattr(exc, 'strerror', None) or exc}", 2)


def _fmt(v: dict[str, Any]) -> str:
    return f"{v['name']} [{v['unit']}]" if v["unit"] else v["name"]


def _list(as_json: bool) -> None:
    from estune.models import get_model, model_names

    infos = [get_model(n).describe() for n in model_names()]
    if as_json:
        typer.echo(json.dumps(infos, indent=2))
        return
    for m in infos:
        tag = "" if m["source"] == "builtin" else f"  ({m['source']})"
        typer.echo(f"{m['name']:16s} {m['title']}{tag}")
        typer.echo("    states:  " + ", ".join(_fmt(v) for v in m["states"]))
        typer.echo("    inputs:  " + ", ".join(_fmt(v) for v in m["inputs"]))
        typer.echo("    outputs: " + ", ".join(_fmt(v) for v in m["outputs"]))


@app.callback()
def models_cmd(ctx: typer.Context,
               as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the registered models with their states, inputs and outputs."""
    if ctx.invoked_subcommand is None:
        _list(as_json)


@app.command("list")
def list_cmd(as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the registered models (built-in, plugin, user)."""
    _list(as_json)


@app.command("check")
def check_cmd(file: Path = typer.Argument(..., help="a model file (YAML or JSON)")) -> None:
    """Check a model file without storing it: every problem, one line each."""
    from estune.models.user_models import validate_model_text

    cls, errs = validate_model_text(_read(file))
    if cls is None:
        for e in errs:
            typer.echo(f"error: {file}: {e}", err=True)
        raise typer.Exit(2)
    typer.echo(f"ok: {cls.name} ({len(cls.states)} states, {len(cls.inputs)} inputs, "
               f"{len(cls.outputs)} outputs, {'continuous' if cls.continuous else 'discrete'})")


@app.command("add")
def add_cmd(file: Path = typer.Argument(..., help="a model file (YAML or JSON)"),
            overwrite: bool = typer.Option(False, "--overwrite",
                                           help="replace a user model of that name")) -> None:
    """Store a model file as a user model (ESTUNE_DATA_DIR/models/NAME.yaml)."""
    from estune.models.declarative import ModelFileError
    from estune.models.user_models import ModelExistsError, add_model

    try:
        name = add_model(_read(file), overwrite=overwrite)
    except ModelFileError as exc:
        _fail(f"{file}: {exc}", 2)
    except ModelExistsError as exc:
        _fail(str(exc))
    except ValueError as exc:
        _fail(str(exc), 2)
    typer.echo(f"added user model {name}")


@app.command("remove")
def remove_cmd(name: str = typer.Argument(..., help="a user model's name")) -> None:
    """Delete a user model."""
    from estune.models.user_models import remove_model

    try:
        remove_model(name)
    except KeyError:
        _fail(f"NAME: no model named {name!r}", 2)
    except ValueError as exc:
        _fail(str(exc), 2)
    typer.echo(f"removed user model {name}")
