"""One contract, every state estimator (Stone Soup style).

Each registered state estimator (``estimator_names()`` minus the parameter identifiers) needs a
``CASES`` entry: a config that works on the toy model of ``_toy_model`` and a few invalid
settings that must be rejected with a ValueError naming the field. Adding an estimator to the
registry without an entry here fails ``test_every_state_estimator_has_a_case``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _toy_model import KALMAN_SETTINGS, X0_GUESS, X0_TRUE, Toy, toy_dataset
from estune.estimators import Status, estimator_names, parse_config, run

#: identifiers of model parameters from regressors, not state estimators
PARAMETER_ESTIMATORS = {"ls", "rls"}
T = 300

_KALMAN_BAD = [("R", [[1.0, 2.0], [2.0, 1.0]]),  # symmetric but indefinite
               ("R", [1e-4, -1e-4]),  # negative variance
               ("Q", [1e-6, 1e-6]),  # wrong diagonal length (3 states)
               ("P0", [[0.1, 0.0], [0.0, 0.1]])]  # wrong matrix shape


@dataclass
class Case:
    config: dict[str, Any]
    #: (field, invalid value): parse_config + run must raise a ValueError naming the field
    bad: list[tuple[str, Any]] = field(default_factory=list)
    #: optional one-off preparation (e.g. training a network) in a scratch folder; returns
    #: settings added to ``config``
    prepare: Callable[[Path], dict[str, Any]] | None = None
    #: "converges": the mean scaled error over the last 50 samples is below this fraction of
    #: the initial one
    converge_to: float = 0.2


def _train_nnmhe(folder: Path) -> dict[str, Any]:
    """A small NNMHE trained on EKF estimates of the toy record (the contract needs a working
    network, not a good one)."""
    from estune.estimators import ekf, nnmhe

    model, ds = Toy(), toy_dataset(T=T)
    teacher = ekf.run(model, ds, ekf.Config(**KALMAN_SETTINGS)).x_hat
    cfg = nnmhe.TrainConfig(N=5, hidden=16, max_epochs=400, patience=100, train_fraction=0.7)
    net, _ = nnmhe.train(model, ds.U, ds.Z, teacher, np.asarray(X0_GUESS), cfg)
    net.save(folder / "nnmhe-toy")
    return {"model_dir": str(folder / "nnmhe-toy")}


_MHE_ARRIVAL = {"arrival": "ekf", "arrival_Q": [1e-6, 1e-6, 1e-6], "arrival_R": [1e-4, 1e-4],
                "x0": X0_GUESS}

CASES: dict[str, Case] = {
    "ekf": Case({"estimator": "ekf", **KALMAN_SETTINGS}, _KALMAN_BAD),
    "ukf": Case({"estimator": "ukf", **KALMAN_SETTINGS}, _KALMAN_BAD),
    "mhe": Case({"estimator": "mhe", "N": 8, "P": [10.0, 10.0, 1.0], "Q": [1e4, 1e4],
                 "solver": "gn", "arrival": "ekf", "arrival_Q": [1e-6, 1e-6, 1e-6],
                 "arrival_R": [1e-4, 1e-4], "x0": X0_GUESS},
                [("Q", [1e4]), ("P", [-1.0, 1.0, 1.0]), ("N", 0)]),
    # the same MHE through the structure-exploiting solvers ("<estimator>:<variant>" keys)
    "mhe:fatrop": Case({"estimator": "mhe", "N": 8, "P": [10.0, 10.0, 1.0], "Q": [1e4, 1e4],
                        "solver": "fatrop", **_MHE_ARRIVAL},
                       [("formulation", "single_shooting")]),
    "mhe:sqp-hpipm": Case({"estimator": "mhe", "N": 8, "P": [10.0, 10.0, 1.0],
                           "Q": [1e4, 1e4], "solver": "sqp", "qpsol": "hpipm",
                           **_MHE_ARRIVAL}, [("formulation", "single_shooting")]),
    # a network trained for seconds on 210 samples of EKF estimates: it learns, not well
    "nnmhe": Case({"estimator": "nnmhe", "x0": X0_GUESS}, [("model_dir", "/nonexistent")],
                  prepare=_train_nnmhe, converge_to=0.5),
    "pf": Case({"estimator": "pf", "particles": 1000, "roughening": 0.5, **KALMAN_SETTINGS},
               [*_KALMAN_BAD, ("particles", 1), ("roughen", ["nope"])]),
}


def state_estimators() -> list[str]:
    return [n for n in estimator_names() if n not in PARAMETER_ESTIMATORS]


def covered() -> list[str]:
    names = state_estimators()
    return [n for n in CASES if n.split(":")[0] in names]


#: (estimator, check) -> reason: known contract violations, visible as strict xfails (they turn
#: into failures once fixed, so the entry gets removed)
KNOWN_FAILURES: dict[tuple[str, str], str] = {
}


def cases_for(check: str) -> list[Any]:
    return [pytest.param(n, marks=pytest.mark.xfail(reason=KNOWN_FAILURES[(n, check)],
                                                    strict=True))
            if (n, check) in KNOWN_FAILURES else n for n in covered()]


_PREPARED: dict[str, dict[str, Any]] = {}


@pytest.fixture(scope="session")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("contract")


def config_of(name: str, scratch: Path) -> dict[str, Any]:
    case = CASES[name]
    if case.prepare is not None and name not in _PREPARED:
        _PREPARED[name] = case.prepare(scratch)
    return {**case.config, **_PREPARED.get(name, {})}


@pytest.fixture
def run_case(scratch: Path) -> Callable[..., Any]:
    def _run(name: str, ds: Any, **overrides: Any) -> Any:
        return run(Toy(), ds, parse_config({**config_of(name, scratch), **overrides}))
    return _run


def test_every_state_estimator_has_a_case() -> None:
    missing = [n for n in state_estimators() if n not in CASES]
    assert not missing, f"add a CASES entry in {__file__} for: {missing}"


@pytest.mark.parametrize("name", covered())
def test_trace_shapes(name: str, run_case: Callable[..., Any]) -> None:
    model, ds = Toy(), toy_dataset(T=T)
    tr = run_case(name, ds)
    assert tr.estimator == name.split(":")[0]
    assert tr.state_names == model.state_names()
    assert tr.x_hat.shape == (T, model.nx)
    assert tr.status.shape == (T,) and tr.status.dtype.kind == "i"
    for attr, shape in (("x_std", (T, model.nx)), ("innovations", (T, model.nz)),
                        ("residuals", (T, model.nz)), ("nis", (T,))):
        value = getattr(tr, attr)
        assert value is None or value.shape == shape, f"{attr}: {value.shape} != {shape}"
    assert np.isfinite(tr.time_per_sample_s) and tr.time_per_sample_s > 0
    assert tr.setup_s >= 0
    tr.to_dict()  # JSON-able summary works


@pytest.mark.parametrize("name", cases_for("bounds"))
def test_estimates_respect_the_state_bounds(name: str, run_case: Callable[..., Any]) -> None:
    """Start outside the bounds (k = 12 > 10): every estimate stays inside them."""
    model, ds = Toy(), toy_dataset(T=T)
    tr = run_case(name, ds, x0=[0.5, 0.0, 12.0])
    assert np.all(tr.x_hat >= model.x_lower) and np.all(tr.x_hat <= model.x_upper)


@pytest.mark.parametrize("name", covered())
def test_same_seeded_data_gives_an_identical_trace(name: str, run_case: Callable[..., Any]) -> None:
    a = run_case(name, toy_dataset(T=T, seed=3))
    b = run_case(name, toy_dataset(T=T, seed=3))
    np.testing.assert_array_equal(a.x_hat, b.x_hat)
    np.testing.assert_array_equal(a.status, b.status)
    c = run_case(name, toy_dataset(T=T, seed=4))
    assert not np.array_equal(a.x_hat, c.x_hat)  # the seed matters


@pytest.mark.parametrize("name", covered())
def test_converges_on_an_easy_case(name: str, run_case: Callable[..., Any]) -> None:
    model, ds = Toy(), toy_dataset(T=T)
    tr = run_case(name, ds)
    assert ds.X is not None
    scale = model.x_nominal
    start = np.linalg.norm((np.asarray(X0_GUESS) - X0_TRUE) / scale)
    end = np.linalg.norm((tr.x_hat[-50:] - ds.X[-50:]) / scale, axis=1).mean()
    factor = CASES[name].converge_to
    assert end < factor * start, f"{name}: scaled error {start:.3g} at start, {end:.3g} at the end"


@pytest.mark.parametrize("name", cases_for("nan"))
def test_nan_measurement_is_flagged_not_raised(name: str, run_case: Callable[..., Any]) -> None:
    ds = toy_dataset(T=T)
    ds.Z[100] = np.nan
    ds.Z[150, 1] = np.nan
    tr = run_case(name, ds)
    assert tr.status[100] & Status.MISSING_MEASUREMENT
    assert tr.status[150] & Status.MISSING_MEASUREMENT
    assert np.all(np.isfinite(tr.x_hat))


def _bad_cases() -> list[tuple[str, str, Any]]:
    return [(n, f, v) for n in covered() for f, v in CASES[n].bad]


@pytest.mark.parametrize(("name", "field_name", "value"), _bad_cases(),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_bad_config_raises_a_value_error_naming_the_field(name: str, field_name: str,
                                                           value: Any,
                                                           run_case: Callable[..., Any]) -> None:
    ds = toy_dataset(T=20)
    with pytest.raises(ValueError, match=field_name):
        run_case(name, ds, **{field_name: value})
