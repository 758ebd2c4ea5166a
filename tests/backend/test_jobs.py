"""Job files: validation errors name the field; expansion, execution and summaries."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import _runner_fakes as fakes
import numpy as np
import pytest
from estune.experiments import runner
from estune.experiments.spec import JobError

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    fakes.install(monkeypatch)


def _err(job: dict) -> str:
    with pytest.raises(JobError) as ei:
        runner.load_job(job)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def test_valid_job_loads(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    assert job.seed_list == [0, 1, 2]
    assert [e.label for e in job.estimators] == ["KF tuned", "KF matched"]


@pytest.mark.parametrize("mutate, expected", [
    (lambda j: j["estimators"][1]["config"].update(R=[[1.0, 2.0], [2.0, 1.0]]),
     "estimators[1].config.R: matrix must be positive definite"),
    (lambda j: j["estimators"][0]["config"].update(R=[0.1, 0.1]),
     "estimators[0].config.R: diagonal has 2 entries, expected 1"),
    (lambda j: j["estimators"][0]["config"].update(Qx=[1.0]),
     "estimators[0].config.Qx"),
    (lambda j: j["estimators"][0].update(estimator="nope"),
     "estimators[0].estimator: unknown estimator 'nope'"),
    (lambda j: j["model"].update(name="nomodel"), "model.name: unknown model 'nomodel'"),
    (lambda j: j["model"].update(params={"b": 1}), "model.params.b"),
    (lambda j: j["dataset"].update(simulate="nosim"), "dataset.simulate: unknown simulator"),
    (lambda j: j.update(noise=[-0.1]), "noise: "),
    (lambda j: j.update(seeds=[1, 2]), "give either 'realisations' or 'seeds'"),
    (lambda j: j["metrics"].update(variables=["x", "slip"]),
     "metrics.variables[1]: model 'decay' has no state"),
    (lambda j: j.update(x0={"fixed": [1.0, 2.0]}), "x0.fixed: expected 1 values"),
    (lambda j: j.update(x0={"fixed": [1.0], "truth": True}), "x0: give exactly one"),
    (lambda j: j.update(limits={"max_runs": 5}), "limits.max_runs: the job expands to 12 runs"),
    (lambda j: j.update(model={"name": "ev_longitudinal"}, estimators=[], published=[],
                        metrics={}, x0={"truth": True},
                        dataset={"simulate": "ev-friction", "options": {"duration": 100.0}},
                        limits={"max_samples": 10000}),
     "limits.max_samples: the simulated dataset has 50001 samples"),
    (lambda j: j["estimators"][1].update(label="KF tuned"), "labels must be unique"),
    (lambda j: j.update(job="bad name!"), "job: "),
    (lambda j: j["published"][0].update(label="nobody"), "published[0].label: no estimator"),
    (lambda j: j.pop("model"), "model: Field required"),
])
def test_bad_job_errors_name_the_field(fake: None, mutate, expected: str) -> None:
    job = copy.deepcopy(fakes.job_dict())
    mutate(job)
    assert expected in _err(job)


def test_bad_yaml_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("job: x\nmodel: [unclosed\n")
    msg = _err(str(p))  # type: ignore[arg-type]
    assert msg.startswith("job file: invalid YAML")
    assert "\n" not in msg


def test_expand_ids_are_stable_and_distinct(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    runs = runner.expand(job)
    assert len(runs) == 2 * 2 * 3
    ids = [r.run_id for r in runs]
    assert len(set(ids)) == len(ids)
    assert ids == [r.run_id for r in runner.expand(runner.load_job(fakes.job_dict()))]
    changed = fakes.job_dict()
    changed["estimators"][0]["config"]["Q"] = [1e-6]
    ids2 = [r.run_id for r in runner.expand(runner.load_job(changed))]
    assert ids2[0] != ids[0] and ids2[3] == ids[3]  # only the changed tuning moves
    assert pickle.loads(pickle.dumps(runs[0])) == runs[0]


def test_execute_run_metrics_against_hand_computation(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    run = runner.expand(job)[3 * 2 - 1]  # noise 0, "KF matched", seed 2
    res = runner.execute_run(run)
    assert res.status == "ok", res.reason
    ds = fakes.decay_sim(seed=run.seed, noise=run.noise, samples=120)
    # recompute the same filter by hand and the metrics from the arrays
    x0 = np.random.default_rng(np.random.SeedSequence([run.seed, 0x5EED])).uniform(0, 4, 1)
    cfg = fakes.KFConfig(P0=[10.0], Q=[1e-8], R=[1e-10])  # matched at zero noise -> floor
    tr = fakes.run(fakes.Decay(), ds, cfg, x0=x0)
    e = tr.x_hat[:, 0] - ds.X[:, 0]
    m = res.metrics
    # conventional (armse_last = 20: the last 21 samples) and the thesis's definitions
    # relative tolerances only: the errors of this run are tiny (zero noise)
    assert m["rmse"]["x"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-9, abs=0)
    assert m["armse"]["x"] == pytest.approx(np.sqrt(np.mean(e[-21:] ** 2)), rel=1e-9, abs=0)
    assert m["rmse_thesis"]["x"] == pytest.approx(np.mean(np.abs(e)), rel=1e-9, abs=0)
    assert m["armse_thesis"]["x"] == pytest.approx(np.mean(np.abs(e[-21:])), rel=1e-9, abs=0)
    # the trace tells the definitions apart
    assert m["rmse"]["x"] != pytest.approx(m["rmse_thesis"]["x"], rel=1e-3, abs=0)
    assert "rmse_total" not in m
    e_sq = tr.x_hat[:, 0] ** 2 - ds.X[:, 0] ** 2
    assert m["rmse_thesis"]["x_sq"] == pytest.approx(np.mean(np.abs(e_sq)))
    assert 0 <= m["r2"]["x"] <= 1
    assert set(m) >= {"rmse", "armse", "rmse_thesis", "armse_thesis", "r2", "r2_raw",
                      "time_per_sample_s", "setup_s", "residual_rmse", "nis_mean",
                      "nis_in_band", "whiteness"}
    rec = res.record()
    json.dumps(rec, allow_nan=False)
    assert rec["schema_version"] == 2
    assert rec["run_id"] == run.run_id and rec["status"] == "ok"
    assert rec["failed_samples"] == 0


def test_match_noise_sets_R_from_the_simulator(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    run = next(r for r in runner.expand(job) if r.noise == 0.05 and r.estimator.match_noise)
    prep = runner._prepare(run)
    ds = fakes.decay_sim(seed=run.seed, noise=0.05, samples=120)
    std = 0.05 * np.sqrt(np.mean(ds.X[:, 0] ** 2))
    assert prep.config.R == [pytest.approx(std**2)]


def test_failures_become_status_not_exceptions(fake: None) -> None:
    job = fakes.job_dict()
    job["estimators"][0]["config"]["explode"] = True
    job["dataset"]["options"] = {"samples": 1}  # every run fails in setup
    spec = runner.load_job(job)
    res = runner.execute_run(runner.expand(spec)[0])
    assert res.status == "failed" and res.reason.startswith("setup: ValueError: samples")
    spec = runner.load_job(fakes.job_dict())
    boom = runner.load_job({**fakes.job_dict(), "estimators": [
        {"estimator": "kf", "config": {"P0": [1.0], "Q": [0.0], "R": [1.0], "explode": True}}],
        "published": []})
    results = runner.run_estimation_job(boom, None)
    assert {r.status for r in results} == {"failed"}
    assert results[0].reason == "estimator: FloatingPointError: boom"
    assert spec  # the good job is unaffected


def test_grouped_execution_equals_single_runs(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    grouped = runner.run_estimation_job(job, None)
    single = [runner.execute_run(r) for r in runner.expand(job)]
    assert [r.run_id for r in grouped] == [r.run_id for r in single]
    for a, b in zip(grouped, single, strict=True):
        assert a.metrics["armse"] == pytest.approx(b.metrics["armse"])


def test_summarise_rows_and_published(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    results = runner.run_estimation_job(job, None)
    rows = runner.summarise(job, results)
    # the job file's published "armse" is the thesis's ARMSE (the v1 name keeps its meaning)
    assert runner.load_job(fakes.job_dict()).published[0].metric == "armse_thesis"
    row = next(r for r in rows if r["label"] == "KF tuned" and r["variable"] == "x"
               and r["metric"] == "armse_thesis" and r["noise"] == 0.05)
    conventional = next(r for r in rows if r["label"] == "KF tuned" and r["variable"] == "x"
                        and r["metric"] == "armse" and r["noise"] == 0.05)
    assert conventional.get("published") is None
    vals = [r.metrics["armse_thesis"]["x"] for r in results
            if r.run.estimator.label == "KF tuned" and r.run.noise == 0.05]
    assert row["n"] == 3
    assert row["mean"] == pytest.approx(np.mean(vals))
    assert row["std"] == pytest.approx(np.std(vals, ddof=1))
    assert row["published"] == 0.01 and row["source"] == "T0"
    assert row["ratio"] == pytest.approx(row["mean"] / 0.01)
    mc = next(r for r in rows if r["label"] == "KF tuned" and r["variable"] == "x"
              and r["metric"] == "armse_mc" and r["noise"] == 0.05)
    E = np.stack([r.estimate[:, 0] - r.truth[:, 0] for r in results
                  if r.run.estimator.label == "KF tuned" and r.run.noise == 0.05])
    assert mc["mean"] == pytest.approx(np.mean(np.sqrt(np.mean(E**2, axis=0))[-21:]))
    # the same rows from the JSON records (what the service stores), minus the MC rows
    from_records = runner.summarise(job, [r.record() for r in results])
    assert [r for r in rows if not r["metric"].endswith("_mc")] == from_records


def test_quick_version(fake: None) -> None:
    job = runner.load_job(fakes.job_dict()).quick_version()
    assert job.seed_list == [0, 1]
    assert job.dataset.options == {"samples": 40}


def test_write_outputs(fake: None, tmp_path: Path) -> None:
    job = runner.load_job(fakes.job_dict())
    results = runner.run_job(job, tmp_path, quick=True, command="estune run tiny.yaml")
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["job"] == "tiny" and len(doc["runs"]) == len(results) == 8
    for key in ("run_id", "estimator", "label", "config", "seed", "noise", "metrics",
                "status", "failed_samples"):
        assert key in doc["runs"][0]
    for key in ("estimator", "label", "variable", "metric", "noise", "mean", "std", "n",
                "published"):
        assert key in doc["summary"][0]
    report = (tmp_path / "report.md").read_text()
    assert "Tiny test job" in report and "estune run tiny.yaml" in report
    assert (tmp_path / "estimate_noise0.05.png").stat().st_size > 1000
    assert "rmse_db_noise0.png" in report


@pytest.mark.parametrize("path", sorted((REPO / "jobs").glob("*.yaml")), ids=lambda p: p.name)
def test_committed_job_files_are_valid(path: Path) -> None:
    try:
        runner.load_job(path)
    except JobError as exc:
        if "is not available" in str(exc):
            pytest.skip(f"an estimator of {path.name} has not landed: {exc}")
        raise


def test_executor_map_gives_the_same_results(fake: None) -> None:
    from concurrent.futures import ThreadPoolExecutor

    job = runner.load_job(fakes.job_dict())
    seen: list[tuple[int, int]] = []
    with ThreadPoolExecutor(max_workers=2) as ex:
        par = runner.run_estimation_job(job, None, progress=lambda d, n, r: seen.append((d, n)),
                                        executor=ex)
    ser = runner.run_estimation_job(job, None)
    assert [r.run_id for r in par] == [r.run_id for r in ser]
    assert [r.metrics["rmse"] for r in par] == [r.metrics["rmse"] for r in ser]
    assert seen[-1] == (12, 12) and len(seen) == 12


def test_registered_dataset_with_slice_and_real_ekf() -> None:
    """A job on a bundled dataset (registry), sliced, with the dataset's model params merged."""
    from estune.data.registry import dataset_exists

    if not dataset_exists("battery-soc-sim"):
        pytest.skip("bundled battery sample not found")
    job = runner.load_job({
        "job": "bat-registry", "model": {"name": "battery"},
        "dataset": {"name": "battery-soc-sim", "slice": {"start": 10, "stop": 310}},
        "x0": {"truth": True},
        "estimators": [{"estimator": "ekf", "config": {
            "P0": [1e-4, 1e-4, 1e-6, 1e-6, 1.0], "Q": [1e-10, 1e-12, 1e-12, 1e-12, 1e-6],
            "R": [1.3e-6]}}],
        "metrics": {"variables": ["SOC", "U_t"], "armse_last": 50},
    })
    (run,) = runner.expand(job)
    prep = runner._prepare(run)
    assert prep.dataset.T == 300
    ocv = prep.dataset.meta["model_params"]["battery"]["ocv_coeffs"]
    assert list(prep.model.p.ocv_coeffs) == ocv
    res = runner.execute_run(run)
    assert res.status == "ok", res.reason
    # started at the truth with a matched filter: SOC stays within a few 1e-4
    assert res.metrics["rmse"]["SOC"] < 1e-3
    assert res.metrics["r2"]["U_t"] > 0.99
