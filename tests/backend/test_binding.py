"""Channel binding (estune/data/binding.py): dataset columns meet the model's order by name.

The central check: a dataset whose inputs, outputs and truth are stored in another order (the
names permuted with them, plus channels the model does not use) gives bit-identical estimates
for every estimator, and the same job metrics.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from _toy_model import X0_GUESS, X0_TRUE, Toy
from estune.data.binding import (
    MissingTruthError,
    bind,
    in_model_order,
    normalise_unit,
    select,
    truth_series,
)
from estune.data.schema import Dataset
from estune.estimators import parse_config, run
from estune.models.base import Var

T = 240


class TwoInputToy(Toy):
    """The toy oscillator with a second input ``w`` in the dynamics and in ``y2``, so both an
    input and an output permutation change what a positional reader would see."""

    name = "toy_two_inputs"
    inputs = (Var("u", "1/s^2"), Var("w", "N"))
    outputs = (Var("y1", "rad"), Var("y2", "-"))

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1], -x[2] * ca.sin(x[0]) - self.p.c * x[1] + u[0] + 0.5 * u[1], 0)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[0] + 0.1 * x[1] ** 2, ca.sin(x[0]) + 0.1 * u[0] - 0.2 * u[1])


def _dataset(model: Any = None, T: int = T, seed: int = 0) -> Dataset:
    """Model-ordered record, with units as a loader writes them (``1`` for y2's ``-``)."""
    model = model or TwoInputToy()
    k = np.arange(T)
    U = np.column_stack([np.sin(k * 0.01), 0.5 * np.cos(k * 0.037)])
    X = model.simulate(X0_TRUE, U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T
    Z = Z + 0.01 * np.random.default_rng(seed).standard_normal(Z.shape)
    return Dataset(f"two-s{seed}", k * model.Ts, U, Z, model.input_names(), model.output_names(),
                   X=X, state_names=model.state_names(),
                   units={"u": "1/s^2", "w": "N", "y1": "rad", "y2": "1", "a": "rad"})


def _permuted(ds: Dataset, seed: int = 1) -> Dataset:
    """The same record stored in another column order (names permuted with the columns), with
    an unused input and an unused output put first so no model channel keeps its position."""
    rng = np.random.default_rng(seed)

    def shuffle(A: np.ndarray, names: list[str], extra: str) -> tuple[np.ndarray, list[str]]:
        p = rng.permutation(len(names))
        while len(names) > 1 and np.array_equal(p, np.arange(len(names))):
            p = rng.permutation(len(names))
        junk = rng.standard_normal((A.shape[0], 1))
        return np.hstack([junk, A[:, p]]), [extra] + [names[i] for i in p]

    U, un = shuffle(ds.U, ds.input_names, "spare_in")
    Z, zn = shuffle(ds.Z, ds.output_names, "spare_out")
    assert ds.X is not None
    p = [2, 0, 1]
    X, xn = ds.X[:, p], [ds.state_names[i] for i in p]
    return Dataset(ds.name + "-perm", ds.t, U, Z, un, zn, X=X, state_names=xn,
                   units=dict(ds.units))


# ---- bind --------------------------------------------------------------------------------------
def test_bind_selects_by_name_and_is_a_no_op_in_model_order() -> None:
    model, ds = TwoInputToy(), _dataset()
    b = bind(model, ds)
    assert b.U is ds.U and b.Z is ds.Z and b.X is ds.X  # no copy on the filters' hot path
    assert b.truth_states == ("a", "b", "k")
    pb = bind(model, _permuted(ds))
    for got, want in ((pb.U, ds.U), (pb.Z, ds.Z), (pb.X, ds.X)):
        assert np.array_equal(got, want)


def test_missing_channel_names_field_and_channel() -> None:
    model, ds = TwoInputToy(), _dataset()
    d2 = Dataset("no-y2", ds.t, ds.U, ds.Z[:, :1], ds.input_names, ["y1"])
    with pytest.raises(ValueError, match=r"^dataset\.output_names: model 'toy_two_inputs' "
                                         r"needs output 'y2', dataset 'no-y2' has \['y1'\]"):
        bind(model, d2)
    d3 = Dataset("no-w", ds.t, ds.U[:, :1], ds.Z, ["u"], ds.output_names)
    with pytest.raises(ValueError, match=r"^dataset\.input_names: .*needs input 'w'"):
        bind(model, d3)
    with pytest.raises(ValueError, match=r"needs outputs 'y3', 'y4'"):
        select(model, ds, "outputs", ["y1", "y3", "y4"])


def test_unit_mismatch_names_the_channel_and_both_units() -> None:
    model, ds = TwoInputToy(), _dataset()
    bad = Dataset(ds.name, ds.t, ds.U, ds.Z, ds.input_names, ds.output_names,
                  units={**ds.units, "w": "kN"})
    with pytest.raises(ValueError, match=r"^dataset\.units: input 'w' is in 'kN' .*declares 'N'"):
        bind(model, bad)
    # truth is checked too
    bad_x = Dataset(ds.name, ds.t, ds.U, ds.Z, ds.input_names, ds.output_names, X=ds.X,
                    state_names=ds.state_names, units={**ds.units, "a": "deg"})
    with pytest.raises(ValueError, match=r"state 'a' is in 'deg'.*declares 'rad'"):
        bind(model, bad_x)


def test_unit_normalisation_is_minimal() -> None:
    assert normalise_unit("  N   m ") == "N m"
    assert normalise_unit("-") == normalise_unit("1") == "1"  # dimensionless spellings
    assert normalise_unit(None) == normalise_unit("") == ""  # undeclared: never a mismatch
    assert normalise_unit("N m") != normalise_unit("Nm")
    model, ds = TwoInputToy(), _dataset()
    spaced = Dataset(ds.name, ds.t, ds.U, ds.Z, ds.input_names, ds.output_names,
                     units={"u": " 1/s^2", "w": "", "y2": "-"})
    bind(model, spaced)  # no error: whitespace, undeclared, "-" == model's "-"


def test_every_bundled_dataset_binds_to_its_model() -> None:
    """The manifest's datasets and their generating models agree on names and units."""
    from estune.data.registry import list_datasets, load_dataset
    from estune.models import get_model, model_names

    checked = 0
    for entry in list_datasets():
        name = entry if isinstance(entry, str) else entry["name"]
        ds = load_dataset(name)
        model_name = ds.provenance.get("model")
        if model_name not in model_names():
            continue  # e.g. the tyre sweep: not a state-space model's record
        b = bind(get_model(model_name), ds)
        assert b.X is not None and b.truth_states, name
        checked += 1
    assert checked >= 4


def test_partial_truth_is_nan_columns_and_truth_series_says_why() -> None:
    model, ds = TwoInputToy(), _dataset()
    assert ds.X is not None
    only_a = Dataset("only-a", ds.t, ds.U, ds.Z, ds.input_names, ds.output_names,
                     X=ds.X[:, :1], state_names=["a"])
    b = bind(model, only_a)
    assert b.truth_states == ("a",)
    assert b.X is not None and np.all(np.isnan(b.X[:, 1:])) and np.array_equal(b.X[:, 0],
                                                                              ds.X[:, 0])
    assert np.array_equal(truth_series(model, only_a, "a"), ds.X[:, 0])
    with pytest.raises(MissingTruthError, match=r"no truth for state 'k' in dataset 'only-a'"):
        truth_series(model, only_a, "k")
    with pytest.raises(MissingTruthError, match=r"'y1'.*needs states \['b', 'k'\]"):
        truth_series(model, only_a, "y1")  # y1 depends on b
    with pytest.raises(KeyError, match="nosuch"):
        truth_series(model, ds, "nosuch")
    # an output's truth is noise-free from the true states, whatever the column order
    y2 = truth_series(model, ds, "y2")
    assert np.array_equal(y2, truth_series(model, _permuted(ds), "y2"))
    assert np.allclose(y2, np.sin(ds.X[:, 0]) + 0.1 * ds.U[:, 0] - 0.2 * ds.U[:, 1])


def test_in_model_order_puts_model_channels_first() -> None:
    model, ds = TwoInputToy(), _dataset()
    assert in_model_order(model, ds) is ds
    v = in_model_order(model, _permuted(ds))
    assert v.input_names == ["u", "w", "spare_in"] and v.output_names == ["y1", "y2",
                                                                          "spare_out"]
    assert np.array_equal(v.U[:, :2], ds.U) and np.array_equal(v.Z[:, :2], ds.Z)


def test_initial_state_takes_truth_by_name() -> None:
    from estune.estimators.base import initial_state

    model, ds = TwoInputToy(), _dataset()
    cfg = parse_config({"estimator": "ekf", "P0": [1, 1, 1], "Q": [0, 0, 0], "R": [1, 1]})
    assert np.array_equal(initial_state(model, _permuted(ds), cfg), X0_TRUE)
    assert ds.X is not None
    partial = Dataset("p", ds.t, ds.U, ds.Z, ds.input_names, ds.output_names, X=ds.X[:, :1],
                      state_names=["a"])
    with pytest.raises(ValueError, match=r"^x0: .*no truth for states \['b', 'k'\]"):
        initial_state(model, partial, cfg)


# ---- every estimator: permuted columns, bit-identical estimates -------------------------------
_KALMAN = {"P0": [0.1, 0.1, 1.0], "Q": [1e-6, 1e-6, 1e-6], "R": [1e-4, 1e-4],
           "x0": X0_GUESS, "jit": False}
_MHE = {"estimator": "mhe", "N": 6, "P": [10.0, 10.0, 1.0], "Q": [1e4, 1e4], "arrival": "ekf",
        "arrival_Q": [1e-6, 1e-6, 1e-6], "arrival_R": [1e-4, 1e-4], "x0": X0_GUESS}
CONFIGS: dict[str, tuple[dict[str, Any], int]] = {
    # (config, samples): the per-sample NLP solvers get a shorter record
    "ekf": ({"estimator": "ekf", **_KALMAN}, T),
    "ukf": ({"estimator": "ukf", **_KALMAN}, T),
    "mhe-gn": ({**_MHE, "solver": "gn", "jit": False}, T),
    "mhe-ipopt": ({**_MHE, "solver": "ipopt"}, 80),
    "mhe-sqp-qrqp": ({**_MHE, "solver": "sqp", "qpsol": "qrqp"}, 80),
    "mhe-sqp-hpipm": ({**_MHE, "solver": "sqp", "qpsol": "hpipm"}, 80),
    "mhe-fatrop": ({**_MHE, "solver": "fatrop"}, 80),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_permuted_columns_give_bit_identical_estimates(name: str) -> None:
    config, samples = CONFIGS[name]
    model, ds = TwoInputToy(), _dataset(T=samples)
    cfg = parse_config(config)
    a = run(model, ds, cfg)
    b = run(model, _permuted(ds), cfg)
    assert np.all(np.isfinite(a.x_hat))
    assert np.array_equal(a.x_hat, b.x_hat)
    for attr in ("x_std", "innovations", "residuals", "status"):
        va, vb = getattr(a, attr), getattr(b, attr)
        assert (va is None) == (vb is None), attr
        if va is not None:
            assert np.array_equal(va, vb, equal_nan=True), attr


def test_mhe_without_binding_would_read_the_wrong_columns() -> None:
    """The old bug: the MHE read ``dataset.U``/``Z`` by position. Fed the permuted columns as
    stored, its estimate differs from the right one; through the dataset (bound) it does not."""
    from estune.estimators import mhe
    from estune.estimators.mhe_gn import run_gn

    model, ds = TwoInputToy(), _dataset()
    cfg = mhe.Config.model_validate({**CONFIGS["mhe-gn"][0]})
    right = mhe.run(model, ds, cfg).x_hat
    perm = _permuted(ds)
    positional = run_gn(model, perm.U[:, :model.nu], perm.Z[:, :model.nz], cfg,
                        mhe.Weights.resolve(model, cfg), np.asarray(X0_GUESS))
    assert not np.allclose(positional.x_hat, right, atol=1e-3)
    assert np.array_equal(mhe.run(model, perm, cfg).x_hat, right)


def test_nnmhe_permuted_columns_give_bit_identical_estimates(tmp_path: Path) -> None:
    from estune.estimators import ekf, nnmhe

    model, ds = TwoInputToy(), _dataset()
    b = bind(model, ds)
    teacher = ekf.run(model, ds, ekf.Config(**_KALMAN)).x_hat
    tcfg = nnmhe.TrainConfig(N=4, hidden=8, max_epochs=40, patience=40, train_fraction=0.7)
    net, _ = nnmhe.train(model, b.U, b.Z, teacher, np.asarray(X0_GUESS), tcfg)
    net.save(tmp_path / "net")
    cfg = parse_config({"estimator": "nnmhe", "model_dir": str(tmp_path / "net"),
                        "x0": X0_GUESS})
    a, p = run(model, ds, cfg), run(model, _permuted(ds), cfg)
    assert np.all(np.isfinite(a.x_hat)) and np.array_equal(a.x_hat, p.x_hat)
    assert np.array_equal(a.residuals, p.residuals)


def _permute_outputs_only(ds: Dataset) -> Dataset:
    rng = np.random.default_rng(5)
    p = rng.permutation(len(ds.output_names))
    assert ds.X is not None
    q = rng.permutation(len(ds.state_names))
    return Dataset(ds.name + "-perm", ds.t, ds.U, ds.Z[:, p], ds.input_names,
                   [ds.output_names[i] for i in p], X=ds.X[:, q],
                   state_names=[ds.state_names[i] for i in q], units=dict(ds.units),
                   provenance=dict(ds.provenance), meta=dict(ds.meta))


@pytest.mark.parametrize("estimator", ["ls", "rls"])
def test_least_squares_permuted_outputs_give_bit_identical_parameters(estimator: str) -> None:
    """The landing-gear regressor (9 outputs) with the force-step exclusion, which also
    selects its signals by name."""
    from estune.data.simulate_landing_gear import drop_test
    from estune.models.landing_gear import LandingGear

    ds = drop_test(seed=0, noise=0.001)
    model = LandingGear(ds.meta["model_params"]["landing_gear"], Ts=ds.dt)
    cfg = parse_config({"estimator": estimator, "regressor": {
        "acceleration": "accelerometer", "exclude_force_steps_s": 0.01}})
    a, b = run(model, ds, cfg), run(model, _permute_outputs_only(ds), cfg)
    assert np.all(np.isfinite(a.x_hat[-1]))
    assert np.array_equal(a.x_hat, b.x_hat, equal_nan=True)
    assert a.extra["error_pct"] == b.extra["error_pct"]


def test_ev_model_permuted_columns_give_bit_identical_ekf() -> None:
    """A built-in model with 4 inputs and 5 outputs on its bundled record."""
    from estune.data.registry import load_dataset
    from estune.models import get_model

    ds = load_dataset("ev-friction-sim").slice(0, 300)
    fitted = (ds.meta.get("model_params") or {}).get("ev_longitudinal", {})
    model = get_model("ev_longitudinal", fitted, Ts=ds.dt)
    cfg = parse_config({"estimator": "ekf", "P0": [1e-2] * 6, "Q": [1e-8] * 6,
                        "R": [1e-4] * 5, "jit": False})
    a = run(model, ds, cfg)
    b = run(model, _permuted_ev(ds), cfg)
    assert np.all(np.isfinite(a.x_hat)) and np.array_equal(a.x_hat, b.x_hat)


def _permuted_ev(ds: Dataset) -> Dataset:
    assert ds.X is not None
    pu, pz, px = [3, 0, 2, 1], [4, 2, 0, 3, 1], [5, 0, 4, 1, 3, 2]
    return Dataset(ds.name + "-perm", ds.t, ds.U[:, pu], ds.Z[:, pz],
                   [ds.input_names[i] for i in pu], [ds.output_names[i] for i in pz],
                   X=ds.X[:, px], state_names=[ds.state_names[i] for i in px],
                   units=dict(ds.units))


# ---- the runner: same metrics, and asked-for variables without truth are reported -------------
@pytest.fixture
def two_input_model() -> Any:
    from estune.models import register_model, unregister_model

    register_model(TwoInputToy, source="plugin", replace=True)
    yield TwoInputToy
    unregister_model(TwoInputToy.name)


def _job(dataset: str, variables: list[str]) -> dict[str, Any]:
    return {"job": "binding", "title": "binding check", "model": {"name": "toy_two_inputs"},
            "dataset": {"name": dataset}, "x0": {"fixed": X0_GUESS},
            "estimators": [{"estimator": "ekf", "label": "EKF",
                            "config": {k: v for k, v in _KALMAN.items() if k != "x0"}},
                           {"estimator": "mhe", "label": "MHE",
                            "config": {k: v for k, v in CONFIGS["mhe-gn"][0].items()
                                       if k not in ("x0", "estimator")}}],
            "metrics": {"variables": variables, "armse_last": 50}}


def test_job_on_a_permuted_dataset_gives_the_same_metrics(two_input_model: Any,
                                                           tmp_path: Path) -> None:
    from estune.data.registry import save_dataset
    from estune.experiments import runner

    ds = _dataset()
    save_dataset(Dataset("two-plain", ds.t, ds.U, ds.Z, ds.input_names, ds.output_names,
                         X=ds.X, state_names=ds.state_names, units=ds.units))
    save_dataset(Dataset("two-perm", *_fields(_permuted(ds))))
    variables = ["a", "k", "y2"]
    plain = runner.run_job(_job("two-plain", variables))
    perm = runner.run_job(_job("two-perm", variables))
    assert [r.status for r in plain] == ["ok", "ok"]
    for a, b in zip(plain, perm, strict=True):
        assert a.metrics["rmse"].keys() == set(variables)
        for key in ("rmse", "armse", "r2"):
            assert a.metrics[key] == b.metrics[key], key
        assert a.metrics["residual_rmse"] == b.metrics["residual_rmse"]


def _fields(ds: Dataset) -> tuple[Any, ...]:
    return (ds.t, ds.U, ds.Z, ds.input_names, ds.output_names, ds.X, ds.state_names, ds.units)


def test_variable_without_truth_is_reported_not_dropped(two_input_model: Any,
                                                        tmp_path: Path) -> None:
    from estune.data.registry import save_dataset
    from estune.experiments import runner

    ds = _dataset()
    assert ds.X is not None
    save_dataset(Dataset("two-only-a", ds.t, ds.U, ds.Z, ds.input_names, ds.output_names,
                         X=ds.X[:, :1], state_names=["a"]))
    results = runner.run_job(_job("two-only-a", ["a", "k"]), tmp_path)
    for r in results:
        assert r.status == "ok" and set(r.metrics["rmse"]) == {"a"}
        assert r.metrics_missing == {"k": "no truth for state 'k' in dataset 'two-only-a'"}
    doc = json.loads((tmp_path / "results.json").read_text())
    for rec in doc["runs"]:
        assert rec["metrics_missing"] == {"k": "no truth for state 'k' in dataset "
                                               "'two-only-a'"}
    report = (tmp_path / "report.md").read_text()
    assert "## Variables without truth" in report
    assert "`k`: no truth for state 'k' in dataset 'two-only-a'" in report


def test_quick_run_scores_and_labels_a_permuted_dataset_like_the_plain_one() -> None:
    """The quick run's metrics and plotted channels (residual j is output j's) do not depend
    on the stored column order."""
    from estune.api.quickrun import downsampled, score

    model, ds = TwoInputToy(), _dataset()
    perm = _permuted(ds)
    cfg = parse_config(CONFIGS["ekf"][0])
    tr_plain, tr_perm = run(model, ds, cfg), run(model, perm, cfg)
    timings = ("time_per_sample_s", "setup_s")
    a, b = (({k: v for k, v in score(model, d, tr, 50).items() if k not in timings})
            for d, tr in ((ds, tr_plain), (perm, tr_perm)))
    assert a == b and set(a["residual_rmse"]) == {"y1", "y2"} and set(a["rmse"]) == {"a", "b",
                                                                                       "k"}

    def channels(d: Dataset, tr: Any) -> dict[str, list[Any]]:
        out = downsampled(in_model_order(model, d), tr, 10_000, "minmax", None)
        return {c["name"]: c["y"] for c in out["channels"]}

    plain, permuted = channels(ds, tr_plain), channels(perm, tr_perm)
    for name in ("residual:y1", "residual:y2", "innovation:y2", "measurement:y1",
                 "truth:k", "estimate:k"):
        assert plain[name] == permuted[name], name
