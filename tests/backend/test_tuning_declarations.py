"""Models declare their tuning objectives and channels (``Model.tuning``); the objectives,
the API (GET /api/models ``objectives``, POST /api/tuning) and tuning jobs read only that
declaration: a model with other channel names gets the same Coulomb objective, a model
without the declaration a 4xx naming ``objective.kind``."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from service_fixtures import client, settings  # noqa: F401 - fixtures

REPO = Path(__file__).resolve().parents[2]
GENERIC = ["armse", "residual_rmse", "nis", "whiteness", "smoothness"]

# a cell whose signals are named nothing like the battery's (charge q, current amps)
CELL = """
name: cell_renamed
title: Cell with other channel names
default_Ts: 10
states:
  - {name: q, lower: 0, upper: 1, nominal: 0.5}
  - {name: r0, unit: Ohm, lower: 0.001, upper: 1, nominal: 0.05, estimated}
inputs:
  - {name: amps, unit: A}
outputs:
  - {name: v, unit: V}
params:
  cap_ah: {value: 1.5, unit: Ah}
  eff: {value: 0.95}
step:
  q: q - eff*amps*Ts/(3600*cap_ah)
output:
  v: 3.4 + 0.8*q - r0*amps
tuning:
  variables: [q, v]
  coulomb_soc: {state: q, current: amps, capacity: cap_ah, efficiency: eff}
"""


def _cell_dataset(model: Any, T: int = 200) -> Any:
    from estune.data.schema import Dataset

    U = (1.0 + np.sin(np.arange(T) / 7.0))[:, None]  # mostly discharging
    X = model.simulate(np.array([0.9, 0.05]), U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T.reshape(T, 1)
    return Dataset("cell-sim", np.arange(T) * model.Ts, U, Z, ["amps"], ["v"], X=X,
                   state_names=["q", "r0"])


def test_a_declared_model_with_other_channel_names_gets_the_coulomb_objective() -> None:
    from estune.models.declarative import declare
    from estune.tuning import ObjectiveSpec, Problem
    from estune.tuning.catalogue import (
        default_variables,
        objectives_for,
        supported_kinds,
    )
    from estune.tuning.objectives import coulomb_reference, raw_scores

    model = declare(CELL)()
    assert supported_kinds(model) == [*GENERIC, "coulomb_soc"]
    coulomb = objectives_for(model)[-1]
    assert coulomb["channels"] == {"state": "q", "current": "amps", "capacity": "cap_ah",
                                   "efficiency": "eff"}
    assert default_variables(model) == ["q", "v"]
    assert default_variables(model, ["q"]) == ["q"]  # v needs truth of every state
    ds = _cell_dataset(model)
    # the model's own step is a Coulomb count with its efficiency and capacity: the reference
    # read through the declared channels must reproduce the simulated charge
    q = ds.X[:, 0]
    assert np.ptp(q) > 0.05
    assert np.max(np.abs(coulomb_reference(model, ds, float(q[0])) - q)) < 1e-12
    # a constant 0.01 offset of the estimate scores 0.01, under the declared state's name
    problem = Problem(model=model, datasets=[ds], x0s=[None], estimator="ekf")
    trace = SimpleNamespace(x_hat=ds.X + np.array([0.01, 0.0]))
    raw = raw_scores(problem, ObjectiveSpec(kind="coulomb_soc"), [trace], [0])
    assert list(raw) == ["q"] and raw["q"] == pytest.approx(0.01, rel=1e-9)
    # armse without variables scores the declared ones
    assert list(raw_scores(problem, ObjectiveSpec(), [trace], [0])) == ["q", "v"]


def test_a_python_model_with_renamed_channels_registers_its_declaration() -> None:
    from estune.models import get_model, register_model, unregister_model
    from estune.models.base import Var
    from estune.models.battery import BatteryThevenin
    from estune.models.tuning_decl import CoulombSOC, TuningDecl
    from estune.tuning.catalogue import supported_kinds
    from estune.tuning.objectives import coulomb_reference

    class Renamed(BatteryThevenin):
        name = "battery_renamed"
        states = tuple(Var("charge", "", 0.0, 1.0, 0.5) if v.name == "SOC" else v
                       for v in BatteryThevenin.states)
        inputs = (Var("amps", "A", -10.0, 10.0, 1.0),)
        tuning = TuningDecl(coulomb_soc=CoulombSOC(state="charge", current="amps",
                                                   capacity="C_n"))

    register_model(Renamed)
    try:
        model = get_model("battery_renamed", {"eta": 1.0, "C_n": 3.0})
        assert "coulomb_soc" in supported_kinds(model)
        from estune.data.schema import Dataset

        U = np.full((50, 1), 2.0)
        X = model.simulate(np.array([0.0, 0.8, 0.05, 0.05, 500.0]), U)
        ds = Dataset("renamed", np.arange(50) * 10.0, U, np.zeros((50, 1)), ["amps"],
                     ["U_t"])
        # 2 A for 49 steps of 10 s from a 3 Ah cell: the count and the model agree
        ref = coulomb_reference(model, ds, 0.8)
        assert ref[-1] == pytest.approx(0.8 - 2.0 * 490.0 / 3600.0 / 3.0, rel=1e-12)
        assert np.max(np.abs(ref - X[:, 1])) < 1e-12
    finally:
        unregister_model("battery_renamed")


def test_a_declaration_naming_a_missing_channel_is_refused() -> None:
    from estune.models import register_model
    from estune.models.declarative import check
    from estune.models.quarter_car import QuarterCar
    from estune.models.tuning_decl import CoulombSOC, TuningDecl

    _cls, errs = check(CELL.replace("current: amps", "current: i"))
    assert [(e.field, e.line) for e in errs] == [("tuning.coulomb_soc.current", 21)]
    assert "'i' is not one of the model's inputs ['amps']" in str(errs[0])
    _cls, errs = check(CELL.replace("variables: [q, v]", "variables: [q, soc]"))
    assert [e.field for e in errs] == ["tuning.variables.1"]

    class Wrong(QuarterCar):
        name = "quarter_car_wrong"
        tuning = TuningDecl(coulomb_soc=CoulombSOC(state="v", current="T", capacity="C_n"))

    with pytest.raises(TypeError, match=r"tuning\.coulomb_soc\.capacity: 'C_n' is not one "
                                        r"of the model's parameters"):
        register_model(Wrong)


def test_models_api_lists_each_models_objectives(client: Any) -> None:  # noqa: F811
    listed = {m["name"]: m for m in client.get("/api/models").json()}
    kinds = {n: [o["kind"] for o in m["objectives"]] for n, m in listed.items()}
    assert kinds["battery"] == [*GENERIC, "coulomb_soc"]
    assert kinds["quarter_car"] == GENERIC and kinds["ev_longitudinal"] == GENERIC
    battery = listed["battery"]["objectives"]
    assert battery[-1]["channels"] == {"state": "SOC", "current": "i", "capacity": "C_n",
                                       "efficiency": "eta"}
    assert [o["truth"] for o in battery] == [True] + [False] * 5
    assert listed["ev_longitudinal"]["tuning"]["variables"] == ["mu_p"]
    r = client.post("/api/models", json={"text": CELL})
    assert r.status_code == 201, r.text
    assert [o["kind"] for o in r.json()["objectives"]] == [*GENERIC, "coulomb_soc"]
    r = client.post("/api/models/validate", json={"text": CELL})
    assert r.json()["model"]["objectives"][-1]["channels"]["state"] == "q"


def test_coulomb_soc_on_a_model_without_the_declaration_is_a_422(client: Any) -> None:  # noqa: F811
    body = {"dataset": "quarter-car-slip-sim", "model": "quarter_car", "estimator": "ekf",
            "base": {"P0": [1.0, 1.0], "Q": [1e-4, 1e-4], "R": [1e-2]},
            "objective": {"kind": "coulomb_soc"}, "n_trials": 2}
    r = client.post("/api/tuning", json=body)
    assert r.status_code == 422, r.text
    err = r.json()["errors"][0]
    assert err["field"] == "objective.kind"
    assert "quarter_car" in err["message"] and str(GENERIC) in err["message"]


def test_a_tuning_job_with_an_undeclared_objective_names_the_field() -> None:
    import yaml
    from estune.experiments.runner import load_job
    from estune.experiments.spec import JobError

    raw = yaml.safe_load((REPO / "jobs" / "tune-ev-friction.yaml").read_text())
    assert load_job(raw).kind == "tuning"  # as published it loads
    raw["options"]["tune"]["objective"] = {"kind": "coulomb_soc"}
    with pytest.raises(JobError, match=r"^options\.tune\.objective\.kind: .coulomb_soc. is not "
                                       r"offered for model .ev_longitudinal."):
        load_job(raw)  # validates the kind's options
