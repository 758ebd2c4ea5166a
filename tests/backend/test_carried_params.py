"""Datasets that carry their model parameters and all their truth: the import mapping's
``model`` and ``model_params`` keys, truth in its own namespace, errors naming the channel,
the parameters merged at run time (job runner and quick run) and shown by ``datasets info``
and ``GET /api/datasets/{name}``."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estune.data.importer import DatasetImportError, import_file
from estune.data.registry import load_dataset
from estune.data.simulate import simulate
from service_fixtures import *

EV = "ev_longitudinal"
WHEELS = ("omega1", "omega2", "omega3", "omega4")


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "data"))
    return tmp_path


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    names = list(columns)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(columns[n] for n in names), strict=True):
            w.writerow([repr(float(x)) for x in row])
    return path


@pytest.fixture(scope="module")
def ev_record() -> Any:
    # a heavier car than the default (m = 1724 kg): the record's own parameter
    return simulate("ev-friction", seed=1, noise=0.01, duration=0.4, params={"m": 1500.0})


def ev_csv(path: Path, ds: Any) -> Path:
    """The record as a user would have it: own column names, truth beside the measurements."""
    cols: dict[str, np.ndarray] = {"time_s": ds.t}
    for i, n in enumerate(ds.output_names):
        cols[f"{n}_meas"] = ds.Z[:, i]
    for i, n in enumerate(ds.input_names):
        cols[f"I_{n}"] = ds.U[:, i]
    for i, n in enumerate(ds.state_names):
        cols[f"{n}_true"] = ds.X[:, i]
    return write_csv(path, cols)


def ev_mapping(**over: Any) -> dict[str, Any]:
    m: dict[str, Any] = {
        "time": "time_s", "model": EV,
        "inputs": {f"i{k}": f"I_i{k}" for k in range(1, 5)},
        "outputs": {n: f"{n}_meas" for n in ("v", *WHEELS)},
        "truth": {n: f"{n}_true" for n in ("v", *WHEELS, "mu_p")},
        "units": {"v": "m/s", "omega1": "rad/s"},
        "model_params": {EV: {"m": 1500.0}},
    }
    m.update(over)
    return m


def test_ev_import_with_truth_for_every_state(data_dir: Path, ev_record: Any) -> None:
    path = ev_csv(data_dir / "ev.csv", ev_record)
    ds = import_file(path, "ev-own", mapping=ev_mapping())
    # truth for every state, including v and omega1..4 whose names are also outputs
    assert ds.state_names == ["v", *WHEELS, "mu_p"]
    assert ds.output_names == ["v", *WHEELS]
    back = load_dataset("ev-own")
    for i, n in enumerate(back.state_names):
        np.testing.assert_array_equal(back.X[:, i], ev_record.X[:, ev_record.state_names.index(n)])
    v_meas = back.Z[:, back.output_names.index("v")]
    v_true = back.X[:, back.state_names.index("v")]
    assert not np.array_equal(v_meas, v_true)  # the noisy measurement and the truth stay apart
    np.testing.assert_array_equal(v_meas, ev_record.Z[:, ev_record.output_names.index("v")])
    assert back.meta["model_params"] == {EV: {"m": 1500.0}}


def test_carried_params_are_merged_by_a_job_and_the_job_wins(data_dir: Path,
                                                              ev_record: Any) -> None:
    from estune.experiments.runner import _prepare, expand, load_job

    import_file(ev_csv(data_dir / "ev.csv", ev_record), "ev-own", mapping=ev_mapping())
    job = {"job": "ev-own", "model": {"name": EV}, "dataset": {"name": "ev-own"},
           "metrics": {"variables": ["v", "mu_p"]},
           "estimators": [{"estimator": "ekf", "label": "EKF",
                           "config": {"P0": [1e-2] * 6, "Q": [1e-6] * 6, "R": [1e-4] * 5}}]}
    prep = _prepare(expand(load_job(job))[0])
    assert prep.model.p.m == 1500.0
    assert prep.model.p.r == 0.3  # the other parameters keep their defaults
    job["model"] = {"name": EV, "params": {"m": 1600.0}}
    assert _prepare(expand(load_job(job))[0]).model.p.m == 1600.0


def test_roles_default_to_the_model_channel_names(data_dir: Path, ev_record: Any) -> None:
    ds = ev_record
    cols = {"t": ds.t}
    cols.update({n: ds.U[:, i] for i, n in enumerate(ds.input_names)})
    cols.update({n: ds.Z[:, i] for i, n in enumerate(ds.output_names)})
    cols["mu_p"] = ds.X[:, ds.state_names.index("mu_p")]
    cols["temperature"] = np.full(ds.T, 20.0)  # not a channel of the model: left out
    got = import_file(write_csv(data_dir / "plain.csv", cols), "ev-plain",
                      mapping={"model": EV})
    assert got.input_names == ["i1", "i2", "i3", "i4"]
    assert got.output_names == ["v", *WHEELS]
    # a column already used as a measurement is not taken as the truth of the same name
    assert got.state_names == ["mu_p"]


@pytest.mark.parametrize("over, message", [
    ({"model_params": {EV: {"mass": 1500.0}}}, "mapping.model_params.ev_longitudinal.mass:"),
    ({"model_params": {EV: {"m": -3.0}}}, "mapping.model_params.ev_longitudinal.m:"),
    ({"model_params": {EV: {"m": "heavy"}}}, "mapping.model_params.ev_longitudinal.m:"),
    ({"model_params": {"no_such_model": {}}}, ("mapping.model_params.no_such_model: no model "
                                               "named 'no_such_model'")),
    ({"model": "no_such_model"}, "mapping.model: no model named 'no_such_model'"),
    # the mapping checked against the model
    ({"outputs": {"v": "v_meas", "omega1": "omega1_meas"}},
     "mapping.outputs: model 'ev_longitudinal' needs output 'omega2'"),
    ({"inputs": {"i1": "I_i1"}}, "mapping.inputs: model 'ev_longitudinal' needs input 'i2'"),
    ({"truth": {"v": "v_true", "speed": "v_true"}},
     "mapping.truth.speed: 'speed' is not a state or derived variable"),
    ({"units": {"v": "km/h"}}, ("mapping.units.v: output 'v' is in 'km/h', model "
                               "'ev_longitudinal' declares output 'v' in 'm/s'")),
    ({"units": {"omega2": "rpm"}}, "mapping.units.omega2: output 'omega2' is in 'rpm'"),
    # names unique within a role, and the error names the channel
    ({"truth": ["v_true", "v_true"]}, ("mapping.truth: Value error, channel 'v_true' is named "
                                      "twice")),
])
def test_bad_mapping_names_the_field_and_channel(data_dir: Path, ev_record: Any,
                                                 over: dict[str, Any], message: str) -> None:
    path = ev_csv(data_dir / "ev.csv", ev_record)
    with pytest.raises(DatasetImportError) as e:
        import_file(path, "ev-bad", mapping=ev_mapping(**over))
    assert str(e.value).startswith(message), str(e.value)
    assert not (data_dir / "data" / "datasets" / "ev-bad.parquet").exists()


def test_model_params_without_a_model_are_validated_and_carried(data_dir: Path) -> None:
    t = np.arange(50) * 10.0
    path = write_csv(data_dir / "cell.csv", {"t": t, "i": np.ones(50),
                                             "U_t": np.linspace(4.1, 3.9, 50)})
    ds = import_file(path, "cell", mapping={
        "inputs": ["i"], "outputs": ["U_t"],
        "model_params": {"battery": {"C_n": 3, "ocv_coeffs": [3.2, 1.0], "ocv_basis": "soc"}}})
    # validated values (3 -> 3.0) of the given keys only: the model's defaults stay its own
    assert ds.meta["model_params"] == {"battery": {"C_n": 3.0, "ocv_coeffs": [3.2, 1.0],
                                                   "ocv_basis": "soc"}}
    with pytest.raises(DatasetImportError, match=r"^mapping\.model_params\.battery\.ocv_basis:"):
        import_file(path, "cell2", mapping={"inputs": ["i"], "outputs": ["U_t"],
                                            "model_params": {"battery": {"ocv_basis": "x"}}})
    # a truth unit that contradicts the model's state
    with pytest.raises(DatasetImportError, match=r"^mapping\.units\.U_p: truth 'U_p' is in 'mV', "
                                                 r"model 'battery' declares state 'U_p' in 'V'"):
        import_file(path, "cell3", mapping={"model": "battery", "truth": {"U_p": "U_t"},
                                            "units": {"U_p": "mV"}})


def test_cli_info_shows_the_carried_parameters(data_dir: Path, ev_record: Any) -> None:
    from estune.cli import _register, app
    from typer.testing import CliRunner

    _register()
    path = ev_csv(data_dir / "ev.csv", ev_record)
    mp = data_dir / "mapping.json"
    mp.write_text(json.dumps(ev_mapping()))
    runner = CliRunner()
    r = runner.invoke(app, ["datasets", "import", str(path), "--name", "ev-cli",
                            "--mapping", str(mp)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["datasets", "info", "ev-cli"])
    assert r.exit_code == 0, r.output
    assert "params   ev_longitudinal: m = 1500" in r.output
    mp.write_text(json.dumps(ev_mapping(model_params={EV: {"mass": 1}})))
    r = runner.invoke(app, ["datasets", "import", str(path), "--name", "ev-cli2",
                            "--mapping", str(mp)])
    assert r.exit_code == 1  # the datasets commands' code for a bad file or mapping
    assert "mapping.model_params.ev_longitudinal.mass" in r.output
    assert "Traceback" not in r.output


# ---- the service ------------------------------------------------------------------------------
EKF = {"estimator": "ekf", "P0": [1e-4, 1e-2, 1e-4, 1e-4, 1e4],
       "Q": [1e-10, 1e-10, 1e-10, 1e-10, 1e-2], "R": [1e-6], "x0": [0, 0.8, 0.05, 0.05, 1500]}


def battery_csv(path: Path, params: dict[str, Any]) -> Path:
    ds = simulate("battery-soc", seed=2, noise=0.0003, duration=2000.0, params=params)
    return write_csv(path, {"t": ds.t, "current": ds.U[:, 0], "voltage": ds.Z[:, 0],
                            "soc": ds.X[:, 1]})


def upload(client: Any, path: Path, name: str, mapping: dict[str, Any]) -> Any:
    with path.open("rb") as f:
        return client.post("/api/datasets", files={"file": (path.name, f, "text/csv")},
                           data={"name": name, "mapping": json.dumps(mapping)})


def test_api_import_carries_params_and_the_quick_run_uses_them(client: Any,
                                                               tmp_path: Path) -> None:
    from estune import estimators
    from estune.models import get_model

    own = {"C_n": 1.5, "ocv_coeffs": [3.4, 0.2, 1.2, -0.6], "ocv_basis": "soc"}
    path = battery_csv(tmp_path / "cell.csv", own)
    mapping = {"model": "battery", "inputs": {"i": "current"}, "outputs": {"U_t": "voltage"},
               "truth": {"SOC": "soc"}, "model_params": {"battery": own}}
    r = upload(client, path, "cell-own", mapping)
    assert r.status_code == 201, r.text
    info = client.get("/api/datasets/cell-own", params={"width": 50}).json()
    assert info["model_params"] == {"battery": own}

    r = client.post("/api/runs", json={"model": "battery", "dataset": "cell-own",
                                       "config": EKF, "width": 50})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["warnings"] == []
    ds = load_dataset("cell-own")
    lib = estimators.run(get_model("battery", own, Ts=ds.dt), ds, estimators.parse_config(EKF))
    e = lib.x_hat[:, 1] - ds.X[:, 0]
    assert out["metrics"]["rmse"]["SOC"] == pytest.approx(np.sqrt(np.mean(e ** 2)), rel=1e-9)
    # the defaults (no carried parameters) would give another answer
    dflt = estimators.run(get_model("battery", Ts=ds.dt), ds, estimators.parse_config(EKF))
    assert np.sqrt(np.mean((dflt.x_hat[:, 1] - ds.X[:, 0]) ** 2)) > 2 * np.sqrt(np.mean(e ** 2))


def test_api_quick_run_warns_about_a_folded_ocv(client: Any, tmp_path: Path) -> None:
    trap = {"C_n": 1.5, "ocv_coeffs": [3.4, 0.2, 1.2, -0.6]}  # SOC powers read as powers of s
    path = battery_csv(tmp_path / "cell.csv", trap)
    r = upload(client, path, "cell-trap", {"model": "battery", "inputs": {"i": "current"},
                                           "outputs": {"U_t": "voltage"},
                                           "model_params": {"battery": trap}})
    assert r.status_code == 201, r.text
    r = client.post("/api/runs", json={"model": "battery", "dataset": "cell-trap",
                                       "config": EKF, "width": 50})
    assert r.status_code == 200, r.text
    (w,) = r.json()["warnings"]
    assert "not monotonic" in w and "set ocv_basis: soc" in w


def test_api_import_errors_are_4xx_naming_the_field(client: Any, tmp_path: Path) -> None:
    path = battery_csv(tmp_path / "cell.csv", {})
    r = upload(client, path, "cell-bad", {"model": "battery", "inputs": {"i": "current"},
                                          "outputs": {"U_t": "voltage"},
                                          "model_params": {"battery": {"C_n": -1}}})
    assert 400 <= r.status_code < 500
    assert r.json()["detail"].startswith("mapping.model_params.battery.C_n:")
    r = upload(client, path, "cell-bad", {"model": "battery", "inputs": {"i": "current"}})
    assert 400 <= r.status_code < 500
    assert r.json()["detail"].startswith("mapping.outputs: model 'battery' needs output 'U_t'")
    assert client.get("/api/datasets/cell-bad").status_code == 404
