"""The tuning objective's ARMSE: conventional by default, the thesis's on request, and a study
keeps the definition it was made with (a study from before definitions were recorded keeps
the thesis's scale its stored base scores are in)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estune.experiments.runner import load_job
from estune.experiments.tuning_job import build_problem
from estune.tuning import TuneConfig, evaluate, run_study
from estune.tuning.objectives import ObjectiveSpec, raw_scores, run_traces
from test_tuning import BAD, JOB


@pytest.fixture(scope="module")
def problem() -> Any:
    job = load_job(JOB)
    return build_problem(job, "ekf", job.seed_list)


def test_conventional_and_thesis_armse_from_the_errors(problem: Any) -> None:
    idx = list(range(len(problem.datasets)))
    traces, _ = run_traces(problem, BAD, idx)
    j = problem.model.state_index("SOC")
    E = np.stack([tr.x_hat[:, j] - ds.X[:, list(ds.state_names).index("SOC")]
                  for tr, ds in zip(traces, problem.datasets, strict=True)])
    last = E[:, -101:]
    conv = raw_scores(problem, ObjectiveSpec(variables=["SOC"]), traces, idx)
    thesis = raw_scores(problem, ObjectiveSpec(variables=["SOC"], armse_definition="thesis"),
                        traces, idx)
    assert conv["SOC"] == pytest.approx(np.sqrt(np.mean(last**2)), rel=1e-12)
    assert thesis["SOC"] == pytest.approx(np.mean(np.sqrt(np.mean(last**2, axis=0))),
                                          rel=1e-12)


def _tune(tmp_path: Path, **objective: Any) -> TuneConfig:
    return TuneConfig.model_validate({
        "estimator": "ekf", "base": BAD, "spread": 1e4, "sampler": "random", "seed": 3,
        "objective": {"variables": ["SOC", "R_s"], "armse_last": 100, **objective},
        "storage": f"sqlite:///{tmp_path / 'study.db'}", "study_name": "d"})


def test_a_study_keeps_its_definition_when_resumed(problem: Any, tmp_path: Path) -> None:
    import sqlalchemy as sa

    new = run_study(problem, _tune(tmp_path / "new"), n_trials=2)
    assert new.armse_definition == "conventional"
    # a study as made before definitions were recorded: thesis scores, no record of it
    old = _tune(tmp_path, armse_definition="thesis")
    first = run_study(problem, old, n_trials=2)
    engine = sa.create_engine(old.storage or "")
    with engine.begin() as c:
        c.execute(sa.text("DELETE FROM study_user_attributes WHERE key = 'armse_definition'"))
    engine.dispose()
    resumed = _tune(tmp_path)  # asks for the default (conventional) definition
    res = run_study(problem, resumed, n_trials=3)
    assert res.new_trials == 1 and res.armse_definition == "thesis"
    assert res.reference == first.reference
    last = res.trials[-1]
    config = resumed.space().config_from(last["params"])
    thesis = evaluate(problem, old.objective, config, res.reference)
    assert last["raw"] == pytest.approx(thesis.details["raw"], rel=1e-9)
    assert last["value"] == pytest.approx(thesis.value, rel=1e-9)
