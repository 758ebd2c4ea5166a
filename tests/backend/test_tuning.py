"""Automatic tuning: search space from the config schema, truth objective, resumable studies,
config errors, the ``estune tune`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from estune.experiments.runner import load_job
from estune.experiments.tuning_job import build_problem
from estune.tuning import Override, TuneConfig, build_space, evaluate, run_study
from pydantic import ValidationError

# a short version of the T9.2 battery experiment (3 h at Ts = 10 s -> 1081 samples)
JOB: dict[str, Any] = {
    "job": "tune-tiny", "kind": "tuning",
    "model": {"name": "battery", "Ts": 10.0},
    "dataset": {"simulate": "battery-soc",
                "options": {"duration": 10800.0, "soc0": 0.9, "R_s": [0.055, 0.060],
                            "R_p": [0.045, 0.040], "C_p": [1500.0, 1700.0]}},
    "noise": [0.0003], "realisations": 2,
    "x0": {"fixed": [0.0, 0.9, 0.05, 0.05, 500.0]},
    "estimators": [{"estimator": "ekf", "label": "EKF bad", "config": {
        # deliberately bad: R 10^6 times the noise variance, SOC and parameters frozen
        "P0": [0.1, 1e-8, 1e-8, 1e-8, 1.0], "Q": [1e-2, 1e-14, 1e-14, 1e-14, 1e-8],
        "R": [1.0]}}],
    "metrics": {"variables": ["SOC", "R_s"], "armse_last": 100},
    "options": {"tune": {"estimator": "ekf", "base": "EKF bad", "spread": 1e4,
                         "n_trials": 4, "sampler": "random"}},
}
BAD = JOB["estimators"][0]["config"]


@pytest.fixture(scope="module")
def problem() -> Any:
    job = load_job(JOB)
    return build_problem(job, "ekf", job.seed_list)


def _tune(tmp_path: Path, **kw: Any) -> TuneConfig:
    data: dict[str, Any] = {"estimator": "ekf", "base": BAD, "spread": 1e4,
                            "objective": {"variables": ["SOC", "R_s"], "armse_last": 100},
                            "storage": f"sqlite:///{tmp_path / 'study.db'}", "seed": 1,
                            "study_name": "t"}
    data.update(kw)
    return TuneConfig.model_validate(data)


def test_space_from_schema_with_fixed_and_narrowed_entries() -> None:
    base = {"P0": [1.0, 2.0], "Q": [1e-4, 0.0], "R": [1e-2], "jit": False}
    sp = build_space("ekf", base, spread=10.0,
                     overrides={"P0[1]": Override(fixed=5.0),
                                "R": Override(low=1e-6, high=1e-1)})
    names = [p.name for p in sp.params]
    # P0[1] fixed, Q[1] = 0 has no scale, booleans never tuned
    assert names == ["P0[0]", "Q[0]", "R[0]"]
    by = {p.name: p for p in sp.params}
    assert by["P0[0]"].low == pytest.approx(0.1) and by["P0[0]"].high == pytest.approx(10.0)
    assert by["Q[0]"].log and by["Q[0]"].low == pytest.approx(1e-5)
    assert (by["R[0]"].low, by["R[0]"].high) == (1e-6, 1e-1)
    cfg = sp.config_from({"P0[0]": 3.0, "Q[0]": 2e-4, "R[0]": 1e-3})
    assert cfg == {"P0": [3.0, 5.0], "Q": [2e-4, 0.0], "R": [1e-3], "jit": False}
    assert sp.base["P0"] == [1.0, 5.0]  # the fixed value is in the base


def test_space_integer_window_and_choices_from_mhe_schema() -> None:
    sp = build_space("mhe", {"N": 1, "rho": [1e-8, 10.0], "solver": "gn"},
                     overrides={"solver": Override(choices=["gn", "ipopt"]),
                                "N": Override(high=30)})
    by = {p.name: p for p in sp.params}
    assert by["N"].kind == "int" and (by["N"].low, by["N"].high) == (1.0, 30.0)  # schema min 1
    assert by["solver"].choices == ("gn", "ipopt")
    assert {"rho[0]", "rho[1]"} <= set(by)


def test_bad_tune_config_names_the_field(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="spread"):
        _tune(tmp_path, spread=0.5)
    with pytest.raises(ValidationError, match=r"overrides\.Qx: .*no tunable field"):
        _tune(tmp_path, overrides={"Qx": {"fixed": 1.0}})
    with pytest.raises(ValidationError, match=r"overrides\.R\[3\]"):
        _tune(tmp_path, overrides={"R[3]": {"low": 1e-6}})
    with pytest.raises(ValidationError, match="estimator"):
        _tune(tmp_path, estimator="nope")


def test_study_improves_a_bad_tuning(problem: Any, tmp_path: Path) -> None:
    tune = _tune(tmp_path, n_trials=30, sampler="tpe")
    res = run_study(problem, tune)
    assert res.new_trials == 30 and len(res.trials) == 30
    assert res.trials[0]["params"] and res.trials[0]["value"] == pytest.approx(1.0)
    # the bad tuning never learns SOC/R_s: a tuned EKF must at least halve the error
    assert res.best_value < 0.5
    again = evaluate(problem, tune.objective, res.best_config, res.reference)
    assert again.value == pytest.approx(res.best_value, rel=1e-9)
    bad = evaluate(problem, tune.objective, BAD, res.reference)
    for var in ("SOC", "R_s"):
        assert again.details["raw"][var] < bad.details["raw"][var]


def test_resume_keeps_finished_trials(problem: Any, tmp_path: Path) -> None:
    tune = _tune(tmp_path, sampler="random")
    calls = {"n": 0}

    def crash(number: int, ev: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # the process is stopped in the middle of trial 3

    with pytest.raises(KeyboardInterrupt):
        run_study(problem, tune, n_trials=6, progress=crash)
    first = run_study(problem, tune, n_trials=3)  # nothing more to do
    assert first.new_trials == 0
    done = [t for t in first.trials if t["state"] == "COMPLETE"]
    assert len(done) == 2
    res = run_study(problem, tune, n_trials=6)
    assert len(res.trials) == 6 and res.new_trials == 3
    assert [t["params"] for t in res.trials[:2]] == [t["params"] for t in done]
    assert all(t["state"] == "COMPLETE" for t in res.trials[3:])
    assert res.reference == first.reference


def test_pareto_front_of_accuracy_against_time(problem: Any, tmp_path: Path) -> None:
    tune = _tune(tmp_path, n_trials=5, sampler="random",
                 objective={"variables": ["SOC"], "time_per_sample": True})
    res = run_study(problem, tune)
    assert res.pareto and all(math.isfinite(p["time_per_sample_s"]) for p in res.pareto)
    assert min(p["value"] for p in res.pareto) == pytest.approx(res.best_value)


def test_cli_tune_writes_results(tmp_path: Path) -> None:
    from estune.tuning.cli import app
    from typer.testing import CliRunner

    job = tmp_path / "tune-tiny.yaml"
    data = json.loads(json.dumps(JOB))
    data["options"]["eval_realisations"] = 1
    job.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["tune", str(job), "--out", str(out), "--trials", "3"])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "results.json").read_text())
    assert doc["kind"] == "tuning" and doc["study"]["n_trials"] == 3
    assert {(r["set"], r["label"]) for r in doc["comparison"]} == {
        ("tuning", "EKF auto-tuned"), ("tuning", "EKF bad"),
        ("held-out", "EKF auto-tuned"), ("held-out", "EKF bad")}
    assert (out / "report.md").read_text().startswith("# ")
    bad = dict(data)
    bad["options"] = {"tune": {**data["options"]["tune"], "base": "no such label"}}
    job.write_text(yaml.safe_dump(bad))
    res = CliRunner().invoke(app, ["tune", str(job), "--out", str(out)])
    assert res.exit_code == 2
    assert "options.tune.base" in res.output and "Traceback" not in res.output


def test_objectives_without_truth(problem: Any, tmp_path: Path) -> None:
    from dataclasses import replace

    # R 10^6 times the noise variance: NIS far below the chi-square band
    tune = _tune(tmp_path, n_trials=15, sampler="tpe", objective={"kind": "nis"})
    bad = evaluate(problem, tune.objective, BAD)
    assert bad.details["raw"]["nis_in_band"] < 0.35 and bad.value > 0.6
    res = run_study(problem, tune)
    assert res.best_value < 0.5 * bad.value
    for kind in ("residual_rmse", "whiteness"):
        ev = evaluate(problem, _tune(tmp_path, objective={"kind": kind}).objective, BAD)
        assert math.isfinite(ev.value) and ev.value > 0
    no_truth = replace(problem, datasets=[replace(d, X=None, state_names=[])
                                          for d in problem.datasets])
    with pytest.raises(ValueError, match="base: .*needs datasets with ground truth"):
        run_study(no_truth, _tune(tmp_path, study_name="nt"))


def test_pruned_chunks_score_like_one_batch(problem: Any, tmp_path: Path) -> None:
    tune = _tune(tmp_path, n_trials=14, sampler="random", prune_chunks=2)
    res = run_study(problem, tune)
    done = [t for t in res.trials if t["state"] == "COMPLETE"]
    assert len(done) >= 10  # the median pruner only starts after 10 trials
    space = tune.space()
    for t in done[-3:]:
        whole = evaluate(problem, tune.objective, space.config_from(t["params"]),
                         res.reference)
        assert whole.value == pytest.approx(t["value"], rel=1e-9)


@pytest.mark.parametrize("name", ["tune-battery", "tune-battery-ukf", "tune-battery-mhe",
                                  "tune-ev-friction", "tune-ev-friction-ukf",
                                  "tune-ev-friction-mhe"])
def test_tuning_job_files_build_their_studies(name: str) -> None:
    from estune.experiments.tuning_job import _options

    root = Path(__file__).resolve().parents[2]
    job = load_job(root / "jobs" / f"{name}.yaml")
    opts, tune = _options(job)
    assert opts.eval_realisations > 0 and tune.study_name == name
    labels = {e.label for e in job.estimators}
    space = {p.name: p for p in tune.space().params}
    suffix = name.split("-")[-1]
    assert space and tune.estimator == (suffix if suffix in ("ukf", "mhe") else "ekf")
    if tune.estimator == "mhe":
        # the window is an integer of the space, never above the hand-tuned (base) window
        hand = next(e for e in job.estimators if e.label == job.options["tune"]["base"])
        assert space["N"].kind == "int" and space["N"].high <= hand.config["N"]
        assert tune.base["solver"] == "gn"
    assert job.options["tune"]["base"] in labels
