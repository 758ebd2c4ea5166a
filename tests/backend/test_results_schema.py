"""Results schema 2 (ARCHITECTURE "Metrics names"): the per-run definitions on a constructed
trace, and version-1 documents read through read_results under the new names."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import _runner_fakes as fakes
import numpy as np
import pytest
from estune.estimators.base import Trace
from estune.experiments import runner
from estune.experiments.report import render_report
from estune.experiments.results import (
    SCHEMA_VERSION,
    read_record,
    read_results,
    read_stored_summary,
)

REPO = Path(__file__).resolve().parents[2]
# docs/results/quarter-car-slip/results.json as stored before schema 2 (commit 0e0674b), cut to
# the first realisation of each tuning and noise level; the reports in docs/results are now v2
V1_DOC = Path(__file__).with_name("fixtures") / "results-v1-quarter-car-slip.json"


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    fakes.install(monkeypatch)


def test_definitions_on_a_constructed_trace(fake: None) -> None:
    job = runner.load_job(fakes.job_dict())
    run = runner.expand(job)[0]
    ds = fakes.decay_sim(seed=0, samples=120)
    # an error with a sign change and a trend, so mean |e| and sqrt(mean e²) differ
    t = np.arange(ds.T)
    e = 0.3 * np.sin(t / 7.0) + 1e-3 * t - 0.05
    trace = Trace(estimator="kf", state_names=["x"], x_hat=(ds.X[:, 0] + e)[:, None],
                  time_per_sample_s=1e-6)
    res = runner.finish_run(run, fakes.Decay(), ds, trace, 0.0)
    assert res.status == "ok", res.reason
    m = res.metrics
    last = e[-(job.metrics.armse_last + 1):]
    assert m["rmse"]["x"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert m["armse"]["x"] == pytest.approx(np.sqrt(np.mean(last**2)), rel=1e-12)
    assert m["rmse_thesis"]["x"] == pytest.approx(np.mean(np.abs(e)), rel=1e-12)
    assert m["armse_thesis"]["x"] == pytest.approx(np.mean(np.abs(last)), rel=1e-12)
    assert m["rmse"]["x"] > m["rmse_thesis"]["x"] * 1.01  # the two are told apart
    rec = res.record()
    assert rec["schema_version"] == SCHEMA_VERSION
    assert read_record(rec) is rec  # a schema-2 record is read as it is


def test_written_document_has_the_schema_version(fake: None, tmp_path: Path) -> None:
    job = runner.load_job(fakes.job_dict())
    runner.run_job(job, tmp_path, quick=True)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["schema_version"] == 2
    assert read_results(doc) is doc
    assert {"rmse", "armse", "rmse_thesis", "armse_thesis"} <= set(doc["runs"][0]["metrics"])
    report = (tmp_path / "report.md").read_text()
    # one line says which definition is which
    assert "`rmse` = sqrt(mean e²)" in report and "`rmse_thesis` = the thesis's" in report


def test_a_v1_document_reads_under_the_new_names() -> None:
    v1 = json.loads(V1_DOC.read_text())
    assert "schema_version" not in v1
    before = copy.deepcopy(v1)
    doc = read_results(v1)
    assert v1 == before  # upgraded in a copy
    assert doc["schema_version"] == 2 and doc["upgraded_from"] == 1
    for old, new in zip(v1["runs"], doc["runs"], strict=True):
        if old["status"] != "ok":
            continue
        m, n = old["metrics"], new["metrics"]
        assert n["rmse_thesis"] == m["rmse"] and n["armse_thesis"] == m["armse"]
        assert n["rmse"] == m["rmse_total"]
        assert "armse" not in n and "rmse_total" not in n  # never computed in version 1
        assert n["r2"] == m["r2"]
    renamed = {"rmse": "rmse_thesis", "armse": "armse_thesis", "rmse_total": "rmse"}
    assert [r["metric"] for r in doc["summary"]] == [renamed.get(r["metric"], r["metric"])
                                                     for r in v1["summary"]]
    # the MC rows kept their names and meaning
    assert any(r["metric"] == "armse_mc" for r in doc["summary"])
    # the published values sit beside the thesis's metrics
    pubs = {r["metric"] for r in doc["summary"] if r.get("published") is not None}
    assert pubs and pubs <= {"rmse_thesis", "armse_thesis", "r2", "time_per_sample_s",
                             "run_s", "error_pct"}
    # read again: already version 2, nothing changes
    assert read_results(doc) is doc


def test_a_v1_document_renders_a_report() -> None:
    doc = read_results(json.loads(V1_DOC.read_text()))
    job = runner.load_job(doc["spec"])
    assert {p.metric for p in job.published} & {"rmse_thesis", "armse_thesis"}
    text = render_report(job, doc)
    assert "## thesis ARMSE" in text or "## thesis mean RMSE(t)" in text
    assert "## ARMSE (sqrt(mean e²)" not in text  # no conventional ARMSE in version 1


def test_stored_summary_version_is_told_by_its_names() -> None:
    v1 = [{"metric": "rmse", "mean": 1.0}, {"metric": "rmse_total", "mean": 2.0},
          {"metric": "rmse_mc", "mean": 3.0}]
    assert [r["metric"] for r in read_stored_summary(v1)] == ["rmse_thesis", "rmse",
                                                               "rmse_mc"]
    v2 = [{"metric": "rmse", "mean": 2.0}, {"metric": "rmse_thesis", "mean": 1.0}]
    assert read_stored_summary(v2) == v2


def test_a_newer_schema_is_refused() -> None:
    with pytest.raises(ValueError, match="schema_version"):
        read_results({"schema_version": SCHEMA_VERSION + 1, "runs": []})


def test_a_record_with_thesis_names_is_not_renamed() -> None:
    # e.g. a quick run saved with schema-2 names but without its version
    rec = {"metrics": {"rmse": {"x": 2.0}, "armse": {"x": 1.5}, "rmse_thesis": {"x": 1.0}}}
    assert read_record(rec) is rec
    old = {"metrics": {"rmse": {"x": 1.0}, "rmse_total": {"x": 2.0}}}
    assert read_record(old)["metrics"] == {"rmse_thesis": {"x": 1.0}, "rmse": {"x": 2.0}}
