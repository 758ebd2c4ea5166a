"""Discrete PID with output limits and anti-windup (the HMPC's low-level loops).

    u = k_p e + I + D + u_ff,     e = r − y
    I ← I + k_i Ts e  (+ k_aw Ts (u_sat − u)  back-calculation)
    D = k_d d/dt(−y) through a first-order filter with time constant ``tau_d``

The derivative acts on the measurement, not on the error, so a step of the reference gives no
derivative kick. Anti-windup: ``back_calculation`` bleeds the integrator by the saturation
excess (gain ``k_aw``, default k_i / k_p, i.e. the tracking time constant Ti); ``clamping``
freezes the integrator while the output is saturated in the direction of the error;
``none`` is the plain PID (for comparison).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator


class PIDConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kp: float = Field(default=1.0, ge=0, description="proportional gain")
    ki: float = Field(default=0.0, ge=0, description="integral gain [1/s]")
    kd: float = Field(default=0.0, ge=0, description="derivative gain [s]")
    tau_d: float = Field(default=0.0, ge=0, description="derivative filter time constant [s]")
    u_min: float = Field(default=-np.inf, description="output lower limit")
    u_max: float = Field(default=np.inf, description="output upper limit")
    anti_windup: Literal["back_calculation", "clamping", "none"] = "back_calculation"
    k_aw: float | None = Field(default=None, ge=0,
                               description="back-calculation gain [1/s] (None: ki / kp)")

    @model_validator(mode="after")
    def _limits(self) -> PIDConfig:
        if self.u_min >= self.u_max:
            raise ValueError("u_min: must be below u_max")
        return self


class PID:
    """One PID loop at sampling time ``Ts``; call :meth:`step` once per sample."""

    def __init__(self, config: PIDConfig, Ts: float) -> None:
        if Ts <= 0:
            raise ValueError("Ts: must be positive")
        self.c = config
        self.Ts = float(Ts)
        c = config
        self.k_aw = c.k_aw if c.k_aw is not None else (c.ki / c.kp if c.kp > 0 else 0.0)
        self.reset()

    def reset(self, integral: float = 0.0) -> None:
        self.integral = float(integral)
        self._y_prev: float | None = None
        self._d = 0.0

    def step(self, r: float, y: float, u_ff: float = 0.0) -> float:
        """The saturated output for reference ``r``, measurement ``y`` and feedforward."""
        c, Ts = self.c, self.Ts
        e = r - y
        if c.kd > 0 and self._y_prev is not None:
            raw = -(y - self._y_prev) / Ts
            a = Ts / (c.tau_d + Ts)  # backward-Euler first-order filter
            self._d += a * (raw - self._d)
        self._y_prev = y
        u = c.kp * e + self.integral + c.kd * self._d + u_ff
        u_sat = min(max(u, c.u_min), c.u_max)
        if c.anti_windup == "back_calculation":
            self.integral += Ts * (c.ki * e + self.k_aw * (u_sat - u))
        elif c.anti_windup == "clamping":
            pushing = (u > c.u_max and e > 0) or (u < c.u_min and e < 0)
            if not pushing:
                self.integral += Ts * c.ki * e
        else:
            self.integral += Ts * c.ki * e
        return u_sat
