"""The compiled filters' driver and build flags (issue 17 #1): the opt-in native flags give
bit-for-bit the default build's results, the pooled buffers and cached Monte Carlo maps give
the same traces on repeated and concurrent calls as a fresh run."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estune import estimators
from estune.data.schema import Dataset
from estune.estimators import compiled, kalman
from estune.models import get_model

needs_cc = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler")
FIELDS = ("x_hat", "x_std", "innovations", "nis", "residuals", "status")
#: settings that converge (those of benchmarks/cases.py)
EV = {"P0": [0.01, 0.01, 0.01, 0.01, 0.01, 0.1], "Q": [1e-6, 1e-4, 1e-4, 1e-4, 1e-4, 1e-6],
      "R": [1e-4] * 5, "x0": [5.0, 16.7, 16.7, 16.8, 16.8, 1.0]}
BATTERY = {"P0": [1e-4, 0.01, 1e-4, 1e-4, 1e5], "Q": [1e-8, 1e-10, 1e-12, 1e-12, 1e-4],
           "R": [1e-6], "x0": [0.0, 0.5, 0.066, 0.054, 1800.0]}


def _record(model: object, x0: list[float], U: np.ndarray, std: float, seed: int) -> Dataset:
    T = U.shape[0]
    X = model.simulate(np.array(x0), U)  # type: ignore[attr-defined]
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T.reshape(T, model.nz)  # type: ignore[attr-defined]
    Z = Z + std * np.random.default_rng(seed).standard_normal(Z.shape)
    return Dataset(f"r{seed}", np.arange(T) * model.Ts, U, Z,  # type: ignore[attr-defined]
                   model.input_names(), model.output_names(),  # type: ignore[attr-defined]
                   X=X, state_names=model.state_names())  # type: ignore[attr-defined]


def _ev_record(T: int) -> tuple[Any, Dataset]:
    """The EV (one RK4 sub-step) under a rear-wheel torque sine, 1 % measurement noise."""
    model = get_model("ev_longitudinal", substeps=1)
    t = np.arange(T) * model.Ts
    rear = 4.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t)
    U = np.column_stack([0 * t, 0 * t, rear, rear])
    return model, _record(model, [5.0, 16.67, 16.67, 16.83, 16.83, 0.8], U, 0.01, 0)


def _same(a: estimators.Trace, b: estimators.Trace) -> None:
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    np.testing.assert_array_equal(a.extra["P_final"], b.extra["P_final"])


@needs_cc
@pytest.mark.parametrize("estimator", ["ekf", "ukf"])
def test_native_flags_give_the_default_builds_results_bit_for_bit(
        estimator: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    model, ds = _ev_record(1500)
    cfg = estimators.parse_config({"estimator": estimator, **EV})
    monkeypatch.delenv("ESTUNE_JIT_CFLAGS", raising=False)
    default = estimators.run(model, ds, cfg)
    monkeypatch.setenv("ESTUNE_JIT_CFLAGS", "native")
    assert compiled.cflags() == compiled.NATIVE_CFLAGS
    native = estimators.run(model, ds, cfg)
    assert (default.extra["backend"], native.extra["backend"]) == ("gcc", "gcc")
    assert native.extra["cache"] == "new"  # its own library, not the default one
    assert len(list((tmp_path / "casadi").glob("*.so"))) == 2
    _same(default, native)


@needs_cc
@pytest.mark.parametrize("estimator", ["ekf", "ukf"])
def test_fast_flags_move_results_by_rounding_only(
        estimator: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ESTUNE_JIT_CFLAGS=fast (-ffast-math's parts without finite-math-only) is not
    bit-for-bit: its estimates stay within 1e-10 of the default build's and within 1e-8 of
    filterpy's, with the same status flags, on an EV record with a missing measurement; and
    loading it leaves this process's floating point alone (no flush-to-zero)."""
    from estune.estimators import reference

    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path))
    model, ds = _ev_record(600)
    ds.Z[100, 2] = np.nan
    cfg = estimators.parse_config({"estimator": estimator, **EV})
    monkeypatch.delenv("ESTUNE_JIT_CFLAGS", raising=False)
    default = estimators.run(model, ds, cfg)
    monkeypatch.setenv("ESTUNE_JIT_CFLAGS", "fast")
    assert compiled.cflags() == compiled.FAST_CFLAGS
    fast = estimators.run(model, ds, cfg)
    assert fast.extra["cache"] == "new" and fast.extra["backend"] == "gcc"
    np.testing.assert_array_equal(fast.status, default.status)
    assert fast.status[100] & estimators.Status.MISSING_MEASUREMENT
    for f in ("x_hat", "x_std", "innovations"):
        assert reference.relative_difference(getattr(fast, f), getattr(default, f)) < 1e-10, f
    ref = (reference.filterpy_ekf if estimator == "ekf" else reference.filterpy_ukf)(
        model, ds.slice(0, 100), cfg)  # filterpy's runs skip only fully missing samples
    assert reference.relative_difference(fast.x_hat[:100], ref.x_hat) < 1e-8
    tiny = np.nextafter(np.float64(0.0), np.float64(1.0))
    assert tiny * np.float64(1.0) > 0.0, "the fast library set flush-to-zero in this process"


def test_repeated_concurrent_and_batched_runs_agree() -> None:
    model = get_model("battery")
    k = np.arange(kalman.CHUNK + 300)
    U = (1.5 * np.sin(2 * np.pi * k / 720))[:, None]
    dss = [_record(model, [0.0, 0.6, 0.055, 0.045, 1500.0], U, 1e-3, seed) for seed in range(3)]
    cfg = estimators.parse_config({"estimator": "ekf", **BATTERY})
    first = [estimators.run(model, d, cfg) for d in dss]
    again = estimators.run(model, dss[1], cfg)  # a pooled buffer of the same function
    _same(first[1], again)
    batch = estimators.run_batch(model, dss, cfg, [None] * 3)
    batch2 = estimators.run_batch(model, dss, cfg, [None] * 3)  # the cached map
    for a, b, c in zip(first, batch, batch2, strict=True):
        np.testing.assert_allclose(b.x_hat, a.x_hat, rtol=1e-12, atol=0)
        _same(b, c)
    out: dict[int, estimators.Trace] = {}

    def work(i: int) -> None:
        out[i] = estimators.run(model, dss[i % 3], cfg)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, tr in out.items():
        _same(first[i % 3], tr)


@needs_cc
@pytest.mark.parametrize("estimator", ["ekf", "ukf"])
def test_c_chunk_loop_gives_casadis_mapaccum_code_bit_for_bit(
        estimator: str, tmp_path: Path) -> None:
    """loop_c's C loop around the step against CasADi's own C of the same mapaccum, both built
    with the default flags, on a record with a missing measurement, outputs compared exactly
    (and with the VM, which evaluates the mapaccum, to rounding)."""
    import casadi as ca
    from estune.estimators import ekf, loop_c, ukf

    model = get_model("battery")
    step = (ekf.build_step(model, "joseph") if estimator == "ekf"
            else ukf.build_step(model, centre=True))
    fn = kalman.chunk_loop(step, f"estune_test_loop_{estimator}", model.nx)
    libs = []
    for label, write in (("ours", loop_c.write_chunk_loop), ("casadi", compiled._generate)):
        folder = tmp_path / label
        folder.mkdir()
        lib = tmp_path / f"{label}.so"
        compiled._gcc(compiled.compiler() or "gcc", write(fn, folder), lib, compiled.CFLAGS)
        libs.append(ca.external(fn.name(), str(lib)))
    T = kalman.CHUNK - 100  # with padding: ours stops there, the mapaccum holds x and P
    k = np.arange(T)
    U = (1.5 * np.sin(2 * np.pi * k / 720))[:, None]
    Z = 3.7 + 1e-3 * np.random.default_rng(1).standard_normal((T, 1))
    Z[17] = np.nan
    D = kalman.pack_data(U, Z, kalman.CHUNK)
    theta = [5.0, 0.2, 2.2, 0.08] if estimator == "ukf" else [0.0]
    args = [np.array(BATTERY["x0"]), np.diag(BATTERY["P0"]), D, np.diag(BATTERY["Q"]),
            np.array([[1e-6]]), model.x_lower, model.x_upper, 1e-12 * model.x_nominal ** 2,
            np.array(theta)]
    ours, theirs = ([np.asarray(o) for o in lib(*args)] for lib in libs)
    vm = [np.asarray(o) for o in fn(*args)]
    for a, b, c in zip(ours, theirs, vm, strict=True):
        a, b, c = (v[:, :T] for v in (a, b, c))  # the record's columns (and P_end)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(a, c, rtol=1e-12, atol=1e-300)
    assert np.isnan(ours[2][model.nx, 17])  # the missing channel's innovation
    # the hold keeps x and P: P_end is the covariance after the record's last sample
    np.testing.assert_array_equal(theirs[0][:, T:], np.tile(theirs[0][:, T - 1:T], (1, 100)))


def test_native_libraries_are_keyed_by_the_cpu(monkeypatch: pytest.MonkeyPatch) -> None:
    """A cache directory shared by machines with different CPUs never hands one a
    -march=native library built for another; the default build's names do not depend on it."""
    def names() -> list[Path]:
        return [compiled._library("key", "ekf_battery", "src", "gcc", flags)[1]
                for flags in (compiled.CFLAGS, compiled.NATIVE_CFLAGS, compiled.FAST_CFLAGS)]

    here = names()
    monkeypatch.setattr(compiled, "_cpu", lambda: "another cpu")
    there = names()
    assert here[0] == there[0]
    assert here[1] != there[1] and here[2] != there[2]
    assert len(set(here)) == 3
