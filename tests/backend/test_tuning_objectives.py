"""Objectives without full truth: smoothness of parameter estimates and the Coulomb-counting
SOC reference of a battery."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from estune.experiments.runner import load_job
from estune.experiments.tuning_job import build_problem
from estune.tuning import ObjectiveSpec, evaluate
from estune.tuning.objectives import coulomb_reference, parameter_states, raw_scores
from test_tuning import JOB

# a reasonable tuning of the same cell (R near the noise variance, slow parameter walks)
GOOD = {"P0": [1e-4, 1e-4, 1e-4, 1e-4, 1e4], "Q": [1e-10, 1e-14, 1e-10, 1e-10, 1e-2],
        "R": [1e-7]}


@pytest.fixture(scope="module")
def problem() -> Any:
    job = load_job(JOB)
    return build_problem(job, "ekf", job.seed_list)


def test_coulomb_reference_is_the_simulated_soc(problem: Any) -> None:
    # the simulator moves SOC by Coulomb counting with the model's capacity: the reference
    # from the current and the true initial SOC must reproduce the simulated truth
    for ds in problem.datasets:
        soc = ds.X[:, ds.state_names.index("SOC")]
        ref = coulomb_reference(problem.model, ds, float(soc[0]))
        assert np.max(np.abs(ref - soc)) < 1e-9
        assert np.ptp(soc) > 0.05  # the record does discharge/charge the cell


def test_coulomb_soc_objective_ranks_tunings_and_needs_soc0(problem: Any) -> None:
    # the estimators start from a wrong SOC (0.7 instead of 0.9): a tuning that lets the
    # voltage correct SOC must end nearer the Coulomb count than one that keeps SOC stiff.
    # (From the true SOC a stiff filter is pure Coulomb counting and would win.)
    wrong = replace(problem, x0s=[np.array([0.0, 0.7, 0.05, 0.05, 500.0])
                                  for _ in problem.x0s])
    adapt = {**GOOD, "P0": [1e-4, 0.1, 1e-4, 1e-4, 1e4]}
    stiff = {**GOOD, "P0": [1e-4, 1e-8, 1e-4, 1e-4, 1e4],
             "Q": [1e-10, 1e-16, 1e-10, 1e-10, 1e-2]}
    spec = ObjectiveSpec(kind="coulomb_soc")  # soc0 from the simulated truth
    good = evaluate(wrong, spec, adapt)
    bad = evaluate(wrong, spec, stiff)
    assert good.details["raw"]["SOC"] < 0.5 * bad.details["raw"]["SOC"]
    ratio = evaluate(wrong, spec, adapt, reference=bad.details["raw"])
    assert ratio.value == pytest.approx(good.details["raw"]["SOC"] / bad.details["raw"]["SOC"])
    # real data without truth: the known initial SOC is enough
    no_truth = replace(wrong, datasets=[replace(d, X=None, state_names=[])
                                        for d in wrong.datasets])
    known = evaluate(no_truth, ObjectiveSpec(kind="coulomb_soc", soc0=0.9), adapt)
    assert known.value == pytest.approx(good.value, rel=1e-9)
    missing = evaluate(no_truth, spec, adapt)
    assert math.isnan(missing.value) and "objective.soc0" in missing.details["error"]


def test_coulomb_soc_needs_the_models_declaration() -> None:
    from estune.models import get_model

    model = get_model("ev_longitudinal", Ts=0.002)
    ds = SimpleNamespace(U=np.zeros((3, model.nu)), t=np.arange(3) * 0.002, T=3)
    with pytest.raises(ValueError, match=r"^objective\.kind: 'coulomb_soc' .*supported: "
                       r"\['armse', 'residual_rmse', 'nis', 'whiteness', 'smoothness'\]"):
        coulomb_reference(model, ds, 0.5)


def test_parameter_states_are_the_zero_dynamics_states() -> None:
    from estune.models import get_model

    assert parameter_states(get_model("battery", Ts=10.0)) == ["R_s", "R_p", "C_p"]
    assert parameter_states(get_model("ev_longitudinal", Ts=0.002)) == ["mu_p"]


def test_an_oscillating_estimate_is_less_smooth(problem: Any) -> None:
    T = problem.datasets[0].T
    nominal = np.asarray(problem.model.x_nominal, dtype=float)
    steady = np.tile(nominal, (T, 1))
    steady[:, 2] = np.linspace(0.05, 0.06, T)  # R_s drifting slowly
    wobbly = steady.copy()
    wobbly[:, 2] += 0.005 * (-1.0) ** np.arange(T)  # the same drift with a ±5 mΩ jitter
    spec = ObjectiveSpec(kind="smoothness", smooth_variables=["R_s"])
    smooth = raw_scores(problem, spec, [SimpleNamespace(x_hat=steady)], [0])
    rough = raw_scores(problem, spec, [SimpleNamespace(x_hat=wobbly)], [0])
    # (0.01 / 0.05)^2 per step for the jitter against (0.01 / T / 0.05)^2 for the drift
    assert rough["R_s"] == pytest.approx(0.04, rel=0.05)
    assert smooth["R_s"] < 1e-4 * rough["R_s"]


def test_smoothness_of_real_estimates_and_as_a_penalty(problem: Any) -> None:
    calm = dict(GOOD)
    jumpy = {**GOOD, "Q": [1e-10, 1e-14, 1e-4, 1e-4, 1e2]}  # parameters free to jump
    spec = ObjectiveSpec(kind="smoothness")  # default variables: the parameter states
    s_calm = evaluate(problem, spec, calm)
    s_jumpy = evaluate(problem, spec, jumpy, reference=s_calm.details["raw"])
    assert set(s_calm.details["raw"]) == {"R_s", "R_p", "C_p"}
    assert s_jumpy.value > 3.0  # rougher than the calm tuning (geometric mean of ratios)
    # as a penalty on a truth objective: the same ARMSE ratio times smoothness^w
    plain = ObjectiveSpec(kind="armse", variables=["SOC"])
    weighted = ObjectiveSpec(kind="armse", variables=["SOC"], smoothness_weight=0.5)
    ref = evaluate(problem, weighted, calm).details["raw"]
    a = evaluate(problem, plain, jumpy, reference=ref)
    b = evaluate(problem, weighted, jumpy, reference=ref)
    rough = math.exp(np.mean([math.log(b.details["raw"][f"smooth:{v}"] / ref[f"smooth:{v}"])
                              for v in ("R_s", "R_p", "C_p")]))
    assert b.value == pytest.approx(a.value * rough ** 0.5, rel=1e-9)
    assert b.value > a.value
