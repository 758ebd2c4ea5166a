"""The benchmark problems: battery (5 states) and EV (6 states) models with seeded synthetic
records and filter settings that converge, so the timed filters do real work."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from estune.data.schema import Dataset
from estune.models import get_model


@dataclass
class Case:
    name: str
    model: Any
    #: settings shared by the EKF and the UKF (P0, Q, R, x0)
    settings: dict[str, Any]
    #: realisation -> dataset (same input and truth, different measurement noise)
    make: Any

    def dataset(self, T: int, seed: int = 0) -> Dataset:
        return self.make(T, seed)  # type: ignore[no-any-return]


def _record(model: Any, name: str, x0: np.ndarray, U: np.ndarray, noise_std: np.ndarray,
            seed: int) -> Dataset:
    T = U.shape[0]
    X = model.simulate(x0, U)
    Z = np.asarray(model.H.map(T)(X.T, U.T)).T.reshape(T, model.nz)
    Z = Z + noise_std * np.random.default_rng(seed).standard_normal(Z.shape)
    return Dataset(f"{name}-s{seed}", np.arange(T) * model.Ts, U, Z, model.input_names(),
                   model.output_names(), X=X, state_names=model.state_names())


def battery_case() -> Case:
    """Thevenin cell at Ts = 10 s under a sine-plus-steps current (the same for every realisation),
    1 mV voltage noise; the filter starts with SOC 0.1 off and parameters 20 % off."""
    model = get_model("battery")
    x_true = np.array([0.0, 0.6, 0.055, 0.045, 1500.0])

    def make(T: int, seed: int) -> Dataset:
        # the same input for every realisation: a slow sine (SOC swings by about ±0.23)
        # plus zero-mean random steps held for a minute
        k = np.arange(T)
        steps = np.repeat(np.random.default_rng(7).uniform(-0.5, 0.5, T // 6 + 1), 6)[:T]
        i = 1.5 * np.sin(2 * np.pi * k / 720) + steps
        return _record(model, "battery", x_true, i[:, None], np.array([1e-3]), seed)

    settings = {"P0": [1e-4, 0.01, 1e-4, 1e-4, 1e5], "Q": [1e-8, 1e-10, 1e-12, 1e-12, 1e-4],
                "R": [1e-6], "x0": [0.0, 0.5, 0.066, 0.054, 1800.0]}
    return Case("battery", model, settings, make)


def ev_case(substeps: int | None = None) -> Case:
    """Four-wheel EV (Ts = 2 ms, 5 RK4 sub-steps by default; 1 is stable above v ≈ 1.6 m/s)
    accelerating from 5 m/s on μp = 0.8 with sinusoidal rear motor currents; noise 0.01 m/s on
    v and 0.01 rad/s on the wheel speeds; the filter starts at μp = 1."""
    model = get_model("ev_longitudinal", **({"substeps": substeps} if substeps else {}))
    r = model.p.r
    x_true = np.array([5.0, 5.0 / r, 5.0 / r, 5.0 / r * 1.01, 5.0 / r * 1.01, 0.8])

    def make(T: int, seed: int) -> Dataset:
        t = np.arange(T) * model.Ts
        rear = 4.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t)
        U = np.column_stack([0 * t, 0 * t, rear, rear])
        return _record(model, "ev", x_true, U, np.array([0.01, 0.01, 0.01, 0.01, 0.01]), seed)

    settings = {"P0": [0.01, 0.01, 0.01, 0.01, 0.01, 0.1], "Q": [1e-6, 1e-4, 1e-4, 1e-4, 1e-4, 1e-6],
                "R": [1e-4, 1e-4, 1e-4, 1e-4, 1e-4], "x0": [5.0, *x_true[1:5], 1.0]}
    name = "ev_longitudinal" + (f", {substeps} RK4 sub-step" if substeps else "")
    return Case(name, model, settings, make)


#: the filter benchmark's problems; the EV with its default 5 sub-steps and with the one RK4
#: step of issue 17's table
CASES = {"battery": battery_case, "ev_longitudinal": ev_case,
         "ev_longitudinal_1": lambda: ev_case(1)}
