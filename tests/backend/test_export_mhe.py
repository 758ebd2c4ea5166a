"""MHE export (solver gn): the C99 export, built with gcc -std=c99 -O2 -Wall -Werror,
reproduces the Python MHE (``mhe.run``, the compiled Gauss–Newton run) on the bundled battery
dataset to 1e-9 relative for N = 10 and 20; configurations without an export path fail with
the field and the reason (exit 2, HTTP 422)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import export_helpers as eh
import numpy as np
import pytest
from estune import estimators
from estune.estimators.compiled import compiler
from estune.export import NotExportableError, resolve
from estune.export.c_export import prepare
from estune.export.cli import app
from estune.export.mhe_export import GEN, PREFIX
from estune.export.targets import export
from typer.testing import CliRunner

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler")

BATTERY = {"model": {"name": "battery"}, "dataset": "battery-soc-sim"}
X0 = [0.0, 0.9, 0.05, 0.05, 500.0]
CONFIGS = {
    # the thesis tuning: fixed arrival weight ρ, window N = 10
    "fixed-N10": {"estimator": "mhe", "N": 10, "rho": [1.0e-8, 10.0, 1.0e-8, 1.0e-8, 1.0e-8],
                  "solver": "gn", "x0": X0},
    # EKF arrival recursion, window N = 20, single shooting
    "ekf-N20": {"estimator": "mhe", "N": 20, "P": [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e-6],
                "Q": [7.5e+5], "solver": "gn", "arrival": "ekf",
                "arrival_Q": [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2],
                "formulation": "single_shooting", "x0": X0},
}


@pytest.fixture(scope="module", params=sorted(CONFIGS))
def built(request: pytest.FixtureRequest,
          tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One export per configuration, compiled once for the module."""
    if compiler() is None:
        pytest.skip("no C compiler")
    tmp = tmp_path_factory.mktemp(f"mhe-{request.param}")
    src = tmp / "tuning.json"
    src.write_text(json.dumps({**BATTERY, "config": CONFIGS[request.param]}))
    out = tmp / "export"
    manifest = export(resolve(str(src)), out, target="c", measure=False)
    eh.build_example(out, PREFIX, GEN)
    return {"src": src, "out": out, "manifest": manifest}


def _assert_matches(C: np.ndarray, trace: Any) -> None:
    eh.assert_matches(C, trace, 1e-9)
    assert np.abs(trace.x_hat[-1] - trace.x_hat[0]).max() > 1e-3


@needs_cc
def test_c_reproduces_python_mhe(built: dict[str, Any]) -> None:
    p = prepare(resolve(str(built["src"])))
    trace = estimators.run(p.model, p.dataset, p.config)
    _assert_matches(eh.run_example(built["out"]), trace)
    m = built["manifest"]
    assert m["estimator"] == "mhe" and m["config"]["solver"] == "gn"
    from estune.estimators.mhe_problem import WindowSymbols

    assert m["window_row"]["length"] == WindowSymbols(p.config.N, 5, 1, 1).size
    header = (built["out"] / f"{PREFIX}.h").read_text()
    assert f"#define ESTUNE_N {p.config.N}" in header and "[1] SOC" in header
    assert "malloc" not in (built["out"] / f"{PREFIX}.c").read_text()


@needs_cc
def test_c_missing_measurements_match_python(built: dict[str, Any]) -> None:
    C, trace = eh.run_with_holes(built["out"], built["src"],
                                 [(np.s_[3:60:4], np.nan), (np.s_[700:705], np.inf)])
    assert np.all(C[3:60:4, -1].astype(int) & 32)
    _assert_matches(C, trace)


@needs_cc
def test_cli_export_measured_readme(tmp_path: Path) -> None:
    src = tmp_path / "t.json"
    src.write_text(json.dumps({**BATTERY, "config": CONFIGS["fixed-N10"]}))
    _, readme = eh.cli_export_measured([str(src)], tmp_path / "c", PREFIX, GEN)
    assert "Gauss-Newton" in readme
    # (the Makefile is the EKF export's, built by test_export_c and test_export_nnmhe)


@pytest.mark.parametrize(("config", "needle"), [
    ({"solver": "ipopt"}, "config.solver: MHE with solver 'ipopt' cannot be exported"),
    ({"solver": "sqp"}, "config.solver: MHE with solver 'sqp' cannot be exported"),
    ({}, "config.solver: MHE with solver 'ipopt'"),  # the default solver
    ({"solver": "gn", "process_weight": [1.0] * 5},
     "config.process_weight: MHE with process-noise terms cannot be exported"),
])
def test_unexportable_mhe_names_the_field(tmp_path: Path, config: dict[str, Any],
                                          needle: str) -> None:
    src = tmp_path / "t.json"
    src.write_text(json.dumps({**BATTERY, "config": {"estimator": "mhe", "N": 10, **config}}))
    result = CliRunner().invoke(app, [str(src), "--out", str(tmp_path / "x")])
    assert result.exit_code == 2, result.output
    assert needle in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
    with pytest.raises(NotExportableError):
        export(resolve(str(src)), tmp_path / "y")
    from estune.api.app import create_app
    from estune.settings import Settings
    from fastapi.testclient import TestClient

    app_ = create_app(Settings(data_dir=tmp_path / "d", frontend_dist=tmp_path / "none"),
                      start_jobs=False)
    with TestClient(app_) as c:
        r = c.post("/api/exports", json={"tuning": {**BATTERY, "config": {
            "estimator": "mhe", "N": 10, **config}}})
    assert r.status_code == 422, r.text
    assert needle in r.json()["detail"]
    assert r.json()["errors"][0]["field"] == needle.split(":", 1)[0]


def test_api_exports_mhe_zip(tmp_path: Path) -> None:
    import io
    import zipfile

    from estune.api.app import create_app
    from estune.settings import Settings
    from fastapi.testclient import TestClient

    app_ = create_app(Settings(data_dir=tmp_path / "d", frontend_dist=tmp_path / "none"),
                      start_jobs=False)
    with TestClient(app_) as c:
        r = c.post("/api/exports", json={"tuning": {**BATTERY, "config": CONFIGS["fixed-N10"]}})
    assert r.status_code == 200, r.text
    assert "estune-mhe-battery.zip" in r.headers["content-disposition"]
    names = zipfile.ZipFile(io.BytesIO(r.content)).namelist()
    assert f"estune-mhe-battery/{GEN}.c" in names and "estune-mhe-battery/manifest.json" in names


@pytest.mark.parametrize(("config", "target", "ok", "field"), [
    ({"estimator": "mhe", "solver": "gn"}, "c", True, None),
    ({"estimator": "mhe", "solver": "ipopt"}, "c", False, "config.solver"),
    ({"estimator": "nnmhe", "model_dir": "x"}, "onnx", True, None),
    ({"estimator": "ekf"}, "onnx", False, "config.estimator"),
])
def test_api_check_says_what_is_exportable(tmp_path: Path, config: dict[str, Any], target: str,
                                           ok: bool, field: str | None) -> None:
    from estune.api.app import create_app
    from estune.settings import Settings
    from fastapi.testclient import TestClient

    app_ = create_app(Settings(data_dir=tmp_path / "d", frontend_dist=tmp_path / "none"),
                      start_jobs=False)
    with TestClient(app_) as c:
        r = c.post("/api/exports/check", json={"config": config, "target": target})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["exportable"] is ok and body["field"] == field
    assert "mhe" in body["targets"]["c"] and body["targets"]["onnx"] == ["nnmhe"]
