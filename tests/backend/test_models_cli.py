"""`estune models` lists the models with their declarations."""

from __future__ import annotations

import json

from estune.cli import _register, app
from typer.testing import CliRunner

_register()  # `models` is a command group of its own module


def test_models_cli_lists_the_models_as_json() -> None:
    res = CliRunner().invoke(app, ["models", "--json"])
    assert res.exit_code == 0, res.output
    infos = {m["name"]: m for m in json.loads(res.output)}
    for name in ("battery", "quarter_car", "ev_longitudinal"):
        assert name in infos
    ev = infos["ev_longitudinal"]
    assert [s["name"] for s in ev["states"]] == ["v", "omega1", "omega2", "omega3", "omega4",
                                                 "mu_p"]
    assert ev["substeps"] == 5 and ev["Ts"] == 0.002
    assert ev["derived"] == ["slip1", "slip2", "slip3", "slip4"]
    bat = infos["battery"]
    assert bat["continuous"] is False and bat["Ts"] == 10.0
    assert len(bat["params"]["ocv_coeffs"]) >= 2
    qc = infos["quarter_car"]
    assert [o["name"] for o in qc["outputs"]] == ["omega"]
    assert qc["params"]["tyre"] == "burckhardt"


def test_models_cli_text() -> None:
    res = CliRunner().invoke(app, ["models"])
    assert res.exit_code == 0, res.output
    assert "ev_longitudinal" in res.output and "mu_p" in res.output
