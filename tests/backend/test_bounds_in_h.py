"""State bounds and the measurement function: the EKF and the UKF treat them alike.

Bounds clip the estimate (after predict and after update); h itself is never evaluated at
clipped states. The EKF linearises h at the (clipped) prediction; the UKF passes its sigma
points, which may lie outside the bounds, through h unclipped. On a linear model both are then
the Kalman filter, even when the estimate sits on a bound with a wide covariance, which this
test checks; clipping the sigma points before h would bias the predicted measurement.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from estune import estimators
from estune.data.schema import Dataset
from estune.estimators import ukf
from estune.estimators.base import Status
from estune.estimators.reference import relative_difference
from estune.models.base import Model, ModelParams, Var


class TrackParams(ModelParams):
    pass


class Track(Model):
    """A cart on a rail that starts at its end stop: position p >= 0, velocity v."""

    name = "track_test"
    title = "linear cart with a bounded position"
    states = (Var("p", "m", 0.0, 10.0, 1.0), Var("v", "m/s", -5.0, 5.0, 1.0))
    inputs = (Var("a", "m/s^2"),)
    outputs = (Var("y", "m"),)
    Params = TrackParams
    continuous = False
    default_Ts = 0.1

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        return ca.vertcat(x[0] + Ts * x[1] + 0.5 * Ts ** 2 * u[0], x[1] + Ts * u[0])

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0] + 0.2 * x[1]


def dataset(model: Model, T: int = 300) -> Dataset:
    rng = np.random.default_rng(4)
    U = (0.3 * np.sin(np.arange(T) * 0.05))[:, None]
    X = model.simulate(np.array([0.02, 0.0]), U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T.reshape(T, 1) + 0.05 * rng.standard_normal((T, 1))
    return Dataset("track", np.arange(T) * model.Ts, U, Z, ["a"], ["y"], X=X,
                   state_names=["p", "v"])


COMMON = {"P0": [1.0, 1.0], "Q": [1e-4, 1e-3], "R": [0.0025], "x0": [0.0, 0.5],
          "covariance_update": "symmetrised"}


def test_ukf_equals_the_ekf_on_a_linear_model_at_its_bound() -> None:
    model = Track()
    ds = dataset(model)
    e = estimators.run(model, ds, estimators.parse_config({"estimator": "ekf", **COMMON}))
    u = estimators.run(model, ds, estimators.parse_config({"estimator": "ukf", **COMMON}))
    # the bound is active: both clip, on the same samples
    clipped = (e.status & int(Status.CLIPPED)) != 0
    assert clipped.sum() >= 3
    np.testing.assert_array_equal(clipped, (u.status & int(Status.CLIPPED)) != 0)
    assert relative_difference(u.x_hat, e.x_hat) < 1e-9
    assert relative_difference(u.x_std, e.x_std) < 1e-9


def test_ukf_sigma_points_outside_the_bounds_reach_h_unclipped() -> None:
    """One update at p = 0 (the lower bound) with a wide P: half the sigma points have p < 0.
    Unclipped, their mean through the linear h is h(x) exactly, so the innovation is z − h(x);
    clipped points would have given a larger predicted measurement."""
    model = Track()
    cfg = ukf.Config(**COMMON)
    step = ukf.build_step(model, ukf.has_centre(cfg))
    x = np.array([0.0, 0.5])
    P = np.diag([1.0, 1.0])
    z = 0.3
    d = np.array([0.0, 0.0, z, 0.0])  # u_prev, u, z, predict = 0 (first sample)
    _, _, y = step(x, P, d, np.diag(cfg.Q), np.diag(cfg.R), model.x_lower, model.x_upper,
                   np.full(2, 1e-12), np.array(ukf.weights(cfg, model.nx)))
    innovation = float(np.asarray(y).ravel()[model.nx])
    # clipped points (p = 0 instead of -sqrt(2)) would make it smaller by sqrt(2)/4 = 0.35
    assert abs(innovation - (z - (0.0 + 0.2 * 0.5))) < 1e-12
