"""POST /api/tuning starts a tuning job from the Tune page's settings; GET /api/tuning and
/api/tuning/{study} read the studies live from their Optuna storage (estune.tuning.inspect).
One small study on the bundled battery data runs through the real job manager and pool."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import make_settings

# the thesis hand tuning of the battery EKF (jobs/tune-battery.yaml), as the sliders hold it
BASE = {"P0": [0.1, 0.01, 1e-5, 1e-5, 1e4], "Q": [1e-2, 1e-12, 1e-6, 1e-6, 1e-2],
        "R": [1e-3], "x0": [0.0, 0.9, 0.05, 0.05, 500.0]}
N_TRIALS = 6


def _body(**kw: Any) -> dict[str, Any]:
    body: dict[str, Any] = {"dataset": "battery-soc-sim", "model": "battery", "estimator": "ekf",
                            "base": {"estimator": "ekf", **BASE}, "n_trials": N_TRIALS,
                            "sampler": "random", "seed": 3,
                            "overrides": {"Q[1]": {"fixed": 1e-12}}}
    body.update(kw)
    return body


@pytest.fixture(scope="module")
def app_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    old = os.environ.get("ESTUNE_DATA_DIR")
    settings = make_settings(tmp_path_factory.mktemp("tuning-api"), workers=1,
                             max_runs_per_job=50)
    with TestClient(create_app(settings)) as c:
        yield c
    if old is not None:
        os.environ["ESTUNE_DATA_DIR"] = old


def _wait(client: Any, study: str, timeout: float = 240.0) -> dict[str, Any]:
    t0 = time.monotonic()
    seen: list[int] = []
    while time.monotonic() - t0 < timeout:
        view = client.get(f"/api/tuning/{study}").json()
        seen.append(view["finished"])
        if view["job"]["status"] in ("succeeded", "failed", "cancelled"):
            view["_seen"] = seen
            return view  # type: ignore[no-any-return]
        time.sleep(0.5)
    raise AssertionError(f"study {study} did not finish in {timeout} s (finished: {seen})")


@pytest.fixture(scope="module")
def finished(app_client: Any) -> dict[str, Any]:
    r = app_client.post("/api/tuning", json=_body(name="api-tune-test"))
    assert r.status_code == 201, r.text
    started = r.json()
    assert started["study"] == "api-tune-test"
    assert started["job"]["kind"] == "tuning"
    view = _wait(app_client, "api-tune-test")
    view["_started"] = started
    return view


def test_study_runs_as_a_job_and_reads_back_live(app_client: Any,
                                                 finished: dict[str, Any]) -> None:
    view = finished
    assert view["job"]["status"] == "succeeded", view["job"]["error"]
    assert view["job"]["id"] == view["_started"]["job"]["id"]
    # the same job as POST /api/jobs would have made: listed there with its report
    assert app_client.get(f"/api/jobs/{view['job']['id']}").json()["kind"] == "tuning"
    assert view["n_trials_target"] == N_TRIALS
    assert view["finished"] == N_TRIALS == len(view["trials"])
    assert view["counts"].get("COMPLETE", 0) + view["counts"].get("FAIL", 0) == N_TRIALS
    # the poll saw the count as it was, never more than the study's total
    assert all(0 <= n <= N_TRIALS for n in view["_seen"])
    assert view["directions"] == ["minimize"]
    assert view["pareto"] is None
    # trial 0 is the base config: the scale of the scores (value 1 by construction)
    base = [t for t in view["trials"] if t["base"]]
    assert [t["number"] for t in base] == [0]
    assert base[0]["value"] == pytest.approx(1.0)
    for t in view["trials"]:
        assert "Q[1]" not in t["params"], "a fixed entry is not searched"
        if t["state"] == "COMPLETE":
            assert t["time_per_sample_s"] is not None and t["time_per_sample_s"] > 0


def test_history_is_the_running_best_of_the_trials(finished: dict[str, Any]) -> None:
    done = sorted((t for t in finished["trials"] if t["state"] == "COMPLETE"),
                  key=lambda t: t["number"])
    hist = finished["history"]
    assert [h["number"] for h in hist] == [t["number"] for t in done]
    for k, h in enumerate(hist):
        assert h["value"] == done[k]["value"]
        assert h["best"] == min(t["value"] for t in done[: k + 1])
    best = finished["best"]
    assert best["value"] == hist[-1]["best"]
    assert best["value"] <= 1.0  # never worse than the base config, which is trial 0


def test_best_config_is_a_full_estimator_config(app_client: Any,
                                                finished: dict[str, Any]) -> None:
    best = finished["best"]
    cfg = best["config"]
    assert cfg["estimator"] == "ekf"
    assert cfg["Q"][1] == 1e-12 and cfg["x0"] == BASE["x0"]
    for name, v in best["params"].items():
        field, idx = name.rstrip("]").split("[")
        assert cfg[field][int(idx)] == v
    # it runs as it is through the quick run behind the sliders
    r = app_client.post("/api/runs", json={"dataset": "battery-soc-sim", "model": "battery",
                                           "config": cfg, "width": 50})
    assert r.status_code == 200, r.text


def test_importances_absent_with_a_reason_for_few_trials(finished: dict[str, Any]) -> None:
    imp = finished["importances"]
    assert imp["available"] is False and imp["values"] == []
    assert "at least" in imp["reason"]


def test_list_names_the_job(app_client: Any, finished: dict[str, Any]) -> None:
    rows = app_client.get("/api/tuning").json()
    row = next(r for r in rows if r["study"] == "api-tune-test")
    assert row["job_id"] == finished["job"]["id"]
    assert row["status"] == "succeeded" and row["estimator"] == "ekf"
    assert row["n_trials"] == N_TRIALS and row["n_trials_target"] == N_TRIALS


def test_existing_name_is_409_unless_resumed(app_client: Any, finished: dict[str, Any]) -> None:
    r = app_client.post("/api/tuning", json=_body(name="api-tune-test"))
    assert r.status_code == 409
    assert r.json()["errors"][0]["field"] == "name"


@pytest.mark.parametrize(("change", "status", "field"), [
    ({"n_trials": 51}, 422, "n_trials"),  # over the server's max_runs_per_job (50)
    ({"n_trials": 0}, 422, "n_trials"),
    ({"dataset": "no-such-data"}, 404, "dataset"),
    ({"model": "no-such-model"}, 422, "model"),
    ({"estimator": "kalman"}, 422, "estimator"),
    ({"base": {**BASE, "R": [-1.0]}}, 422, "base.R"),
    ({"overrides": {"Q[9]": {"fixed": 1.0}}}, 422, "overrides.Q[9]"),
    ({"overrides": {"R": {"low": 1.0, "high": 0.1}}}, 422, "overrides.R"),
    ({"objective": {"kind": "luck"}}, 422, "objective.kind"),
    ({"realisations": 3}, 422, "realisations"),
    ({"name": "bad name!"}, 422, "name"),
])
def test_bad_requests_name_the_field(app_client: Any, change: dict[str, Any], status: int,
                                     field: str) -> None:
    r = app_client.post("/api/tuning", json=_body(**change))
    assert r.status_code == status, r.text
    body = r.json()
    assert body["errors"][0]["field"].startswith(field), body
    assert field.split(".")[0] in body["detail"]


def test_armse_needs_truth(app_client: Any) -> None:
    from estune.data.registry import save_dataset
    from estune.data.simulate import simulate

    ds = simulate("battery-soc", seed=2, duration=990.0)
    ds.name = "battery-no-truth"
    ds.X, ds.state_names = None, []
    save_dataset(ds, overwrite=True)
    r = app_client.post("/api/tuning", json=_body(dataset="battery-no-truth"))
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "objective.kind"


def test_unknown_study_is_404(app_client: Any) -> None:
    r = app_client.get("/api/tuning/no-such-study")
    assert r.status_code == 404
    assert r.json()["errors"][0]["field"] == "study"


def test_start_needs_the_token(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    settings = make_settings(tmp_path, api_token="s3cret")
    with TestClient(create_app(settings, start_jobs=False)) as c:
        r = c.post("/api/tuning", json=_body())
        assert r.status_code == 401


# ---- estune.tuning.inspect on studies made here ------------------------------------------


def test_running_best_skips_unfinished_and_failed_trials() -> None:
    from estune.tuning.inspect import running_best

    trials = [{"number": 3, "state": "COMPLETE", "value": 0.5},
              {"number": 0, "state": "COMPLETE", "value": 2.0},
              {"number": 1, "state": "FAIL", "value": None},
              {"number": 2, "state": "COMPLETE", "value": 3.0},
              {"number": 4, "state": "RUNNING", "value": None},
              {"number": 5, "state": "COMPLETE", "value": math.inf}]
    assert running_best(trials) == [{"number": 0, "value": 2.0, "best": 2.0},
                                    {"number": 2, "value": 3.0, "best": 2.0},
                                    {"number": 3, "value": 0.5, "best": 0.5}]


def test_apply_params_puts_entries_into_a_copy() -> None:
    from estune.tuning.inspect import apply_params

    base = {"estimator": "mhe", "Q": [1.0, 2.0], "N": 10}
    out = apply_params(base, {"Q[1]": 5.0, "N": 7})
    assert out == {"estimator": "mhe", "Q": [1.0, 5.0], "N": 7}
    assert base["Q"] == [1.0, 2.0]
    with pytest.raises(ValueError, match="params"):
        apply_params(base, {"Q(1)": 1.0})


def _synthetic(tmp_path: Path, directions: list[str], n: int) -> str:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = f"sqlite:///{tmp_path / 'inspect.db'}"
    study = optuna.create_study(study_name="s", storage=url, directions=directions,
                                sampler=optuna.samplers.RandomSampler(seed=0))

    def f(t: Any) -> Any:
        # 'a' decides the score, 'b' barely matters; 'a' small is slow (a trade-off)
        a = t.suggest_float("Q[0]", 1e-3, 1e3, log=True)
        b = t.suggest_float("Q[1]", 0.0, 1.0)
        err = math.log10(a) ** 2 + 1e-3 * b
        return (err, 1.0 / a) if len(directions) == 2 else err

    study.optimize(f, n_trials=n)
    return url


def test_importances_rank_the_parameter_that_matters(tmp_path: Path) -> None:
    from estune.tuning.inspect import study_view

    view = study_view(_synthetic(tmp_path, ["minimize"], 40), "s",
                      base={"estimator": "ekf", "Q": [1.0, 1.0]})
    imp = view["importances"]
    assert imp["available"] is True
    assert [v["param"] for v in imp["values"]] == ["Q[0]", "Q[1]"]
    assert sum(v["importance"] for v in imp["values"]) == pytest.approx(1.0)
    assert view["best"]["config"]["Q"] == [view["best"]["params"]["Q[0]"],
                                           view["best"]["params"]["Q[1]"]]


def test_two_objectives_give_a_pareto_front(tmp_path: Path) -> None:
    from estune.tuning.inspect import study_view

    view = study_view(_synthetic(tmp_path, ["minimize", "minimize"], 30), "s")
    front = view["pareto"]
    assert front and len(front) < 30
    pts = [(t["value"], t["time_per_sample_s"]) for t in front]
    # nobody on the front is dominated by any complete trial
    allp = [(t["value"], t["time_per_sample_s"]) for t in view["trials"]]
    for v, s in pts:
        assert not any(v2 <= v and s2 <= s and (v2, s2) != (v, s) for v2, s2 in allp)
    # no base config known for a study made outside a job: said, not guessed
    assert view["best"]["config"] is None and view["best"]["config_reason"]


# ---- estune tune --server ----------------------------------------------------------------


def test_cli_tune_submits_to_a_server(app_client: Any, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    import httpx
    import yaml
    from estune.tuning.cli import app
    from typer.testing import CliRunner

    class _Same:
        """httpx.Client(base_url=...) -> the test app's client (already started)."""

        def __init__(self, **_kw: Any) -> None:
            pass

        def __enter__(self) -> Any:
            return app_client

        def __exit__(self, *_a: object) -> None:
            return None

    monkeypatch.setattr(httpx, "Client", _Same)
    job = {"job": "cli-server-tune", "kind": "tuning", "model": {"name": "battery"},
           "dataset": {"name": "battery-soc-sim"},
           "estimators": [{"estimator": "ekf", "label": "hand", "config": BASE}],
           "metrics": {"variables": ["SOC"]},
           "options": {"tune": {"estimator": "ekf", "base": "hand", "n_trials": 50,
                                "sampler": "random"}}}
    f = tmp_path / "tune.yaml"
    f.write_text(yaml.safe_dump(job))
    res = CliRunner().invoke(app, ["tune", str(f), "--server", "http://testserver",
                                   "--trials", "3"])
    assert res.exit_code == 0, res.output
    assert "study cli-server-tune" in res.output and "best: trial" in res.output
    view = app_client.get("/api/tuning/cli-server-tune").json()
    assert view["finished"] == 3 and view["n_trials_target"] == 3  # --trials reached the job
    res = CliRunner().invoke(app, ["tune", str(f), "--server", "http://testserver", "--quick"])
    assert res.exit_code == 2 and "--server" in res.output


def test_cancel_stops_the_study_and_keeps_its_trials(app_client: Any,
                                                      finished: dict[str, Any]) -> None:
    r = app_client.post("/api/tuning", json=_body(name="api-tune-cancel", n_trials=50))
    assert r.status_code == 201, r.text
    job_id = r.json()["job"]["id"]
    t0 = time.monotonic()
    while app_client.get("/api/tuning/api-tune-cancel").json()["finished"] < 2:
        assert time.monotonic() - t0 < 120, "no trial finished"
        time.sleep(0.3)
    assert app_client.post(f"/api/jobs/{job_id}/cancel").status_code == 200
    view = _wait(app_client, "api-tune-cancel", timeout=60)
    assert view["job"]["status"] == "cancelled"
    assert 2 <= view["finished"] < 50
    # what finished before the cancel is still there, with its running best
    assert len(view["history"]) >= 2 and view["best"]["config"] is not None
