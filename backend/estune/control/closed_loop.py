"""Closed-loop simulation engine: a plant model stepped at its own sampling time and a
controller called once per plant sample (a controller runs slower layers, e.g. an MPC every
50 samples, by itself and holds their output in between).

The controller sees the true plant state (full state feedback, no measurement noise); each
call is timed with ``time.perf_counter`` and the controller returns named signals to log
(references, per-layer solve times, solver success). A non-finite plant state ends the run
early and is flagged, it never raises.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


class Controller(Protocol):
    def reset(self) -> None: ...

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """Input for plant sample k at time t and named signals to log."""
        ...


@dataclass
class ClosedLoopResult:
    t: np.ndarray  # (T,)
    X: np.ndarray  # (T, nx): X[k] is the state at t[k]
    U: np.ndarray  # (T, nu): U[k] applied on [t[k], t[k+1]); last row repeats
    step_s: np.ndarray  # (T,) wall time of each controller call
    #: (T,) process CPU time of each call: less sensitive to other processes' load
    step_cpu_s: np.ndarray = field(default_factory=lambda: np.array([]))
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    completed: bool = True
    reason: str = ""


def simulate_closed_loop(plant: Any, controller: Controller, x0: np.ndarray,
                         duration: float,
                         disturbance: Any = None) -> ClosedLoopResult:
    """Run ``controller`` against ``plant`` (an estune Model; its ``Ts`` and ``substeps``
    set the simulation step) from ``x0`` for ``duration`` seconds. ``disturbance(k, t, x)
    -> x`` may change the plant state before each sample (e.g. set an augmented friction
    state to a road profile)."""
    Ts = plant.Ts
    n = int(round(duration / Ts)) + 1
    if n < 2:
        raise ValueError("duration: must cover at least one plant sample")
    F = plant.F
    X = np.full((n, plant.nx), np.nan)
    U = np.full((n, plant.nu), np.nan)
    step_s = np.full(n, np.nan)
    step_cpu = np.full(n, np.nan)
    logs: dict[str, np.ndarray] = {}
    X[0] = np.asarray(x0, dtype=float)
    controller.reset()
    completed, reason = True, ""
    for k in range(n):
        if disturbance is not None:
            X[k] = disturbance(k, k * Ts, X[k].copy())
        t0, c0 = time.perf_counter(), time.process_time()
        u, sig = controller(k, k * Ts, X[k])
        step_s[k] = time.perf_counter() - t0
        step_cpu[k] = time.process_time() - c0
        U[k] = u
        for name, val in sig.items():
            if name not in logs:
                logs[name] = np.full(n, np.nan)
            logs[name][k] = val
        if k + 1 < n:
            xn = np.asarray(F(X[k], U[k])).ravel()
            if not np.all(np.isfinite(xn)):
                completed, reason = False, f"non-finite plant state at t = {(k + 1) * Ts:g} s"
                break
            X[k + 1] = xn
    return ClosedLoopResult(t=np.arange(n) * Ts, X=X, U=U, step_s=step_s,
                            step_cpu_s=step_cpu, signals=logs,
                            completed=completed, reason=reason)
