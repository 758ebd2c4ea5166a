"""POST /api/runs with the Gauss–Newton MHE: quick where its declared cost fits the record
(api/quickrun.quick_estimate), a job otherwise; R² floored and raw, named; LS on a model
without a regressor answers an error naming why."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import battery_dataset

MHE_GN = {"estimator": "mhe", "N": 8, "rho": [1e-8, 10.0, 1e-8, 1e-8, 1e-8], "solver": "gn"}


@pytest.fixture
def ds(client: Any) -> Any:
    return battery_dataset(samples=400)


def body(**over: Any) -> dict[str, Any]:
    b: dict[str, Any] = {"model": "battery", "dataset": "battery-test",
                         "config": dict(MHE_GN), "width": 50}
    b.update(over)
    return b


def test_mhe_gn_is_a_quick_run_with_residuals_and_both_r2(client: Any, ds: Any) -> None:
    r = client.post("/api/runs", json=body())
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["estimator"] == "mhe" and out["samples"] == 400
    roles = {c["role"] for c in out["traces"]["channels"]}
    # h(x̂) is drawn as z − residual: the residuals must be there for MHE too
    assert {"estimate", "truth", "measurement", "residual"} <= roles
    m = out["metrics"]
    assert set(m["r2"]) == set(m["r2_raw"]) and m["r2"]
    for v, raw in m["r2_raw"].items():
        floored = m["r2"][v]
        if raw is None or not np.isfinite(raw):
            continue
        assert floored == pytest.approx(max(raw, 0.0)), v
    assert m["time_per_sample_s"] > 0


def test_ekf_r2_is_floored_and_raw_named(client: Any, ds: Any) -> None:
    from service_fixtures import EKF_BATTERY

    m = client.post("/api/runs", json=body(config=dict(EKF_BATTERY))).json()["metrics"]
    assert m["r2_raw"] and set(m["r2_raw"]) == set(m["r2"])
    for v, raw in m["r2_raw"].items():
        if raw is not None:
            assert m["r2"][v] == pytest.approx(max(raw, 0.0)), v


def test_mhe_over_the_budget_answers_a_job_hint(client: Any, ds: Any,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    from estune.api import quickrun

    monkeypatch.setattr(quickrun, "QUICK_BUDGET_S", 1e-6)
    r = client.post("/api/runs", json=body())
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail.startswith("config.estimator:") and "run it as a job" in detail, detail
    assert "400 samples" in detail


def test_mhe_with_an_nlp_solver_is_not_quick(client: Any, ds: Any) -> None:
    from estune.api import quickrun
    from estune.estimators import parse_config
    from estune.models import get_model

    model = get_model("battery", ds.meta["model_params"]["battery"], Ts=ds.dt)
    ok, est = quickrun.quick_estimate("mhe", model, parse_config(dict(MHE_GN, solver="ipopt")),
                                      ds.T)
    # one NLP per sample: its declared cost puts 400 samples over the budget
    assert not ok and est > quickrun.QUICK_BUDGET_S
    ok_gn, est_gn = quickrun.quick_estimate("mhe", model, parse_config(MHE_GN), ds.T)
    assert ok_gn and est_gn < 1.0
    assert quickrun.quick_estimate("ekf", model, None, 10**9)[0]


def test_ls_without_a_regressor_names_why(client: Any, ds: Any) -> None:
    r = client.post("/api/runs", json=body(config={"estimator": "ls"}))
    assert 400 <= r.status_code < 500, r.text
    assert "regressor" in r.json()["detail"], r.text


def test_mhe_gn_cost_grows_with_the_window(ds: Any) -> None:
    from estune.api import quickrun
    from estune.estimators import parse_config
    from estune.models import get_model

    model = get_model("battery", ds.meta["model_params"]["battery"], Ts=ds.dt)
    small = quickrun.quick_estimate("mhe", model, parse_config(dict(MHE_GN, N=5)), 3241)
    large = quickrun.quick_estimate("mhe", model, parse_config(dict(MHE_GN, N=200)), 3241)
    # the bundled battery record: N = 5 is live, N = 200 (≈ 4 s) goes to a job
    assert small[0] and small[1] < 0.3
    assert not large[0] and large[1] > quickrun.QUICK_BUDGET_S
