"""C export of tuned EKF/UKF: the exported C99, built with gcc -std=c99 -O2 -Wall -Werror,
reproduces the Python filter on the bundled battery dataset; bad requests fail clearly."""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any

import export_helpers as eh
import numpy as np
import pytest
from estune import estimators
from estune.estimators.compiled import compiler
from estune.export import ExportError, NotExportableError, resolve
from estune.export.c_export import GEN, PREFIX, export_c, prepare
from estune.export.cli import app
from typer.testing import CliRunner

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler")

BATTERY = {"model": {"name": "battery"}, "dataset": "battery-soc-sim",
           "metrics": {"rmse": {"SOC": 1.0e-3}}}
EKF = {"estimator": "ekf", "x0": [0.0, 0.9, 0.05, 0.05, 500.0],
       "P0": [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e+6],
       "Q": [1.0e-10, 1.0e-12, 1.0e-10, 1.0e-10, 1.0e-2], "R": [1.0e-6]}
UKF = {"estimator": "ukf", "sigma_points": "merwe", "alpha": 0.5, "x0": EKF["x0"],
       "P0": EKF["P0"], "Q": EKF["Q"], "R": [1.0e-6]}


def _tuning_file(tmp_path: Path, config: dict[str, Any], **extra: Any) -> Path:
    path = tmp_path / f"tuning-{config['estimator']}.json"
    path.write_text(json.dumps({**BATTERY, "config": config, **extra}))
    return path


def _build_and_run(export_dir: Path, csv: str = "data.csv") -> np.ndarray:
    eh.build_example(export_dir, PREFIX, GEN)
    return eh.run_example(export_dir, csv)


def _assert_matches_python(out: np.ndarray, src: Path) -> None:
    p = prepare(resolve(str(src)))
    trace = estimators.run(p.model, p.dataset, p.config)
    eh.assert_matches(out, trace, 1e-9)
    # the filter moved away from its prior: a broken step would not pass by accident
    assert np.abs(trace.x_hat[-1] - trace.x_hat[0]).max() > 1e-3


@needs_cc
@pytest.mark.parametrize("config", [EKF, UKF], ids=["ekf", "ukf"])
def test_exported_c_reproduces_python(tmp_path: Path, config: dict[str, Any]) -> None:
    src = _tuning_file(tmp_path, config)
    out_dir = tmp_path / "export"
    manifest = export_c(resolve(str(src)), out_dir, measure=False)
    out = _build_and_run(out_dir)
    _assert_matches_python(out, src)
    assert manifest["estimator"] == config["estimator"]
    assert manifest["config"]["Q"] == config["Q"]


@needs_cc
def test_missing_measurements_match_python(tmp_path: Path) -> None:
    """NaN measurement channels are masked the same way in C as in Python."""
    from estune.data.registry import load_dataset, save_dataset

    ds = load_dataset("battery-soc-sim")
    Z = np.array(ds.Z, float)
    Z[5:40:3] = np.nan
    save_dataset(eh.with_measurements(ds, Z))
    src = tmp_path / "t.json"
    src.write_text(json.dumps({**BATTERY, "dataset": "battery-holes", "config": EKF}))
    export_c(resolve(str(src)), tmp_path / "e", measure=False)
    out = _build_and_run(tmp_path / "e")
    assert np.all(out[5:40:3, -1].astype(int) & 32)
    _assert_matches_python(out, src)


@needs_cc
def test_export_files_manifest_and_measured_readme(tmp_path: Path) -> None:
    from estune.data.registry import load_dataset

    src = _tuning_file(tmp_path, EKF)
    out_dir = tmp_path / "export"
    manifest, readme = eh.cli_export_measured([str(src), "--target", "c"], out_dir, PREFIX, GEN)
    ds = load_dataset("battery-soc-sim")
    assert manifest["dataset"] == {"name": "battery-soc-sim", "checksum": ds.checksum(),
                                   "samples": len(ds.t)}
    assert manifest["config"]["P0"] == EKF["P0"] and manifest["metrics"] == BATTERY["metrics"]
    assert manifest["model"]["params"]["C_n"] == ds.meta["model_params"]["battery"]["C_n"]
    assert "stack use" in readme
    header = (out_dir / f"{PREFIX}.h").read_text()
    assert "[1] SOC" in header and "U_t [V]" in header and "malloc" not in (
        out_dir / f"{PREFIX}.c").read_text()
    eh.assert_makefile_builds(out_dir)


def test_stored_tuning_resolves(tmp_path: Path) -> None:
    from estune.store.db import Database
    from estune.store.tables import Tuning

    url = f"sqlite:///{tmp_path / 'estune.db'}"
    db = Database(url)
    with db.session() as s:
        s.add(Tuning(id=uuid.uuid4().hex, name="battery ekf", model="battery",
                     estimator="ekf", dataset="battery-soc-sim", config=EKF,
                     model_params={"eta": 0.99}, metrics={"rmse": {"SOC": 2e-3}}))
    db.dispose()
    from estune.api.export_sources import resolve as resolve_stored

    req = resolve_stored("battery ekf", database_url=url)
    assert req.model == "battery" and req.dataset == "battery-soc-sim"
    assert req.config == EKF and req.model_params == {"eta": 0.99}
    assert req.origin.startswith("tuning:")
    with pytest.raises(ExportError, match="no tuning file, stored tuning or run"):
        resolve_stored("no-such-tuning", database_url=url)


def test_stored_run_resolves_with_its_job_model(tmp_path: Path) -> None:
    from estune.store.db import Database
    from estune.store.tables import Job, Run

    url = f"sqlite:///{tmp_path / 'estune.db'}"
    db = Database(url)
    with db.session() as s:
        s.add(Job(id="a" * 32, name="battery", spec={"model": {"name": "battery", "Ts": 10.0,
                                                               "params": {"eta": 0.98}}},
                  time_limit_s=60.0, software_version="test"))
        s.flush()
        s.add(Run(id="run-1", job_id="a" * 32, run_id="r1", estimator="ekf", model="battery",
                  dataset="battery-soc-sim", config=EKF, status="ok",
                  record={"schema_version": 2, "metrics": {"rmse": {"SOC": 3e-3}}}))
        # a run stored before schema 2: its rmse was the thesis's time mean of RMSE(t)
        s.add(Run(id="run-v1", job_id="a" * 32, run_id="r0", estimator="ekf", model="battery",
                  dataset="battery-soc-sim", config=EKF, status="ok",
                  record={"metrics": {"rmse": {"SOC": 4e-3}}}))
    db.dispose()
    from estune.api.export_sources import resolve as resolve_stored

    req = resolve_stored("run-1", database_url=url)
    assert (req.model, req.Ts, req.model_params) == ("battery", 10.0, {"eta": 0.98})
    assert req.metrics == {"rmse": {"SOC": 3e-3}} and req.origin == "run:run-1"
    assert prepare(req).model.p.eta == 0.98
    assert resolve_stored("run-v1", database_url=url).metrics == {"rmse_thesis": {"SOC": 4e-3}}


def test_stored_run_on_simulated_data_regenerates_its_realisation(tmp_path: Path) -> None:
    from estune.experiments.runner import build_dataset
    from estune.experiments.spec import DatasetSpec
    from estune.store.db import Database
    from estune.store.tables import Job, Run

    data = {"simulate": "battery-soc", "options": {"duration": 2000.0}}
    url = f"sqlite:///{tmp_path / 'estune.db'}"
    db = Database(url)
    with db.session() as s:
        s.add(Job(id="b" * 32, name="sim", spec={"model": {"name": "battery"}, "dataset": data},
                  time_limit_s=60.0, software_version="test"))
        s.flush()
        s.add(Run(id="run-2", job_id="b" * 32, run_id="r2", estimator="ekf", model="battery",
                  dataset="sim:battery-soc", config=EKF, status="succeeded", seed=7,
                  noise="0.01"))
    db.dispose()
    from estune.api.export_sources import resolve as resolve_stored

    req = resolve_stored("run-2", database_url=url)
    p = prepare(req)  # "sim:battery-soc" is no registry name: the realisation is rebuilt
    expected = build_dataset(DatasetSpec.model_validate(data), 0.01, 7, 10**9)
    np.testing.assert_array_equal(p.dataset.Z, expected.Z)
    assert not np.array_equal(p.dataset.Z, build_dataset(DatasetSpec.model_validate(data),
                                                         0.01, 8, 10**9).Z)


@pytest.mark.parametrize(("estimator", "code", "needle"), [
    ("mhe", 2, "config.solver: MHE with solver 'ipopt' cannot be exported"),
    ("ls", 2, "config.estimator: ls has no c export path"),
])
def test_unexportable_estimators_fail_in_one_line(tmp_path: Path, estimator: str, code: int,
                                                  needle: str) -> None:
    src = _tuning_file(tmp_path, {"estimator": estimator})
    result = CliRunner().invoke(app, [str(src), "--out", str(tmp_path / "x")])
    assert result.exit_code == code
    assert needle in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
    with pytest.raises(NotExportableError):
        prepare(resolve(str(src)))


@pytest.mark.parametrize(("args", "needle"), [
    (["no-such-run"], "'no-such-run' is no tuning file"),
    (["missing.yaml"], "no such file missing.yaml"),
    (["{src}", "--dataset", "no-such-dataset"], "dataset:"),
    (["{src}", "--target", "onnx"], "config.estimator: ekf has no onnx export path"),
    (["{src}", "--target", "wasm"], "target: 'wasm' is not an export target"),
])
def test_bad_requests_fail_in_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    src = _tuning_file(tmp_path, EKF)
    argv = [a.replace("{src}", str(src)) for a in args] + ["--out", str(tmp_path / "x")]
    result = CliRunner().invoke(app, argv)
    assert result.exit_code != 0
    assert needle in result.output and len(result.output.strip().splitlines()) == 1


def test_bad_config_names_the_field(tmp_path: Path) -> None:
    src = _tuning_file(tmp_path, {**EKF, "R": [-1.0]})
    with pytest.raises(ExportError, match=r"^config\.R"):
        prepare(resolve(str(src)))


def _client(tmp_path: Path) -> Any:
    from estune.api.app import create_app
    from estune.settings import Settings
    from fastapi.testclient import TestClient

    return TestClient(create_app(Settings(data_dir=tmp_path / "estune-data",
                                          frontend_dist=tmp_path / "none"), start_jobs=False))


def test_api_exports_a_zip_of_the_same_files(tmp_path: Path) -> None:
    import io
    import zipfile

    with _client(tmp_path) as c:
        r = c.post("/api/exports", json={"tuning": {**BATTERY, "config": EKF}})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "application/zip"
        assert "estune-ekf-battery.zip" in r.headers["content-disposition"]
        names = zipfile.ZipFile(io.BytesIO(r.content)).namelist()
        assert f"estune-ekf-battery/{PREFIX}.h" in names
        assert f"estune-ekf-battery/{GEN}.c" in names
        assert "estune-ekf-battery/manifest.json" in names
        saved = c.post("/api/tunings", json={"name": "t1", "model": "battery",
                                             "dataset": "battery-soc-sim", "config": UKF})
        assert saved.status_code == 201, saved.text
        r = c.post("/api/exports", json={"source": "t1"})
        assert r.status_code == 200, r.text
        assert "estune-ukf-battery.zip" in r.headers["content-disposition"]


@pytest.mark.parametrize(("body", "status", "needle"), [
    ({"source": "no-such-tuning"}, 404, "source:"),
    ({"tuning": {**BATTERY, "config": {"estimator": "mhe"}}}, 422, "cannot be exported"),
    ({"tuning": {**BATTERY, "config": {"estimator": "rls"}}}, 422, "has no c export path"),
    ({"tuning": {**BATTERY, "config": EKF}, "target": "onnx"}, 422,
     "ekf has no onnx export path"),
    ({"tuning": {**BATTERY, "config": EKF}, "dataset": "no-such"}, 400, "dataset:"),
    ({"tuning": {"model": {"name": "battery", "params": [1]}, "config": EKF}}, 400,
     "model.params"),
    ({}, 422, "source:"),
])
def test_api_bad_exports_are_clear(tmp_path: Path, body: dict[str, Any], status: int,
                                   needle: str) -> None:
    with _client(tmp_path) as c:
        r = c.post("/api/exports", json=body)
    assert r.status_code == status, r.text
    assert needle in r.json()["detail"]


def test_job_file_entry_by_label(tmp_path: Path) -> None:
    job = tmp_path / "job.yaml"
    job.write_text("""
job: j
model: {name: battery, Ts: 10.0}
dataset: {name: battery-soc-sim}
x0: {fixed: [0.0, 0.8, 0.05, 0.05, 500.0]}
estimators:
  - {estimator: ekf, label: A, config: {P0: [1, 1, 1, 1, 1], Q: [0, 0, 0, 0, 0], R: [1]}}
  - {estimator: ukf, label: B, config: {P0: [1, 1, 1, 1, 1], Q: [0, 0, 0, 0, 0], R: [1]}}
  - {estimator: ekf, label: C, match_noise: true, config: {P0: [1, 1, 1, 1, 1], Q: [0, 0, 0, 0, 0], R: [1]}}
""")
    req = resolve(str(job), label="B")
    assert req.config["estimator"] == "ukf" and req.config["x0"][1] == 0.8
    assert (req.model, req.Ts, req.dataset) == ("battery", 10.0, "battery-soc-sim")
    with pytest.raises(ExportError, match=r"^label: .* 3 estimators"):
        resolve(str(job))
    with pytest.raises(ExportError, match=r"^label: no estimator labelled 'Z'"):
        resolve(str(job), label="Z")
    with pytest.raises(ExportError, match=r"^match_noise:"):
        resolve(str(job), label="C")
