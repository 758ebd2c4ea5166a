"""Small models for the MHE, observability and NNMHE tests (independent of the real models)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from estune.data.schema import Dataset
from estune.models.base import Model, ModelParams, Var


class TankParams(ModelParams):
    area: float = 1.0


class Tank(Model):
    """A draining tank with an unknown outflow coefficient k as an augmented state:
    dh/dt = (q − k √h) / area, dk/dt = 0, z = h. Observable while q varies."""

    name = "toy_tank"
    title = "toy tank"
    states = (Var("h", "m", 0.0, 10.0, 1.0), Var("k", "", 0.05, 5.0, 0.5))
    inputs = (Var("q", "m3/s"),)
    outputs = (Var("h_meas", "m"),)
    Params = TankParams
    default_Ts = 0.1

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat((u[0] - x[1] * ca.sqrt(ca.fmax(x[0], 1e-9))) / self.p.area, 0)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0]


def tank_data(T: int = 150, noise: float = 0.0, seed: int = 0,
              x0: tuple[float, float] = (1.0, 0.8)) -> tuple[Tank, Dataset]:
    m = Tank()
    rng = np.random.default_rng(seed)
    t = np.arange(T) * m.Ts
    U = (1.0 + 0.4 * np.sin(0.3 * t) + 0.3 * np.sign(np.sin(1.1 * t)))[:, None]
    X = m.simulate(np.array(x0), U)
    Z = X[:, :1] + noise * rng.standard_normal((T, 1))
    return m, Dataset(name="toy", t=t, U=U, Z=Z, X=X, input_names=["q"],
                      output_names=["h_meas"], state_names=["h", "k"])


class LinearChain(Model):
    """x⁺ = A x with A a shift chain (x1 ← x2 ← … ← xn, each also decaying), z = x1 only.
    The observability matrix over a window of N steps has rank min(N + 1, n)."""

    name = "toy_chain"
    title = "linear chain"
    states = tuple(Var(f"x{i}") for i in range(1, 5))
    inputs = (Var("u"),)
    outputs = (Var("y"),)
    continuous = False
    default_Ts = 1.0

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        n = x.shape[0]
        return ca.vertcat(*[0.9 * x[i] + (x[i + 1] if i + 1 < n else u[0]) for i in range(n)])

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0]


class LinearOscillator(Model):
    """A lightly damped discrete oscillator with a constant bias state,
    x⁺ = A x + B u, z = C x: linear-Gaussian, so MHE with EKF arrival is a Kalman filter."""

    name = "toy_linear_osc"
    title = "linear oscillator with bias"
    states = (Var("p", "", -1e3, 1e3, 1.0), Var("v", "", -1e3, 1e3, 1.0),
              Var("b", "", -1e3, 1e3, 1.0))
    inputs = (Var("u"),)
    outputs = (Var("y1"), Var("y2"))
    continuous = False
    default_Ts = 0.1

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        c, s = np.cos(0.3), np.sin(0.3)
        return ca.vertcat(0.98 * (c * x[0] + s * x[1]), 0.98 * (-s * x[0] + c * x[1]) + u[0],
                          x[2])

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[0] + x[2], x[1])


def linear_data(T: int = 120, noise: float = 0.1, seed: int = 0) -> tuple[LinearOscillator,
                                                                          Dataset]:
    m = LinearOscillator()
    rng = np.random.default_rng(seed)
    t = np.arange(T) * m.Ts
    U = 0.2 * np.sin(0.05 * np.arange(T))[:, None]
    X = m.simulate(np.array([1.0, 0.0, 0.5]), U)
    Z = np.column_stack([X[:, 0] + X[:, 2], X[:, 1]]) + noise * rng.standard_normal((T, 2))
    return m, Dataset(name="linear", t=t, U=U, Z=Z, X=X, input_names=["u"],
                      output_names=["y1", "y2"], state_names=["p", "v", "b"])
