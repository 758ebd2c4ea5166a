"""A small nonlinear model and seeded datasets for estimator tests (no real data needed).

A damped pendulum-like oscillator with an unknown stiffness ``k`` as an augmented state, two
nonlinear outputs and bounds on every state (so clipping can be exercised).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from estune.data.schema import Dataset
from estune.models.base import Model, ModelParams, Var


class ToyParams(ModelParams):
    c: float = 0.3


class Toy(Model):
    name = "toy"
    title = "toy oscillator with unknown stiffness"
    states = (Var("a", "rad", -3.0, 3.0, 1.0), Var("b", "rad/s", -5.0, 5.0, 1.0),
              Var("k", "1/s^2", 0.1, 10.0, 2.0))
    inputs = (Var("u", "1/s^2"),)
    outputs = (Var("y1"), Var("y2"))
    Params = ToyParams
    default_Ts = 0.05

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1], -x[2] * ca.sin(x[0]) - self.p.c * x[1] + u[0], 0)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[0] + 0.1 * x[1] ** 2, ca.sin(x[0]) + 0.1 * u[0])


class ToyFirstOutput(Toy):
    """The same system measured through its first output only."""

    name = "toy1"
    outputs = (Var("y1"),)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0] + 0.1 * x[1] ** 2


X0_TRUE = np.array([1.0, 0.0, 2.0])
NOISE_STD = 0.01


def toy_dataset(model: Model | None = None, T: int = 1000, seed: int = 0,
                noise: float = NOISE_STD) -> Dataset:
    """Noise-free truth from ``X0_TRUE`` under a slow sine input, white noise on the outputs."""
    model = model or Toy()
    U = np.sin(np.arange(T) * 0.01)[:, None]
    X = model.simulate(X0_TRUE, U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T.reshape(T, model.nz)
    Z = Z + noise * np.random.default_rng(seed).standard_normal(Z.shape)
    return Dataset(f"toy-s{seed}", np.arange(T) * model.Ts, U, Z, model.input_names(),
                   model.output_names(), X=X, state_names=model.state_names())


#: an initial guess away from the truth (k off by half)
X0_GUESS = [0.5, 0.0, 1.0]
KALMAN_SETTINGS = {"P0": [0.1, 0.1, 1.0], "Q": [1e-6, 1e-6, 1e-6], "R": [1e-4, 1e-4],
                   "x0": X0_GUESS}
