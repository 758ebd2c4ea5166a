"""MHE export (solver gn): the C99 export, built with gcc -std=c99 -O2 -Wall -Werror,
reproduces the Python MHE (``mhe.run``, the compiled Gauss–Newton run) on the bundled battery
dataset to 1e-9 relative for N = 10 and 20; configurations without an export path fail with
the field and the reason (exit 2, HTTP 422)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estune import estimators
from estune.estimators.compiled import compiler
from estune.export import NotExportableError, resolve
from estune.export.build import CFLAGS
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


def _build(export_dir: Path) -> None:
    cc = compiler()
    assert cc is not None
    for src in (f"{PREFIX}.c", f"{GEN}.c", "example.c"):
        subprocess.run([cc, *CFLAGS, "-c", src], cwd=export_dir, check=True,
                       capture_output=True)
    subprocess.run([cc, *CFLAGS, "-o", "example", "example.o", f"{PREFIX}.o", f"{GEN}.o",
                    "-lm"], cwd=export_dir, check=True, capture_output=True)


def _run_example(export_dir: Path, csv: str = "data.csv") -> np.ndarray:
    proc = subprocess.run(["./example", csv], cwd=export_dir, check=True,
                          capture_output=True, text=True)
    rows = proc.stdout.strip().splitlines()
    return np.array([[float(v) for v in r.split(",")] for r in rows[1:]])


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
    _build(out)
    return {"src": src, "out": out, "manifest": manifest}


def _assert_matches(C: np.ndarray, trace: Any) -> None:
    assert C.shape == (trace.T, trace.x_hat.shape[1] + 2)
    np.testing.assert_array_equal(C[:, 0], np.arange(trace.T))
    scale = np.maximum(np.abs(trace.x_hat).max(axis=0), 1e-300)
    err = np.abs(C[:, 1:-1] - trace.x_hat) / scale
    assert err.max() <= 1e-9, f"max relative deviation {err.max():.3g} per state {err.max(0)}"
    np.testing.assert_array_equal(C[:, -1].astype(int), trace.status)
    assert np.abs(trace.x_hat[-1] - trace.x_hat[0]).max() > 1e-3


@needs_cc
def test_c_reproduces_python_mhe(built: dict[str, Any]) -> None:
    p = prepare(resolve(str(built["src"])))
    trace = estimators.run(p.model, p.dataset, p.config)
    _assert_matches(_run_example(built["out"]), trace)
    m = built["manifest"]
    assert m["estimator"] == "mhe" and m["config"]["solver"] == "gn"
    from estune.estimators.mhe_problem import WindowSymbols

    assert m["window_row"]["length"] == WindowSymbols(p.config.N, 5, 1, 1).size
    header = (built["out"] / f"{PREFIX}.h").read_text()
    assert f"#define ESTUNE_N {p.config.N}" in header and "[1] SOC" in header
    assert "malloc" not in (built["out"] / f"{PREFIX}.c").read_text()


@needs_cc
def test_c_missing_measurements_match_python(built: dict[str, Any]) -> None:
    p = prepare(resolve(str(built["src"])))
    ds = p.dataset
    Z = np.array(ds.Z, float)
    Z[3:60:4] = np.nan
    Z[700:705] = np.inf
    holed = type(ds)(**{**{f: getattr(ds, f) for f in (
        "t", "U", "input_names", "output_names", "X", "state_names", "units", "provenance",
        "meta")}, "name": "battery-holes", "Z": Z})
    lines = (built["out"] / "data.csv").read_text().splitlines()
    rows = [lines[0]] + [f"{float(u)!r},{float(z)!r}" for u, z in zip(ds.U[:, 0], Z[:, 0],
                                                                     strict=True)]
    (built["out"] / "holes.csv").write_text("\n".join(rows) + "\n")
    C = _run_example(built["out"], "holes.csv")
    trace = estimators.run(p.model, holed, p.config)
    assert np.all(C[3:60:4, -1].astype(int) & 32)
    _assert_matches(C, trace)


@needs_cc
def test_cli_export_measured_readme(tmp_path: Path) -> None:
    src = tmp_path / "t.json"
    src.write_text(json.dumps({**BATTERY, "config": CONFIGS["fixed-N10"]}))
    out = tmp_path / "c"
    result = CliRunner().invoke(app, [str(src), "--out", str(out)])
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    m = manifest["measured"]
    assert m["text_bytes"] > 0 and m["stack_bytes"] > 0 and m["step_ns"] > 0
    assert m["python_per_sample_s"] > 0  # the Python estimator on the same data, for scale
    readme = (out / "README.md").read_text()
    assert f"{m['text_bytes']} bytes of .text" in readme and "Gauss-Newton" in readme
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
