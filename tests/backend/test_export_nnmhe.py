"""NNMHE export: the C99 export, built with gcc -std=c99 -O2 -Wall -Werror, reproduces the
Python NNMHE (``nnmhe.run``: closed-loop ``infer``) on the bundled battery dataset to 1e-5
relative, the ONNX graph reproduces ``NNMHE.forward`` to 1e-6 (onnx.reference), and the
sources (model folder, stored nnmhe job) resolve or fail clearly."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path
from typing import Any

import export_helpers as eh
import numpy as np
import pytest
from estune import estimators
from estune.estimators.compiled import compiler
from estune.export import ExportError, resolve
from estune.export.c_export import prepare
from estune.export.cli import app
from estune.export.nnmhe_export import GEN, PREFIX
from estune.export.targets import export
from typer.testing import CliRunner

pytest.importorskip("torch")
needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler")

DATASET = "battery-soc-sim"


def _train(folder: Path, **options: Any) -> Path:
    """A small network trained briefly on the dataset's truth (the teacher does not matter
    for the export: C and Python must agree on whatever the network is)."""
    from estune.data.registry import load_dataset
    from estune.estimators import nnmhe
    from estune.models import get_model

    ds = load_dataset(DATASET)
    model = get_model("battery", ds.meta["model_params"]["battery"], Ts=ds.dt)
    cfg = nnmhe.TrainConfig(N=10, hidden=8, max_epochs=12, patience=12, **options)
    net, _ = nnmhe.train(model, ds.U, ds.Z, np.asarray(ds.X, float), np.asarray(ds.X[0]), cfg)
    net.save(folder, extra={"dataset": DATASET})
    return folder


def _tuning(folder: Path, path: Path) -> Path:
    path.write_text(json.dumps({"model": {"name": "battery"}, "dataset": DATASET,
                                "config": {"estimator": "nnmhe", "model_dir": str(folder)}}))
    return path


@pytest.fixture(scope="module")
def network(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _train(tmp_path_factory.mktemp("nnmhe") / "model")


@pytest.fixture(scope="module")
def built(network: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One C export of the network, compiled once for the module."""
    tmp = tmp_path_factory.mktemp("nnmhe-c")
    src = _tuning(network, tmp / "tuning.json")
    out = tmp / "export"
    manifest = export(resolve(str(src)), out, target="c", measure=False)
    if compiler() is not None:
        eh.build_example(out, PREFIX, GEN)
    return {"src": src, "out": out, "manifest": manifest}


def _assert_matches(C: np.ndarray, trace: Any, tol: float) -> None:
    eh.assert_matches(C, trace, tol)
    # the estimates move: a C step that ignored its inputs would not pass by accident
    assert np.ptp(trace.x_hat[:, 1]) > 1e-3


@needs_cc
def test_c_reproduces_python_nnmhe(built: dict[str, Any]) -> None:
    p = prepare(resolve(str(built["src"])))
    trace = estimators.run(p.model, p.dataset, p.config)
    _assert_matches(eh.run_example(built["out"]), trace, 1e-5)
    header = (built["out"] / f"{PREFIX}.h").read_text()
    assert "[1] SOC" in header and "U_t [V]" in header and "ring buffer" in header
    assert "malloc" not in (built["out"] / f"{PREFIX}.c").read_text()
    assert built["manifest"]["network"]["N"] == 10
    assert len(built["manifest"]["normalisation"]["in_mean"]) == 5 + 11 * 2


@needs_cc
def test_c_missing_measurements_match_python(built: dict[str, Any]) -> None:
    """NaN measurements inside the record repeat the last finite value, as in Python."""
    C, trace = eh.run_with_holes(built["out"], built["src"],
                                 [(np.s_[50:120:3], np.nan), (np.s_[400:430], np.inf)])
    assert np.all(C[50:120:3, -1].astype(int) & 32)
    _assert_matches(C, trace, 1e-5)


@needs_cc
def test_c_format2_network_skip_and_increment(tmp_path: Path) -> None:
    """A skip network predicting the increment from the prior (NNMHE format 2)."""
    from estune.estimators import nnmhe

    if "skip" not in nnmhe.TrainConfig.model_fields:
        pytest.skip("this NNMHE version has no skip/increment networks")
    folder = _train(tmp_path / "model2", skip=True, target="increment")
    src = _tuning(folder, tmp_path / "t.json")
    manifest = export(resolve(str(src)), tmp_path / "e", target="c", measure=False)
    assert manifest["network"]["skip"] and manifest["network"]["target"] == "increment"
    eh.build_example(tmp_path / "e", PREFIX, GEN)
    p = prepare(resolve(str(src)))
    _assert_matches(eh.run_example(tmp_path / "e"), estimators.run(p.model, p.dataset, p.config),
                    1e-5)


@needs_cc
def test_cli_exports_a_model_folder_measured(network: Path, tmp_path: Path) -> None:
    out = tmp_path / "c"
    manifest, _ = eh.cli_export_measured([str(network), "--target", "c"], out, PREFIX, GEN)
    assert manifest["origin"] == f"model_dir:{network}"
    assert manifest["dataset"]["name"] == DATASET  # from the folder's config.json
    eh.assert_makefile_builds(out)


def test_onnx_reproduces_forward(network: Path, tmp_path: Path) -> None:
    import onnx
    from estune.estimators.nnmhe import NNMHE
    from onnx.reference import ReferenceEvaluator

    out = tmp_path / "onnx"
    result = CliRunner().invoke(app, [str(network), "--target", "onnx", "--out", str(out)])
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["target"] == "onnx" and manifest["onnx"]["opset"] == 17
    graph = onnx.load(str(out / f"{PREFIX}.onnx"))
    onnx.checker.check_model(graph, full_check=True)
    assert graph.opset_import[0].version == 17
    iv = np.loadtxt(out / "iv.csv", delimiter=",", ndmin=2)
    Y = ReferenceEvaluator(graph).run(None, {"iv": iv})[0]
    ref = NNMHE.load(network).forward(iv)
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
    err = np.abs(Y - ref) / scale
    assert err.max() <= 1e-6, f"max relative deviation {err.max():.3g}"
    expected = np.loadtxt(out / "expected.csv", delimiter=",", skiprows=1, ndmin=2)
    np.testing.assert_allclose(expected, ref, rtol=0, atol=1e-12 * scale.max())
    assert np.ptp(Y[:, 1]) > 1e-3


def test_stored_nnmhe_job_resolves_its_model_folder(network: Path, tmp_path: Path) -> None:
    from estune.store.db import Database
    from estune.store.tables import Job

    url = f"sqlite:///{tmp_path / 'estune.db'}"
    db = Database(url)
    with db.session() as s:
        s.add(Job(id="b" * 32, name="nn", kind="nnmhe", spec={"model": {"name": "battery"}},
                  time_limit_s=60.0, software_version="test"))
    db.dispose()
    arts = tmp_path / "artifacts"
    models = arts / "jobs" / ("b" * 32) / "output" / "models"
    shutil.copytree(network, models / "n10")
    from estune.api.export_sources import from_store

    req = from_store("b" * 32, database_url=url, label="NNMHE 10 neurons", artifacts_dir=arts)
    assert req.config == {"estimator": "nnmhe", "model_dir": str((models / "n10").resolve())}
    assert req.origin == f"job:{'b' * 32}/n10" and req.dataset == DATASET
    shutil.copytree(network, models / "n20")
    (models / "n20" / "model.pt").unlink()
    with pytest.raises(ExportError, match="stored no weights for n20"):
        from_store("b" * 32, database_url=url, label="n20", artifacts_dir=arts)
    with pytest.raises(ExportError, match=r"^label: job .* has 2 networks"):
        from_store("b" * 32, database_url=url, artifacts_dir=arts)
    with pytest.raises(ExportError, match=r"^label: .* no network 'n30'"):
        from_store("b" * 32, database_url=url, label="n30", artifacts_dir=arts)


@pytest.mark.parametrize(("config", "code", "needle"), [
    ({"estimator": "nnmhe", "model_dir": "/no/such/folder"}, 1, "config.model_dir:"),
    ({"estimator": "nnmhe"}, 1, "config.model_dir: Field required"),
])
def test_bad_nnmhe_requests_fail_in_one_line(tmp_path: Path, config: dict[str, Any],
                                             code: int, needle: str) -> None:
    src = tmp_path / "t.json"
    src.write_text(json.dumps({"model": "battery", "dataset": DATASET, "config": config}))
    result = CliRunner().invoke(app, [str(src), "--out", str(tmp_path / "x")])
    assert result.exit_code == code, result.output
    assert needle in result.output and len(result.output.strip().splitlines()) == 1


def test_api_exports_onnx_zip(network: Path, tmp_path: Path) -> None:
    from estune.api.app import create_app
    from estune.settings import Settings
    from fastapi.testclient import TestClient

    app_ = create_app(Settings(data_dir=tmp_path / "d", frontend_dist=tmp_path / "none"),
                      start_jobs=False)
    tuning = {"model": "battery", "dataset": DATASET,
              "config": {"estimator": "nnmhe", "model_dir": str(network)}}
    with TestClient(app_) as c:
        r = c.post("/api/exports", json={"tuning": tuning, "target": "onnx"})
        assert r.status_code == 200, r.text
        assert "estune-nnmhe-battery-onnx.zip" in r.headers["content-disposition"]
        names = zipfile.ZipFile(io.BytesIO(r.content)).namelist()
        assert f"estune-nnmhe-battery-onnx/{PREFIX}.onnx" in names
        r = c.post("/api/exports", json={"tuning": {**tuning, "config": {
            "estimator": "nnmhe", "model_dir": str(tmp_path / "none")}}})
        assert r.status_code == 400 and r.json()["detail"].startswith("config.model_dir")
