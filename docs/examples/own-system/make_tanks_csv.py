"""Write tanks.csv: a two-tank record made with NumPy alone (no estune), as a user's own
logger would export it: time in milliseconds, its own column names, its own column order,
truth columns from the simulation, and tank 1 narrower (A1 = 0.04 m²) than the model file's
default so the record must carry its parameters.

    python make_tanks_csv.py [OUT.csv]
"""

from __future__ import annotations

import sys

import numpy as np

A1, A2, A_OUT1, G = 0.04, 0.05, 2.0e-4, 9.81
TS, SAMPLES, NOISE = 1.0, 2400, 0.002


def rhs(x: np.ndarray, q: float) -> np.ndarray:
    h1, h2, a2 = x
    out1 = A_OUT1 * np.sqrt(2 * G * max(h1, 1e-6))
    out2 = a2 * np.sqrt(2 * G * max(h2, 1e-6))
    return np.array([(q - out1) / A1, (out1 - out2) / A2, 0.0])


def simulate(seed: int = 7) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    # pump flow: a new random level every 60 s between 0.5 and 2 x 1e-4 m³/s
    q = np.repeat(rng.uniform(0.5e-4, 2.0e-4, SAMPLES // 60 + 1), 60)[:SAMPLES]
    X = np.empty((SAMPLES, 3))
    X[0] = [0.30, 0.20, 2.0e-4]
    for k in range(SAMPLES - 1):
        x, h = X[k], TS / 10  # ten RK4 steps per sample: a finer truth than the model's
        for _ in range(10):
            k1 = rhs(x, q[k])
            k2 = rhs(x + h / 2 * k1, q[k])
            k3 = rhs(x + h / 2 * k2, q[k])
            k4 = rhs(x + h * k3, q[k])
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k + 1 == SAMPLES // 2:
            x[2] = 1.5e-4  # the outlet of tank 2 clogs by a quarter half-way through
        X[k + 1] = x
    t_ms = np.arange(SAMPLES) * TS * 1000
    return {"tank2_level_m": X[:, 1] + NOISE * rng.standard_normal(SAMPLES),
            "time_ms": t_ms, "flow_in": q,
            "tank1_level_m": X[:, 0] + NOISE * rng.standard_normal(SAMPLES),
            "h2_true": X[:, 1], "h1_true": X[:, 0], "a2_true": X[:, 2]}


def write(path: str) -> None:
    cols = simulate()
    names = list(cols)
    rows = np.column_stack([cols[n] for n in names])
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="", fmt="%.9g")


if __name__ == "__main__":
    write(sys.argv[1] if len(sys.argv) > 1 else "tanks.csv")
