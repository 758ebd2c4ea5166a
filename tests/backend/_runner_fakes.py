"""A tiny model, simulator and linear Kalman filter that the runner tests register only inside
a test (monkeypatch), so the job machinery is tested independently of the real models and
estimators. Nothing here is in the package registries."""

from __future__ import annotations

import sys
import types
from typing import Any, Literal

import casadi as ca
import numpy as np
import pytest
from estune.data.schema import Dataset
from estune.estimators.base import KalmanConfig, Trace, as_matrix, initial_state
from estune.models.base import Model, ModelParams, Var

MODULE = "_estune_runner_fakes"


class DecayParams(ModelParams):
    a: float = 0.95


class Decay(Model):
    """x+ = a x + u (discrete), z = x; derived ``x_sq`` = x²."""

    name = "decay"
    title = "test decay"
    states = (Var("x", "m", -100.0, 100.0, 1.0),)
    inputs = (Var("u", "m"),)
    outputs = (Var("z", "m"),)
    Params = DecayParams
    continuous = False
    default_Ts = 0.1

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        return self.p.a * x + u  # type: ignore[attr-defined]

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        return {"x_sq": x**2}


def decay_sim(seed: int = 0, noise: float = 0.0, *, samples: int = 200) -> Dataset:
    from estune.data.simulate import add_noise

    if samples < 2:
        raise ValueError("samples: need at least 2")
    m = Decay()
    U = np.sin(np.arange(samples) * 0.1)[:, None]
    X = m.simulate(np.array([2.0]), U)
    Z, stds = add_noise(X.copy(), ["z"], noise, np.random.default_rng(seed))
    return Dataset(name=f"decay-{seed}", t=np.arange(samples) * 0.1, U=U, Z=Z, X=X,
                   input_names=["u"], output_names=["z"], state_names=["x"],
                   provenance={"noise_std": stds, "seed": seed})


class KFConfig(KalmanConfig):
    """Scalar linear Kalman filter (test only)."""

    estimator: Literal["kf"] = "kf"
    explode: bool = False  # raise inside run (to test failure handling)


def run(model: Any, dataset: Any, config: KFConfig, x0: Any = None) -> Trace:
    if config.explode:
        raise FloatingPointError("boom")
    a = model.p.a
    Q = as_matrix(config.Q, 1, "Q")[0, 0]
    R = as_matrix(config.R, 1, "R")[0, 0]
    P = as_matrix(config.P0, 1, "P0")[0, 0]
    x = float(initial_state(model, dataset, config, x0)[0])
    T = dataset.T
    xs, stds, inn, nis = np.empty(T), np.empty(T), np.empty(T), np.empty(T)
    for k in range(T):
        if k > 0:
            x = a * x + dataset.U[k - 1, 0]
            P = a * a * P + Q
        nu = dataset.Z[k, 0] - x
        S = P + R
        K = P / S
        x += K * nu
        P = (1 - K) * P
        xs[k], stds[k], inn[k], nis[k] = x, np.sqrt(P), nu, nu * nu / S
    res = dataset.Z[:, 0] - xs
    return Trace(estimator="kf", state_names=["x"], x_hat=xs[:, None], x_std=stds[:, None],
                 innovations=inn[:, None], nis=nis, residuals=res[:, None],
                 time_per_sample_s=1e-6)


def install(monkeypatch: pytest.MonkeyPatch) -> None:
    """Register the fakes in the model, simulator and estimator registries for one test."""
    import estune.data.simulate as sim
    import estune.estimators as est
    from estune import models

    mod = types.ModuleType(MODULE)
    mod.Decay = Decay  # type: ignore[attr-defined]
    mod.decay_sim = decay_sim  # type: ignore[attr-defined]
    mod.Config = KFConfig  # type: ignore[attr-defined]
    mod.run = run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, MODULE, mod)
    monkeypatch.setitem(models._REGISTRY, "decay", f"{MODULE}:Decay")
    monkeypatch.setitem(sim.SIMULATORS, "decay-sim", f"{MODULE}:decay_sim")
    monkeypatch.setitem(est._REGISTRY, "kf", MODULE)


def job_dict(**over: Any) -> dict[str, Any]:
    job: dict[str, Any] = {
        "job": "tiny",
        "title": "Tiny test job",
        "reproduces": ["T0"],
        "model": {"name": "decay"},
        "dataset": {"simulate": "decay-sim", "options": {"samples": 120}},
        "noise": [0.0, 0.05],
        "realisations": 3,
        "x0": {"uniform": {"low": 0.0, "high": 4.0}},
        "estimators": [
            {"estimator": "kf", "label": "KF tuned",
             "config": {"P0": [10.0], "Q": [1e-8], "R": [0.01]}},
            {"estimator": "kf", "label": "KF matched", "match_noise": True,
             "config": {"P0": [10.0], "Q": [1e-8], "R": [1.0]}},
        ],
        "metrics": {"variables": ["x", "x_sq", "z"], "armse_last": 20},
        "published": [{"estimator": "kf", "label": "KF tuned", "variable": "x",
                       "metric": "armse", "noise": 0.05, "value": 0.01, "source": "T0"}],
        "quick": {"realisations": 2, "options": {"samples": 40}},
    }
    job.update(over)
    return job
