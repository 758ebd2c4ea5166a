"""The ``estune`` command line. Each area owns its commands in its own module; this file only
assembles them, so adding a command never touches another area's code."""

from __future__ import annotations

import importlib
import json
import sys
from typing import Any

import typer

app = typer.Typer(help="estune: tune state estimators and controllers on vehicle and battery data.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)

# (module, attribute) of sub-command groups or single commands registered by each area
_GROUPS: list[tuple[str, str, str]] = [
    # (module, typer app attribute, group name or "" to merge its commands at top level)
    ("estune.data.cli", "app", "datasets"),
    ("estune.experiments.cli", "app", ""),
    ("estune.api.cli", "app", ""),
    ("estune.tuning.cli", "app", ""),
    ("estune.export.cli", "app", ""),
]


@app.command("models")
def models_cmd(as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the registered models with their states, inputs and outputs."""
    from estune.models import get_model, model_names

    infos = [get_model(n).describe() for n in model_names()]
    if as_json:
        typer.echo(json.dumps(infos, indent=2))
        return
    for m in infos:
        typer.echo(f"{m['name']:16s} {m['title']}")
        typer.echo("    states:  " + ", ".join(_fmt(v) for v in m["states"]))
        typer.echo("    inputs:  " + ", ".join(_fmt(v) for v in m["inputs"]))
        typer.echo("    outputs: " + ", ".join(_fmt(v) for v in m["outputs"]))


@app.command("estimators")
def estimators_cmd(as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the registered estimators and their configuration fields."""
    from estune.estimators import describe, estimator_names

    infos = [describe(n) for n in estimator_names()]
    if as_json:
        typer.echo(json.dumps(infos, indent=2))
        return
    for e in infos:
        fields = ", ".join(k for k in e["schema"].get("properties", {}) if k != "estimator")
        first = e["doc"].splitlines()[0] if e["doc"] else ""
        typer.echo(f"{e['name']:6s} {'quick' if e['quick'] else 'job  '}  {first}")
        typer.echo(f"       fields: {fields}")


def _fmt(v: dict[str, Any]) -> str:
    return f"{v['name']} [{v['unit']}]" if v["unit"] else v["name"]


def _register() -> None:
    for module, attr, group in _GROUPS:
        try:
            sub = getattr(importlib.import_module(module), attr)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("estune."):
                continue  # that area has not landed yet
            raise
        if group:
            app.add_typer(sub, name=group)
        else:
            for cmd in sub.registered_commands:
                app.registered_commands.append(cmd)
            for grp in sub.registered_groups:
                app.registered_groups.append(grp)


def main() -> None:
    _register()
    try:
        app()
    except KeyboardInterrupt:
        sys.exit(130)


if __name__ == "__main__":
    main()
