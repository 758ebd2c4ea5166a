"""Window sweep job kind: one record per window, ARMSE and time stored like any job."""

from __future__ import annotations

import json

import pytest


def test_window_sweep_job(tmp_path):
    pytest.importorskip("estune.models.battery")
    from estune.experiments.runner import run_job

    job = {"job": "ws-test", "kind": "window_sweep", "model": {"name": "battery", "Ts": 10.0},
           "dataset": {"simulate": "battery-soc", "options": {"duration": 1200.0}},
           "noise": [0.0003], "realisations": 2,
           "x0": {"fixed": [0.0, 0.9, 0.05, 0.05, 500.0]},
           "metrics": {"variables": ["SOC", "R_s"], "armse_last": 20},
           "options": {"windows": [2, 8], "mhe": {"rho": [1e-8, 1e4, 1e-8, 1e-8, 1e-8],
                                                 "solver": "gn", "jit": False}}}
    records = run_job(job, tmp_path)
    assert [r["N"] for r in records] == [2, 8]
    for r in records:
        assert r["metrics"]["armse"]["SOC"] >= 0 and r["metrics"]["time_per_sample_s"] > 0
    # a longer window sees more data: the parameter estimate improves
    assert records[1]["metrics"]["armse"]["R_s"] < records[0]["metrics"]["armse"]["R_s"]
    for r in records:  # conventional never below the thesis's (RMS >= mean of RMS(t))
        assert r["metrics"]["armse"]["SOC"] >= r["metrics"]["armse_thesis"]["SOC"] * (1 - 1e-12)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["kind"] == "window_sweep" and len(doc["runs"]) == 2
    assert doc["schema_version"] == 2 and doc["runs"][0]["schema_version"] == 2
    assert "thesis ARMSE SOC" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "window_sweep.png").is_file()


def test_window_sweep_rejects_bad_options(tmp_path):
    from estune.experiments.runner import run_job
    from estune.experiments.spec import JobError

    job = {"job": "ws-bad", "kind": "window_sweep", "model": {"name": "battery", "Ts": 10.0},
           "dataset": {"simulate": "battery-soc", "options": {"duration": 600.0}},
           "options": {"windows": [0]}}
    with pytest.raises(JobError, match="options"):
        run_job(job, tmp_path)
