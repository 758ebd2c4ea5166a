"""The ``estune`` command line. Each area owns its commands in its own module; this file only
assembles them, so adding a command never touches another area's code."""

from __future__ import annotations

import importlib
import json
import sys

import typer

app = typer.Typer(help="estune: tune state estimators and controllers on vehicle and battery data.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)

# (module, attribute) of sub-command groups or single commands registered by each area
_GROUPS: list[tuple[str, str, str]] = [
    # (module, typer app attribute, group name or "" to merge its commands at top level)
    ("estune.data.cli", "app", "datasets"),
    ("estune.models.cli", "app", "models"),
    ("estune.experiments.cli", "app", ""),
    ("estune.api.cli", "app", ""),
    ("estune.tuning.cli", "app", ""),
    ("estune.export.cli", "app", ""),
]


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


_registered: list[bool] = []


def _register() -> None:
    if _registered:  # once per process (tests call it too)
        return
    _registered.append(True)
    for module, attr, group in _GROUPS:
        sub = getattr(importlib.import_module(module), attr)
        if group:
            app.add_typer(sub, name=group)
        else:
            for cmd in sub.registered_commands:
                app.registered_commands.append(cmd)
            for grp in sub.registered_groups:
                app.registered_groups.append(grp)


def _report_plugin_errors() -> None:
    """A plugin or user model file that failed is one line at start-up, never hidden."""
    from estune.models import plugin_errors

    for line in plugin_errors():
        typer.echo(f"warning: {line}", err=True)


def main() -> None:
    _register()
    _report_plugin_errors()
    try:
        app()
    except KeyboardInterrupt:
        sys.exit(130)


if __name__ == "__main__":
    main()
