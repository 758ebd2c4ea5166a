"""Compiled EKF and UKF: agreement with filterpy, per-sample failure flags, caching, Monte Carlo.

Agreement is measured per signal: max_k |ours − filterpy| / max_k |filterpy| for every state
column (``reference.relative_difference``), required below 1e-8.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np
import pytest
from _toy_model import KALMAN_SETTINGS, Toy, ToyFirstOutput, toy_dataset
from estune.data.schema import Dataset
from estune.estimators import Status, compiled, ekf, kalman, reference, ukf
from estune.models import get_model, model_names
from estune.models.base import Model, Var
from hypothesis import HealthCheck, assume, given
from hypothesis import settings as hypothesis_settings
from hypothesis import strategies as st

TOL = 1e-8
UKF_POINTS = [{"sigma_points": "julier"}, {"sigma_points": "julier", "kappa": 1.0},
              {"sigma_points": "merwe", "alpha": 0.5, "beta": 2.0, "kappa": 0.0}]


def _ekf(**kw: Any) -> ekf.Config:
    return ekf.Config(**{**KALMAN_SETTINGS, **kw})


def _ukf(**kw: Any) -> ukf.Config:
    return ukf.Config(**{**KALMAN_SETTINGS, **kw})


def _assert_agree(ours: Any, ref: Any, what: str) -> None:
    for field in ("x_hat", "x_std", "innovations"):
        d = reference.relative_difference(getattr(ours, field), getattr(ref, field))
        assert d < TOL, f"{what}: {field} differs from filterpy by {d:.3g} (relative)"
    d = reference.relative_difference(ours.nis[:, None], ref.nis[:, None])
    assert d < TOL, f"{what}: NIS differs from filterpy by {d:.3g}"


# ---- agreement with filterpy on the toy model ----------------------------------------------
@pytest.mark.parametrize("form", ["joseph", "symmetrised"])
def test_ekf_matches_filterpy_on_toy(form: str) -> None:
    model, ds = Toy(), toy_dataset(T=400)
    cfg = _ekf(covariance_update=form)
    _assert_agree(ekf.run(model, ds, cfg), reference.filterpy_ekf(model, ds, cfg), f"ekf {form}")


def test_joseph_and_simple_form_differ_but_stay_close() -> None:
    """The two forms are different computations (so the comparison above is not vacuous) that
    agree on a well-conditioned problem."""
    model, ds = Toy(), toy_dataset(T=400)
    a = ekf.run(model, ds, _ekf(covariance_update="joseph"))
    b = ekf.run(model, ds, _ekf(covariance_update="symmetrised"))
    assert not np.array_equal(a.x_hat, b.x_hat)
    assert reference.relative_difference(a.x_hat, b.x_hat) < 1e-5


@pytest.mark.parametrize("points", UKF_POINTS, ids=lambda p: "-".join(map(str, p.values())))
def test_ukf_matches_filterpy_on_toy(points: dict[str, Any]) -> None:
    model, ds = Toy(), toy_dataset(T=400)
    cfg = _ukf(**points)
    _assert_agree(ukf.run(model, ds, cfg), reference.filterpy_ukf(model, ds, cfg), str(points))


_scale = st.floats(min_value=-3.0, max_value=3.0)


@hypothesis_settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(q=_scale, r=_scale, p=_scale, name=st.sampled_from(["ekf", "ukf"]))
def test_agreement_holds_across_tunings(q: float, r: float, p: float, name: str) -> None:
    """Q, R and P0 scaled by 10^±3 (inputs of the compiled step: no recompilation), with P0
    at most 10^3 times R's scale: beyond that the reference itself loses the digits (at P0
    ≈ 56, R = 1e-6 filterpy's inv(S) is 1.9e-8 from a 40-digit EKF of the same algorithm,
    ours 6e-11), so 1e-8 would test filterpy, not us."""
    assume(p - r <= 3.0)
    model, ds = Toy(), toy_dataset(T=120)
    mod, ref = (ekf, reference.filterpy_ekf) if name == "ekf" else (ukf, reference.filterpy_ukf)
    cfg = mod.Config(P0=[0.1 * 10**p, 0.1 * 10**p, 10**p], Q=[1e-6 * 10**q] * 3,
                     R=[1e-4 * 10**r] * 2, x0=KALMAN_SETTINGS["x0"])
    _assert_agree(mod.run(model, ds, cfg), ref(model, ds, cfg), f"{name} q={q} r={r} p={p}")


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_correlated_full_covariances_match_filterpy(name: str) -> None:
    """Full P0, Q and R with off-diagonal terms: the step reads their upper triangles and is
    built for full (not diagonal) Q and R; diagonal ones get the diagonal variant."""
    model, ds = Toy(), toy_dataset(T=300)
    mod, ref = (ekf, reference.filterpy_ekf) if name == "ekf" else (ukf, reference.filterpy_ukf)
    P0 = np.diag([0.1, 0.1, 1.0]) + 0.02 * (np.ones((3, 3)) - np.eye(3))
    Q = np.diag([1e-6, 2e-6, 1e-6])
    Q[0, 1] = Q[1, 0] = 5e-7
    R = np.array([[1e-4, 3e-5], [3e-5, 2e-4]])
    cfg = mod.Config(P0=P0.tolist(), Q=Q.tolist(), R=R.tolist(), x0=KALMAN_SETTINGS["x0"])
    assert kalman.covariances(cfg, 3, 2)[3] == {"Q_diagonal": False, "R_diagonal": False}
    assert kalman.covariances(mod.Config(**KALMAN_SETTINGS), 3, 2)[3] == {
        "Q_diagonal": True, "R_diagonal": True}
    ours = mod.run(model, ds, cfg)
    _assert_agree(ours, ref(model, ds, cfg), f"{name} correlated")
    diag = mod.run(model, ds, mod.Config(**{**KALMAN_SETTINGS, "Q": np.diag(Q).tolist(),
                                            "R": np.diag(R).tolist(), "P0": P0.tolist()}))
    assert not np.array_equal(ours.x_hat, diag.x_hat)  # the off-diagonal terms are used


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_agreement_with_clipping_active(name: str) -> None:
    """x0 outside the bounds (k = 12 > 10): both sides clip; the flags show it happened."""
    model, ds = Toy(), toy_dataset(T=200)
    mod, ref = (ekf, reference.filterpy_ekf) if name == "ekf" else (ukf, reference.filterpy_ukf)
    cfg = mod.Config(**{**KALMAN_SETTINGS, "x0": [0.5, 0.0, 12.0]})
    ours = mod.run(model, ds, cfg)
    assert ours.status is not None and ours.status[0] & Status.CLIPPED
    assert np.all(ours.x_hat <= model.x_upper) and np.all(ours.x_hat >= model.x_lower)
    _assert_agree(ours, ref(model, ds, cfg), f"{name} clipped")


# ---- agreement on the battery and EV models -------------------------------------------------
def _battery_record(T: int, seed: int = 0) -> tuple[Model, Dataset, dict[str, Any]]:
    model = get_model("battery")
    i = _battery_current(T)
    X = model.simulate(np.array([0.0, 0.6, 0.055, 0.045, 1500.0]), i)
    Z = np.asarray(model.H.map(T)(X.T, i.T)).T + 1e-3 * np.random.default_rng(seed).standard_normal((T, 1))
    ds = Dataset("battery", np.arange(T) * model.Ts, i, Z, ["i"], ["U_t"], X=X,
                 state_names=model.state_names())
    settings = {"P0": [1e-4, 0.01, 1e-4, 1e-4, 1e5], "Q": [1e-8, 1e-10, 1e-12, 1e-12, 1e-4],
                "R": [1e-6], "x0": [0.0, 0.5, 0.066, 0.054, 1800.0]}
    return model, ds, settings


def _battery_current(T: int) -> np.ndarray:
    """A slow sine (SOC swings by about ±0.23) plus zero-mean random steps held for a minute."""
    k = np.arange(T)
    steps = np.repeat(np.random.default_rng(7).uniform(-0.5, 0.5, T // 6 + 1), 6)[:T]
    return (1.5 * np.sin(2 * np.pi * k / 720) + steps)[:, None]


def _ev_record(T: int, seed: int = 0) -> tuple[Model, Dataset, dict[str, Any]]:
    model = get_model("ev_longitudinal")
    t = np.arange(T) * model.Ts
    rear = 4.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t)
    U = np.column_stack([0 * t, 0 * t, rear, rear])
    w = 5.0 / model.p.r
    X = model.simulate(np.array([5.0, w, w, 1.01 * w, 1.01 * w, 0.8]), U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T
    Z = Z + 0.01 * np.random.default_rng(seed).standard_normal(Z.shape)
    ds = Dataset("ev", t, U, Z, model.input_names(), model.output_names(), X=X,
                 state_names=model.state_names())
    settings = {"P0": [0.01] * 5 + [0.1], "Q": [1e-6, 1e-4, 1e-4, 1e-4, 1e-4, 1e-6],
                "R": [1e-4] * 5, "x0": [5.0, w, w, 1.01 * w, 1.01 * w, 1.0]}
    return model, ds, settings


@pytest.mark.parametrize("name", ["ekf", "ukf"])
@pytest.mark.parametrize("record", [_battery_record, _ev_record], ids=["battery", "ev"])
def test_filters_match_filterpy_on_real_models(name: str, record: Any) -> None:
    model, ds, settings = record(300)
    mod, ref = (ekf, reference.filterpy_ekf) if name == "ekf" else (ukf, reference.filterpy_ukf)
    cfg = mod.Config(**settings)
    ours = mod.run(model, ds, cfg)
    assert ours.failed_samples == 0
    _assert_agree(ours, ref(model, ds, cfg), f"{name} on {model.name}")


def test_battery_ekf_converges_to_the_true_soc() -> None:
    model, ds, settings = _battery_record(2000)
    tr = ekf.run(model, ds, ekf.Config(**settings))
    assert ds.X is not None
    err = np.abs(tr.x_hat[:, 1] - ds.X[:, 1])
    assert abs(settings["x0"][1] - ds.X[0, 1]) > 0.05  # the prior is 0.1 off
    assert err[-200:].max() < 5e-3


# ---- the transition Jacobian -----------------------------------------------------------------
@pytest.mark.parametrize("name", ["toy", *model_names()])
def test_transition_jacobian_equals_ad_of_the_transition(name: str) -> None:
    """The RK4 variational Jacobian is the Jacobian of the model's F (checked against CasADi AD
    of the unrolled transition at random states around the nominal one); discrete models and
    models that override F use AD itself."""
    model = Toy(substeps=3) if name == "toy" else get_model(name)
    xs, us = model.symbols
    F_ad = ca.Function("F_ad", [xs, us], [model.F(xs, us), ca.jacobian(model.F(xs, us), xs)])
    F_ekf = ca.Function("F_ekf", [xs, us], list(ekf.transition_and_jacobian(model, xs, us)))
    assert ekf.uses_base_rk4(model) == model.continuous
    rng = np.random.default_rng(3)
    nominal = np.where(model.x_nominal > 0, model.x_nominal, 1.0)
    for _ in range(5):
        x = nominal * rng.uniform(0.5, 1.5, model.nx)
        u = rng.uniform(-1.0, 1.0, model.nu)
        (xa, Ja), (xb, Jb) = F_ad(x, u), F_ekf(x, u)
        np.testing.assert_allclose(np.asarray(xb), np.asarray(xa), rtol=1e-13, atol=1e-300)
        Ja, Jb = np.asarray(Ja), np.asarray(Jb)
        assert np.max(np.abs(Jb - Ja)) <= 1e-11 * max(1.0, np.max(np.abs(Ja))), name


def test_a_model_overriding_F_gets_ad_jacobians() -> None:
    class Euler(Toy):
        @property
        def F(self) -> ca.Function:  # type: ignore[override]
            x, u = self.symbols
            return ca.Function("F", [x, u], [x + self.Ts * self.rhs(x, u)])

    model = Euler()
    assert not ekf.uses_base_rk4(model)
    xs, us = model.symbols
    _, A = ekf.transition_and_jacobian(model, xs, us)
    A_fn = ca.Function("A", [xs, us], [A])
    expected = np.eye(3) + model.Ts * np.asarray(ca.Function(
        "J", [xs, us], [ca.jacobian(model.rhs(xs, us), xs)])([1.0, 0.5, 2.0], [0.1]))
    np.testing.assert_allclose(np.asarray(A_fn([1.0, 0.5, 2.0], [0.1])), expected, rtol=1e-14)


# ---- missing and failing samples ------------------------------------------------------------
@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_fully_missing_sample_is_a_pure_prediction(mod: Any) -> None:
    model, ds = Toy(), toy_dataset(T=100)
    ds.Z[40] = np.nan
    tr = mod.run(model, ds, mod.Config(**KALMAN_SETTINGS))
    assert tr.status[40] & Status.MISSING_MEASUREMENT
    assert np.isnan(tr.nis[40]) and np.all(np.isnan(tr.innovations[40]))
    assert np.all(np.isfinite(tr.x_hat))
    if mod is ekf:  # EKF prediction of the mean is F itself
        pred = np.asarray(model.F(tr.x_hat[39], ds.U[39])).ravel()
        np.testing.assert_allclose(tr.x_hat[40], pred, rtol=1e-12, atol=1e-14)
    assert np.all(tr.x_std[40] >= tr.x_std[39] * (1 - 1e-9))  # no update: uncertainty grows


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_missing_channel_uses_the_other_channels_only(mod: Any) -> None:
    """With y2 NaN throughout, the filter equals the same filter on a model without y2."""
    full = toy_dataset(T=300)
    ds = full.slice()
    ds.Z[:, 1] = np.nan
    one = ToyFirstOutput()
    ds_one = Dataset("toy1", full.t, full.U, full.Z[:, :1], ["u"], ["y1"])
    a = mod.run(Toy(), ds, mod.Config(**KALMAN_SETTINGS))
    b = mod.run(one, ds_one, mod.Config(**{**KALMAN_SETTINGS, "R": [1e-4]}))
    assert np.all(a.status & Status.MISSING_MEASUREMENT)
    assert reference.relative_difference(a.x_hat, b.x_hat) < 1e-10
    assert reference.relative_difference(a.innovations[:, :1], b.innovations) < 1e-10
    assert np.all(np.isnan(a.innovations[:, 1]))


class _Exploding(Toy):
    """The first state overflows to infinity once it exceeds 1 (models a diverging model)."""

    name = "exploding"
    states = (Var("a", lower=-math.inf, upper=math.inf), Var("b"), Var("k"))
    continuous = False

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        return ca.vertcat(ca.if_else(x[0] > 1, x[0] * 1e308 * 10, x[0] + 0.1), x[1], x[2])


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_nonfinite_prediction_is_flagged_and_the_run_goes_on(mod: Any) -> None:
    model = _Exploding(Ts=0.05)
    T = 60
    ds = Dataset("boom", np.arange(T) * 0.05, np.zeros((T, 1)), np.zeros((T, 2)) + 0.5, ["u"],
                 ["y1", "y2"])
    tr = mod.run(model, ds, mod.Config(P0=[1e-4] * 3, Q=[1e-6] * 3, R=[1.0, 1.0],
                                       x0=[0.0, 0.0, 1.0]))
    assert np.any(tr.status & Status.NONFINITE)
    assert np.all(np.isfinite(tr.x_hat)) and np.all(np.isfinite(tr.x_std))


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_singular_innovation_covariance_skips_the_update(mod: Any) -> None:
    """P0 so large that S overflows: the update is skipped (flagged), not raised."""
    model, ds = Toy(), toy_dataset(T=20)
    tr = mod.run(model, ds, mod.Config(**{**KALMAN_SETTINGS, "P0": [1e307, 1e307, 1e307]}))
    assert tr.status[0] & (Status.SINGULAR_S | Status.NONFINITE)
    assert np.all(np.isfinite(tr.x_hat))


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_a_covariance_that_is_not_pd_is_repaired(mod: Any) -> None:
    """Feed the compiled step an indefinite P directly: flagged NOT_PD, output P is PD."""
    model = Toy()
    step = (ekf.build_step(model, "joseph") if mod is ekf else ukf.build_step(model, False))
    theta = np.array(ukf.weights(_ukf(), model.nx)) if mod is ukf else np.zeros(1)
    P_bad = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    d = np.array([0.0, 0.0, 1.0, 0.5, 1.0])  # u_prev, u, z (2), predict
    x_n, P_n, y = step(np.array([0.5, 0.0, 2.0]), P_bad, d, 1e-6 * np.eye(3), 1e-4 * np.eye(2),
                       -np.inf * np.ones(3), np.inf * np.ones(3), 1e-12 * np.ones(3), theta)
    status = int(np.asarray(y)[-1, 0])
    assert status & Status.NOT_PD
    assert np.linalg.eigvalsh(np.asarray(P_n)).min() > 0
    assert np.all(np.isfinite(np.asarray(x_n)))


# ---- caching, VM fallback, Monte Carlo ------------------------------------------------------
def test_compiled_function_is_cached_in_memory_and_on_disk(tmp_path: Any,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    if compiled.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    model, ds = Toy(), toy_dataset(T=50)
    cfg = _ekf()
    compiled.clear_memory_cache()
    first = ekf.run(model, ds, cfg)
    assert first.extra["backend"] == "gcc" and first.extra["cache"] == "new"
    assert list((tmp_path / "casadi").glob("*.so"))
    again = ekf.run(model, ds, _ekf(Q=[1e-5, 1e-5, 1e-5]))  # new Q: no recompilation
    assert again.extra["cache"] == "memory"
    compiled.clear_memory_cache()
    loaded = ekf.run(model, ds, cfg)
    assert loaded.extra["cache"] == "disk"
    np.testing.assert_array_equal(first.x_hat, loaded.x_hat)


def test_background_compilation_answers_with_the_vm_first(tmp_path: Any,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    if compiled.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("ESTUNE_JIT_BACKGROUND", "1")
    model, ds = Toy(), toy_dataset(T=200)
    compiled.clear_memory_cache()
    first = ukf.run(model, ds, _ukf())
    assert (first.extra["backend"], first.extra["cache"]) == ("vm", "compiling")
    compiled.wait_for_background(timeout=300)
    second = ukf.run(model, ds, _ukf())
    assert (second.extra["backend"], second.extra["cache"]) == ("gcc", "memory")
    assert reference.relative_difference(first.x_hat, second.x_hat) < 1e-12


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_vm_and_compiled_give_the_same_estimates(mod: Any) -> None:
    model, ds = Toy(), toy_dataset(T=300)
    a = mod.run(model, ds, mod.Config(**KALMAN_SETTINGS, jit=False))
    b = mod.run(model, ds, mod.Config(**KALMAN_SETTINGS))
    assert a.extra["backend"] == "vm"
    assert reference.relative_difference(a.x_hat, b.x_hat) < 1e-12


@pytest.mark.parametrize("jit", [True, False], ids=["compiled", "vm"])
@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_final_covariance_is_after_the_last_sample(mod: Any, jit: bool) -> None:
    """The chunk's padding (300 samples in a 1024-sample chunk) does not move P_final: the
    compiled loop stops at the first padding sample, the VM's mapaccum holds x and P."""
    model, ds = Toy(), toy_dataset(T=300)
    cfg = mod.Config(**KALMAN_SETTINGS, jit=jit)
    ours = mod.run(model, ds, cfg)
    assert ours.extra["backend"] == ("gcc" if jit else "vm")
    ref = (reference.filterpy_ekf if mod is ekf else reference.filterpy_ukf)(model, ds, cfg)
    P, P_ref = ours.extra["P_final"], ref.extra["P_final"]
    assert np.max(np.abs(P - P_ref)) < TOL * np.max(np.abs(P_ref))


def test_records_longer_than_one_chunk_are_continuous() -> None:
    """A record spanning several compiled chunks equals the filterpy run sample for sample."""
    model = Toy()
    ds = toy_dataset(T=kalman.CHUNK * 2 + 17)
    cfg = _ekf()
    _assert_agree(ekf.run(model, ds, cfg), reference.filterpy_ekf(model, ds, cfg), "chunks")


@pytest.mark.parametrize("mod", [ekf, ukf], ids=["ekf", "ukf"])
def test_monte_carlo_batch_equals_single_runs(mod: Any) -> None:
    model = Toy()
    datasets = [toy_dataset(T=150, seed=s) for s in range(4)]
    x0s: list[np.ndarray | None] = [np.array([0.5, 0.0, 1.0 + 0.1 * s]) for s in range(4)]
    cfg = mod.Config(**KALMAN_SETTINGS)
    batch = mod.run_batch(model, datasets, cfg, x0s)
    for ds, x0, tr in zip(datasets, x0s, batch, strict=True):
        single = mod.run(model, ds, cfg, x0=x0)
        np.testing.assert_allclose(tr.x_hat, single.x_hat, rtol=1e-13, atol=0)
        np.testing.assert_array_equal(tr.status, single.status)
    assert batch[0].extra["batch"] == 4


def test_batch_of_unequal_lengths_runs_one_by_one() -> None:
    model = Toy()
    datasets = [toy_dataset(T=100), toy_dataset(T=130, seed=1)]
    out = ekf.run_batch(model, datasets, _ekf(), [None, None])
    assert [t.T for t in out] == [100, 130]


# ---- configuration and data errors ----------------------------------------------------------
def test_ukf_rejects_the_joseph_form() -> None:
    with pytest.raises(ValueError, match="covariance_update"):
        ukf.Config(**KALMAN_SETTINGS, covariance_update="joseph")


def test_ukf_rejects_a_non_positive_sigma_point_scale() -> None:
    model, ds = Toy(), toy_dataset(T=20)
    with pytest.raises(ValueError, match="kappa"):
        ukf.run(model, ds, _ukf(kappa=-3.0))


def test_dataset_with_another_sample_time_is_rejected() -> None:
    ds = toy_dataset(T=20)
    with pytest.raises(ValueError, match="dataset.t"):
        ekf.run(Toy(Ts=0.1), ds, _ekf())


def test_dataset_missing_a_model_output_is_rejected() -> None:
    ds = toy_dataset(T=20)
    bad = Dataset("bad", ds.t, ds.U, ds.Z, ["u"], ["y1", "other"])
    with pytest.raises(ValueError, match="output_names"):
        ekf.run(Toy(), bad, _ekf())


def test_columns_are_taken_by_name() -> None:
    ds = toy_dataset(T=100)
    swapped = Dataset("swapped", ds.t, ds.U, ds.Z[:, ::-1], ["u"], ["y2", "y1"])
    a = ekf.run(Toy(), ds, _ekf())
    b = ekf.run(Toy(), swapped, _ekf())
    np.testing.assert_array_equal(a.x_hat, b.x_hat)
