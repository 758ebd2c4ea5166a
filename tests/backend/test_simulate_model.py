"""The generic simulator (data/simulate_model.py): profiles, parameter trajectories, noise,
seeds, validation, any model (built-in, a Model subclass, a declared model) and job files."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from estune.data.registry import save_dataset
from estune.data.schema import Dataset
from estune.data.simulate import SIMULATORS, expected_samples, simulate
from estune.data.simulate_model import MAX_SAMPLES, parameter_states, simulate_model
from estune.models.base import Model, ModelParams, Var


class SpringParams(ModelParams):
    m: float = 1.0
    c: float = 0.5


class Spring(Model):
    """Mass-spring-damper with the stiffness as an augmented state (as the issue's example)."""

    name = "spring_test"
    title = "mass-spring test model"
    states = (Var("x", "m", nominal=0.0), Var("v", "m/s", nominal=0.0),
              Var("k", "N/m", 0.0, 1e4, 100.0))
    inputs = (Var("F", "N"),)
    outputs = (Var("x_meas", "m"),)
    Params = SpringParams
    default_Ts = 0.01

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1], (u[0] - self.p.c * x[1] - x[2] * x[0]) / self.p.m, 0)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0]


def _u(ds: Dataset, name: str) -> np.ndarray:
    return ds.U[:, ds.input_names.index(name)]


def _x(ds: Dataset, name: str) -> np.ndarray:
    assert ds.X is not None
    return ds.X[:, ds.state_names.index(name)]


def test_registered_and_expected_samples() -> None:
    assert SIMULATORS["model"].endswith(":simulate_model")
    # Ts defaults to the model's (battery 10 s, quarter car 0.01 s), duration to 1000 samples
    assert expected_samples("model", {"model": "battery", "duration": 3600}) == 361
    assert expected_samples("model", {"model": "quarter_car", "Ts": 0.02, "duration": 1}) == 51
    assert expected_samples("model", {"model": "quarter_car"}) == 1000
    assert expected_samples("model", {"model": "no_such_model"}) is None


def test_constant_steps_and_ramp_shape_the_inputs() -> None:
    ds = simulate_model(model=Spring, duration=4.0, inputs={"F": {
        "kind": "steps", "times": [1.0, 2.5], "values": [3.0, -1.0], "initial": 0.5}})
    t, F = ds.t, _u(ds, "F")
    k1, k2 = 100, 250  # 1 s and 2.5 s at Ts = 0.01 s
    assert np.all(F[:k1] == 0.5) and np.all(F[k1:k2] == 3.0) and np.all(F[k2:] == -1.0)
    assert t[k1] == pytest.approx(1.0) and t[k2] == pytest.approx(2.5)

    ds = simulate_model(model=Spring, duration=4.0,
                        inputs={"F": {"kind": "ramp", "t0": 1.0, "t1": 3.0, "start": 2.0,
                                      "end": 6.0}})
    F = _u(ds, "F")
    expect = np.where(ds.t < 1.0, 2.0, np.where(ds.t > 3.0, 6.0, 2.0 + 2.0 * (ds.t - 1.0)))
    np.testing.assert_allclose(F, expect, atol=1e-12)

    ds = simulate_model(model=Spring, duration=1.0, inputs={"F": 2.5})  # bare number
    assert np.all(_u(ds, "F") == 2.5)
    ds = simulate_model(model=Spring, duration=1.0)  # no profile: 0
    assert np.all(_u(ds, "F") == 0.0)


def test_random_walk_holds_steps_and_clips() -> None:
    spec = {"kind": "random_walk", "std": 0.2, "hold": 0.5, "start": 1.0}
    ds = simulate_model(model=Spring, duration=500.0, inputs={"F": spec})
    F = _u(ds, "F")
    hold = 50  # 0.5 s at 0.01 s
    blocks = F[: (F.size // hold) * hold].reshape(-1, hold)
    assert np.all(blocks == blocks[:, :1])  # constant within each hold
    assert blocks[0, 0] == 1.0
    inc = np.diff(blocks[:, 0])
    assert np.std(inc) == pytest.approx(0.2, rel=0.05)  # ~1000 increments
    assert abs(np.mean(inc)) < 0.03

    clipped = simulate_model(model=Spring, duration=500.0, inputs={
        "F": {**spec, "lower": 0.5, "upper": 1.5}})
    Fc = _u(clipped, "F")
    assert Fc.min() >= 0.5 and Fc.max() <= 1.5
    assert np.sum(Fc == 0.5) > 0 and np.sum(Fc == 1.5) > 0  # it reaches both bounds

    # inputs come from input_seed, not from the noise seed
    again = simulate_model(seed=7, model=Spring, duration=500.0, inputs={"F": spec})
    other = simulate_model(model=Spring, duration=500.0, inputs={"F": spec}, input_seed=3)
    np.testing.assert_array_equal(_u(again, "F"), F)
    assert not np.array_equal(_u(other, "F"), F)


def test_chirp_sweeps_its_frequency_linearly() -> None:
    f0, f1, D = 0.2, 5.0, 20.0
    ds = simulate_model(model=Spring, Ts=0.001, duration=D, inputs={
        "F": {"kind": "chirp", "amplitude": 2.0, "f0": f0, "f1": f1, "offset": 1.0}})
    t, y = ds.t, _u(ds, "F") - 1.0
    assert np.max(np.abs(y)) == pytest.approx(2.0, rel=1e-3)
    # zero crossings: half a period apart at the instantaneous frequency f0 + (f1 - f0) t / D
    s = np.signbit(y)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    mid, half = 0.5 * (tc[1:] + tc[:-1]), np.diff(tc)
    keep = mid > 1.0
    f_inst = 1.0 / (2.0 * half[keep])
    np.testing.assert_allclose(f_inst, f0 + (f1 - f0) * mid[keep] / D, rtol=0.02)


def test_dataset_profile_resamples_a_registered_input() -> None:
    t = np.arange(0.0, 10.0 + 1e-9, 0.5) + 100.0  # its own start time and step
    src = Dataset(name="drive-src", t=t, U=np.column_stack([np.sin(t), np.cos(t)]),
                  Z=np.zeros((t.size, 1)), input_names=["a", "force"], output_names=["z"])
    save_dataset(src)
    ds = simulate_model(model=Spring, duration=8.0, inputs={
        "F": {"kind": "dataset", "name": "drive-src", "channel": "force"}})
    np.testing.assert_allclose(_u(ds, "F"), np.interp(ds.t, t - t[0], np.cos(t)), atol=1e-12)
    with pytest.raises(ValueError, match=r"^options\.inputs\.F\.channel: .*'nope'"):
        simulate_model(model=Spring, duration=8.0, inputs={
            "F": {"kind": "dataset", "name": "drive-src", "channel": "nope"}})
    with pytest.raises(ValueError, match=r"^options\.inputs\.F\.name: .*shorter"):
        simulate_model(model=Spring, duration=20.0, inputs={
            "F": {"kind": "dataset", "name": "drive-src", "channel": "force"}})
    with pytest.raises(ValueError, match=r"^options\.inputs\.F\.name: no dataset"):
        simulate_model(model=Spring, duration=1.0, inputs={
            "F": {"kind": "dataset", "name": "missing-one"}})


def test_parameter_step_is_in_the_truth_and_the_outputs() -> None:
    """Battery: U_t = OCV(SOC) - U_p - i R_s, and R_s drives neither SOC nor U_p, so a step
    of R_s changes the output by exactly -i ΔR_s from the step on."""
    opts = {"model": "battery", "duration": 3600.0, "x0": {"SOC": 0.8, "U_p": 0.0},
            "inputs": {"i": {"kind": "constant", "value": 1.5}}}
    base = simulate("model", **opts)
    stepped = simulate("model", **opts, parameters={
        "R_s": {"kind": "steps", "times": [1800.0], "values": [0.08]}})
    k = 180  # 1800 s at 10 s
    Rs = _x(stepped, "R_s")
    assert np.all(Rs[:k] == _x(base, "R_s")[0]) and np.all(Rs[k:] == 0.08)
    np.testing.assert_allclose(_x(stepped, "SOC"), _x(base, "SOC"), atol=1e-15)
    dz = stepped.Z[:, 0] - base.Z[:, 0]
    np.testing.assert_allclose(dz[:k], 0.0, atol=1e-12)
    np.testing.assert_allclose(dz[k:], -1.5 * (0.08 - Rs[0]), rtol=1e-9)

    # a ramp of R_p changes the RC branch (U_p) only after the ramp starts
    ramped = simulate("model", **opts, parameters={
        "R_p": {"kind": "ramp", "t0": 1000.0, "t1": 2000.0, "end": 0.1}})
    Rp = _x(ramped, "R_p")
    assert Rp[0] == pytest.approx(0.05) and Rp[-1] == pytest.approx(0.1)
    assert Rp[150] == pytest.approx(0.05 + 0.05 * 0.5)
    Up, Up0 = _x(ramped, "U_p"), _x(base, "U_p")
    np.testing.assert_allclose(Up[:101], Up0[:101], atol=1e-15)
    assert Up[-1] > Up0[-1] + 0.05  # U_p → i R_p: 1.5 A × 0.1 Ω vs × 0.05 Ω


def test_only_parameter_states_take_profiles() -> None:
    assert parameter_states(Spring()) == ["k"]
    with pytest.raises(ValueError, match=r"^options\.parameters\.v: .*has dynamics.*\['k'\]"):
        simulate_model(model=Spring, parameters={"v": 1.0})


def test_process_noise_std_per_step() -> None:
    ds = simulate_model(seed=4, model=Spring, duration=100.0, x0=[0.0, 0.0, 100.0],
                        inputs={"F": {"kind": "chirp", "amplitude": 1, "f0": 0.1, "f1": 2}},
                        process_noise={"v": 0.01})
    m = Spring(Ts=0.01)
    assert ds.X is not None
    pred = np.asarray(m.F.map(ds.T - 1)(ds.X[:-1].T, ds.U[:-1].T)).T
    w = ds.X[1:] - pred
    assert np.std(w[:, 1]) == pytest.approx(0.01, rel=0.03)  # 10^4 draws
    np.testing.assert_allclose(w[:, [0, 2]], 0.0, atol=1e-12)
    assert ds.provenance["process_noise_std"] == {"v": 0.01}
    other = simulate_model(seed=5, model=Spring, duration=100.0, x0=[0.0, 0.0, 100.0],
                           process_noise={"v": 0.01})
    assert not np.allclose(other.X, ds.X)  # process noise is drawn per realisation (seed)


def test_relative_and_absolute_measurement_noise() -> None:
    opts = {"model": "quarter_car", "duration": 100.0, "x0": [10.0, 33.0],
            "inputs": {"T": {"kind": "chirp", "amplitude": 100, "f0": 0.05, "f1": 1,
                             "offset": 100}}}
    clean = simulate_model(**opts).Z[:, 0]  # type: ignore[arg-type]
    rms = float(np.sqrt(np.mean(clean**2)))

    rel = simulate_model(seed=1, noise=0.01, **opts)  # type: ignore[arg-type]
    assert rel.provenance["noise_std"]["omega"] == pytest.approx(0.01 * rms)
    assert np.std(rel.Z[:, 0] - clean) == pytest.approx(0.01 * rms, rel=0.03)

    ab = simulate_model(seed=1, noise=0.01, **opts,  # type: ignore[arg-type]
                        measurement_noise={"mode": "absolute", "std": {"omega": 0.25}})
    assert ab.provenance["noise_std"] == {"omega": 0.25}
    assert np.std(ab.Z[:, 0] - clean) == pytest.approx(0.25, rel=0.03)
    assert ab.provenance["options"]["measurement_noise"] == {"mode": "absolute",
                                                             "std": {"omega": 0.25}}

    factor = simulate_model(seed=1, noise=0.01, **opts,  # type: ignore[arg-type]
                            measurement_noise={"mode": "relative", "std": {"omega": 0.05}})
    assert factor.provenance["noise_std"]["omega"] == pytest.approx(0.05 * rms)
    np.testing.assert_array_equal(rel.X, ab.X)  # noise never touches the truth


def test_seeds_reproduce_and_differ() -> None:
    opts = {"model": Spring, "duration": 5.0, "x0": [0.1, 0.0, 100.0],
            "inputs": {"F": {"kind": "random_walk", "std": 1.0, "hold": 0.1}}}
    a = simulate_model(seed=3, noise=0.05, **opts)  # type: ignore[arg-type]
    b = simulate_model(seed=3, noise=0.05, **opts)  # type: ignore[arg-type]
    c = simulate_model(seed=4, noise=0.05, **opts)  # type: ignore[arg-type]
    np.testing.assert_array_equal(a.Z, b.Z)
    assert a.checksum() == b.checksum()
    assert not np.allclose(a.Z, c.Z)
    np.testing.assert_array_equal(a.X, c.X)  # realisations share input and truth
    np.testing.assert_array_equal(a.U, c.U)


def test_builtin_quarter_car_truth_follows_the_model() -> None:
    ds = simulate("model", model="quarter_car", duration=2.0, x0=[10.0, 10.0 / 0.3],
                  inputs={"T": {"kind": "steps", "times": [0.5], "values": [400.0]}})
    from estune.models import get_model

    m = get_model("quarter_car")
    np.testing.assert_allclose(ds.X, m.simulate(ds.X[0], ds.U), rtol=1e-12)  # type: ignore[index]
    np.testing.assert_allclose(ds.Z[:, 0], _x(ds, "omega"), rtol=1e-12)
    assert ds.meta["model_params"]["quarter_car"] == m.p.model_dump(mode="json")
    assert ds.provenance["generator"] == "model" and ds.provenance["model"] == "quarter_car"
    assert ds.units["T"] == "N m"


MASS_SPRING = """\
name: mass_spring_sim
title: Mass-spring-damper with unknown stiffness
default_Ts: 0.01
states:
  - {name: x, unit: m, nominal: 0}
  - {name: v, unit: m/s, nominal: 0}
  - {name: k, unit: N/m, lower: 0, nominal: 100, description: stiffness, estimated}
inputs:
  - {name: F, unit: N}
outputs:
  - {name: x_meas, unit: m}
params:
  m: {value: 1.0, unit: kg}
  c: {value: 0.5, unit: N s/m}
rhs:
  x: v
  v: (F - c*v - k*x)/m
  k: 0
output:
  x_meas: x
"""


def test_declared_model_matches_the_same_model_in_python() -> None:
    from estune.models.user_models import validate_model_text

    cls, errs = validate_model_text(MASS_SPRING)
    assert cls is not None, errs
    opts = {"duration": 3.0, "x0": {"x": 0.1},
            "inputs": {"F": {"kind": "chirp", "amplitude": 1, "f0": 0.5, "f1": 3}},
            "parameters": {"k": {"kind": "steps", "times": [1.5], "values": [150.0]}}}
    declared = simulate_model(model=cls, **opts)  # type: ignore[arg-type]
    python = simulate_model(model=Spring, **opts)  # type: ignore[arg-type]
    np.testing.assert_allclose(declared.X, python.X, rtol=1e-12, atol=1e-15)
    assert declared.state_names == ["x", "v", "k"] and _x(declared, "k")[-1] == 150.0


@pytest.mark.parametrize(("opts", "message"), [
    ({"model": "no_such"}, r"^options\.model: unknown model"),
    ({"model": "battery", "inputs": {"i": {"kind": "x"}}},
     r"^options\.inputs\.i\.kind: unknown profile 'x'; known: \['constant'"),
    ({"model": "battery", "inputs": {"j": 1}}, r"^options\.inputs\.j: .*no input 'j'"),
    ({"model": "battery", "parameters": {"Q": 1}}, r"^options\.parameters\.Q: .*no state"),
    ({"model": "battery", "process_noise": {"SOC": -1}}, r"^options\.process_noise\.SOC: "),
    ({"model": "battery", "measurement_noise": {"std": {"V": 1}}},
     r"^options\.measurement_noise\.std\.V: .*no output"),
    ({"model": "battery", "measurement_noise": {"mode": "loud"}},
     r"^options\.measurement_noise\.mode: unknown mode"),
    ({"model": "battery", "params": {"C_n": "lots"}}, r"^options\.params\.C_n: "),
    ({"model": "battery", "duration": 1e9}, r"^options\.duration: .*limit of"),
    ({"model": "battery", "inputs": {"i": {"kind": "ramp", "t0": 0, "end": 1}}},
     r"^options\.inputs\.i\.t1: required"),
    ({"model": "battery", "inputs": {"i": {"kind": "constant", "value": 1, "x": 2}}},
     r"^options\.inputs\.i\.x: unknown key"),
    ({"model": "battery", "inputs": {"i": {"kind": "steps", "times": [2, 1],
                                           "values": [1, 2]}}},
     r"^options\.inputs\.i\.times: must be strictly increasing"),
    ({"model": "battery", "inputs": {"i": {"kind": "chirp", "amplitude": 1, "f0": 0,
                                           "f1": 1}}}, r"^options\.inputs\.i\.f1: .*Nyquist"),
    ({"model": "battery", "inputs": {"i": 50}}, r"^options\.inputs\.i: .*range"),
    ({"model": "battery", "x0": [1, 2]}, r"^options\.x0: give 5 values"),
    ({"model": "battery", "input_seed": -1}, r"^options\.input_seed: "),
    ({"model": "battery", "bogus": 1}, r"^options\.bogus: unknown option"),
])
def test_bad_options_name_the_option(opts: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        simulate("model", **opts)


def test_truth_leaving_its_bounds_is_an_error_unless_clipped() -> None:
    opts = {"model": "battery", "duration": 3600.0, "x0": {"SOC": 0.05},
            "inputs": {"i": 2.0}}
    with pytest.raises(ValueError, match=r"^options\.clip: the truth of state 'SOC'"):
        simulate("model", **opts)
    ds = simulate("model", **opts, clip=True)
    assert _x(ds, "SOC").min() == 0.0


def test_sample_cap() -> None:
    assert MAX_SAMPLES == 2_000_000
    with pytest.raises(ValueError, match=r"^options\.duration: "):
        simulate("model", model="quarter_car", duration=MAX_SAMPLES * 0.01)


def test_job_file_defaults_to_the_jobs_model_and_runs_an_ekf() -> None:
    from estune.experiments.runner import load_job, run_job
    from estune.experiments.spec import JobError

    job = {
        "job": "sim-model", "model": {"name": "battery", "params": {"C_n": 2.5}},
        "dataset": {"simulate": "model", "options": {
            "duration": 7200.0, "x0": {"SOC": 0.8, "U_p": 0.0},
            "inputs": {"i": {"kind": "random_walk", "std": 0.5, "hold": 60, "start": 1.0,
                             "lower": -2.0, "upper": 2.0}}}},
        "noise": [0.001], "realisations": 2,
        "estimators": [{"estimator": "ekf", "match_noise": True, "config": {
            "P0": [1e-4, 1e-2, 1e-8, 1e-8, 1.0], "Q": [1e-8, 1e-10, 1e-14, 1e-14, 1e-8],
            "R": [1e-4], "x0": [0.0, 0.7, 0.05, 0.05, 500.0]}}],
        "x0": {"fixed": [0.0, 0.7, 0.05, 0.05, 500.0]},
        "metrics": {"variables": ["SOC"]},
    }
    spec = load_job(job)
    assert spec.dataset.options["model"] == "battery"
    assert spec.dataset.options["params"] == {"C_n": 2.5}  # the job's params flow in
    results = run_job(job)
    assert [r.status for r in results] == ["ok", "ok"]
    for r in results:
        # starts 0.1 off; measured ≈ 5e-4 overall and ≈ 2-3e-4 over the last 101 samples
        assert r.metrics["rmse"]["SOC"] < 5e-3 and r.metrics["armse"]["SOC"] < 1e-3
    ds = simulate("model", seed=0, noise=0.001, **spec.dataset.options)
    assert ds.meta["model_params"]["battery"]["C_n"] == 2.5

    bad = {**job, "dataset": {"simulate": "model", "options": {"inputs": {"x": 1}}}}
    with pytest.raises(JobError, match=r"^dataset\.options\.inputs\.x: "):
        load_job(bad)
    long = {**job, "dataset": {"simulate": "model", "options": {"duration": 1e6}},
            "limits": {"max_samples": 1000}}
    with pytest.raises(JobError, match=r"^limits\.max_samples: .*100001 samples"):
        load_job(long)


def test_cli_datasets_simulate(tmp_path: Path) -> None:
    from estune.cli import _register, app
    from estune.data.registry import load_dataset
    from typer.testing import CliRunner

    _register()
    spec = tmp_path / "sim.yaml"
    spec.write_text("model: battery\nduration: 3600\nx0: {SOC: 0.8, U_p: 0}\n"
                    "inputs:\n  i: {kind: steps, times: [600], values: [1.0]}\n"
                    "measurement_noise: {mode: absolute, std: {U_t: 1e-3}}\n")
    r = CliRunner()
    res = r.invoke(app, ["datasets", "simulate", str(spec), "--name", "cli-sim", "--seed", "3"])
    assert res.exit_code == 0, res.output
    ds = load_dataset("cli-sim")
    assert ds.T == 361 and ds.provenance["seed"] == 3
    assert ds.provenance["noise_std"] == {"U_t": 1e-3}
    np.testing.assert_array_equal(ds.U[:, 0], np.where(ds.t >= 600, 1.0, 0.0))
    res = r.invoke(app, ["datasets", "simulate", str(spec), "--name", "cli-sim"])
    assert res.exit_code == 1 and "exists" in res.output
    res = r.invoke(app, ["datasets", "simulate", str(spec), "--name", "cli-sim", "--overwrite",
                         "--seed", "4"])
    assert res.exit_code == 0 and load_dataset("cli-sim").provenance["seed"] == 4
    spec.write_text("model: battery\ninputs: {i: {kind: nope}}\n")
    res = r.invoke(app, ["datasets", "simulate", str(spec), "--name", "cli-bad"])
    assert res.exit_code == 2 and "options.inputs.i.kind: unknown profile 'nope'" in res.output
    assert "Traceback" not in res.output
    res = r.invoke(app, ["datasets", "simulate", str(tmp_path / "none.yaml"), "--name", "x"])
    assert res.exit_code == 2 and "spec: cannot read" in res.output
