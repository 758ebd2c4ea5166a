"""POST /api/runs: the quick synchronous run, its metrics, downsampled traces and errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import EKF_BATTERY, battery_dataset


@pytest.fixture
def ds(client: Any) -> Any:
    return battery_dataset(samples=800)


def body(**over: Any) -> dict[str, Any]:
    b: dict[str, Any] = {"model": "battery", "dataset": "battery-test",
                         "config": dict(EKF_BATTERY), "width": 100}
    b.update(over)
    return b


def library_trace(ds: Any, config: dict[str, Any]) -> Any:
    from estune import estimators
    from estune.models import get_model

    model = get_model("battery", ds.meta["model_params"]["battery"], Ts=ds.dt)
    return estimators.run(model, ds, estimators.parse_config(config))


def test_quick_run_matches_the_library_and_downsamples(client: Any, ds: Any) -> None:
    r = client.post("/api/runs", json=body())
    assert r.status_code == 200, r.text
    out = r.json()
    tr = library_trace(ds, EKF_BATTERY)
    j = ds.state_names.index("SOC")
    i = tr.state_names.index("SOC")
    e = tr.x_hat[:, i] - ds.X[:, j]
    # RMSE/ARMSE are sqrt(mean e²) over the run / its last 101 samples; the thesis's RMSE of
    # one run is the time mean of |e| and its ARMSE the mean of the last 101
    m = out["metrics"]
    assert m["rmse"]["SOC"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-9)
    assert m["armse"]["SOC"] == pytest.approx(np.sqrt(np.mean(e[-101:] ** 2)), rel=1e-9)
    assert m["rmse_thesis"]["SOC"] == pytest.approx(np.mean(np.abs(e)), rel=1e-9)
    assert m["armse_thesis"]["SOC"] == pytest.approx(np.mean(np.abs(e[-101:])), rel=1e-9)
    traces = out["traces"]
    assert len(traces["t"]) == 100 and traces["samples"] == 800
    est = next(c for c in traces["channels"] if c["name"] == "estimate:SOC")
    edges = np.linspace(0, 800, 101).round().astype(int)
    for b in (0, 37, 99):
        seg = tr.x_hat[edges[b]:edges[b + 1], i]
        assert est["y"][b] == pytest.approx(seg.mean(), rel=1e-5)
        if "lo" in est:
            assert est["lo"][b] == pytest.approx(seg.min(), rel=1e-5)
            assert est["hi"][b] == pytest.approx(seg.max(), rel=1e-5)
    assert "band_lo" in est and all(lo <= y for lo, y in zip(est["band_lo"], est["y"],
                                                               strict=True))
    roles = {c["role"] for c in traces["channels"]}
    assert {"estimate", "truth", "measurement", "innovation"} <= roles


def test_quick_run_ukf_and_lttb(client: Any, ds: Any) -> None:
    cfg = dict(EKF_BATTERY, estimator="ukf")
    out = client.post("/api/runs", json=body(config=cfg, downsample="lttb", width=60,
                                             variables=["SOC"])).json()
    chans = out["traces"]["channels"]
    assert {c["variable"] for c in chans} <= {"SOC", ""}
    truth = next(c for c in chans if c["name"] == "truth:SOC")
    assert len(truth["t"]) == 60 and truth["t"][0] == ds.t[0] and truth["t"][-1] == ds.t[-1]
    # LTTB keeps real samples
    j = ds.state_names.index("SOC")
    idx = np.searchsorted(ds.t, truth["t"])
    assert np.allclose(truth["y"], ds.X[idx, j], rtol=1e-6)


@pytest.mark.parametrize("over, status, field", [
    ({"config": dict(EKF_BATTERY, Q=[-1.0, 0, 0, 0, 0])}, 422, "config.Q"),
    ({"config": dict(EKF_BATTERY, R=[1e-6, 1e-6])}, 400, "R"),
    # an NLP MHE costs ~10 ms per sample: 800 samples are over the quick-run budget
    ({"config": {"estimator": "mhe", "N": 5, "solver": "ipopt"}}, 422, "config.estimator"),
    ({"config": {"P0": [1.0]}}, 422, "config.estimator"),
    ({"config": dict(EKF_BATTERY, bogus=1)}, 422, "config.bogus"),
    ({"model_params": {"no_such_param": 1.0}}, 422, "model_params"),
    ({"dataset": "missing"}, 404, "dataset"),
    ({"dataset": "../../etc"}, 422, "dataset"),
    ({"model": "nope"}, 404, "model"),
    ({"width": 1}, 422, "width"),
    ({"start": 5, "stop": 3}, 422, "stop"),
])
def test_bad_quick_runs_are_json_errors_naming_the_field(client: Any, ds: Any, over: Any,
                                                         status: int, field: str) -> None:
    r = client.post("/api/runs", json=body(**over))
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert field in detail, detail
    assert "Traceback" not in r.text


def test_saved_quick_run_is_stored_with_its_trace(client: Any, ds: Any) -> None:
    out = client.post("/api/runs", json=body(save=True)).json()
    rid = out["id"]
    row = client.get(f"/api/runs/{rid}").json()
    assert row["status"] == "succeeded" and row["dataset_checksum"] == ds.checksum()
    assert row["metrics"]["rmse"]["SOC"] == out["metrics"]["rmse"]["SOC"]
    tr = client.get(f"/api/runs/{rid}/trace", params={"width": 100}).json()
    a = next(c for c in tr["channels"] if c["name"] == "estimate:SOC")
    b = next(c for c in out["traces"]["channels"] if c["name"] == "estimate:SOC")
    assert a["y"] == b["y"]
    assert [r["id"] for r in client.get("/api/runs", params={"dataset": "battery-test"}
                                        ).json()] == [rid]
    assert client.get("/api/runs/q-doesnotexist").status_code == 404
