"""Hierarchical MPC (SPEC §3, thesis §10.2) on the quarter car.

Three layers, the first slower than the others or at the same rate:
1. an NMPC on the chassis only, ``v̇ = F_x / m − c v²`` (one state), gives the desired
   longitudinal force F_x^d, bounded by the friction the stable branch can give;
2. the static relation: μ^d = F_x^d / (m g) → slip λ^d on the stable branch of the
   controller's tyre curve → wheel-speed reference ω^d = v (1 + λ^d) / r;
3. a PID on the wheel speed gives the torque (optionally plus the steady-state feedforward
   T_ff = r m g (μ^d + f_R), the torque that holds ω̇ = 0 at the desired force).
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .nmpc import NMPC, NMPCConfig
from .pid import PID, PIDConfig
from .static_relation import StableBranch


class QuarterCarHMPCConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mpc: NMPCConfig = Field(default_factory=NMPCConfig, description="chassis NMPC layer")
    pid: PIDConfig = Field(default_factory=PIDConfig, description="wheel-speed PID")
    feedforward: bool = Field(default=True, description="add T_ff = r m g (μ^d + f_R) to the PID")
    chassis_substeps: int = Field(default=2, ge=1, description="RK4 steps per MPC sample (chassis)")


def chassis_model(m: float, c_aer: float, Ts: float, substeps: int) -> ca.Function:
    """Discrete chassis ``F(v, F_x) -> v+`` (RK4) of ``v̇ = F_x / m − (c_aer / m) v²``."""
    v, fx = ca.SX.sym("v"), ca.SX.sym("Fx")
    h = Ts / substeps

    def f(vv: ca.SX) -> ca.SX:
        return fx / m - c_aer / m * vv**2

    x = v
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("chassis", [v, fx], [x])


class QuarterCarHMPC:
    """The controller: call once per plant (PID) sample with the true state [v, ω].

    ``model`` is the controller's quarter-car model (its parameters and tyre curve are what
    the controller believes); ``reference(t) -> (len(t), 1)`` the speed reference."""

    def __init__(self, model: Any, config: QuarterCarHMPCConfig, reference: Any,
                 plant_Ts: float) -> None:
        p = model.p
        self.p, self.config, self.reference = p, config, reference
        Ts_mpc = config.mpc.Ts if config.mpc.Ts is not None else plant_Ts
        ratio = Ts_mpc / plant_Ts
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"mpc.Ts: {Ts_mpc:g} s must be a whole multiple of the plant's "
                             f"{plant_Ts:g} s")
        self.every, self.Ts_mpc, self.plant_Ts = int(round(ratio)), Ts_mpc, plant_Ts
        self.branch = StableBranch(model.friction)
        mg = p.m * p.g
        F = chassis_model(p.m, p.c_aer, Ts_mpc, config.chassis_substeps)
        v = ca.SX.sym("v")
        h = ca.Function("h", [v, ca.SX.sym("Fx")], [v])
        self.mpc = NMPC(F, h, config.mpc.model_copy(update={"Ts": Ts_mpc}),
                        u_lower=np.array([self.branch.mu_min * mg]),
                        u_upper=np.array([self.branch.mu_max * mg]),
                        x_lower=np.array([0.0]), x_upper=np.array([np.inf]))
        self.pid = PID(config.pid, plant_Ts)
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        self.pid.reset()
        self.Fx = 0.0

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        p = self.p
        v, omega = float(x[0]), float(x[1])
        sig: dict[str, float] = {}
        if k % self.every == 0:
            r = self.reference(t + self.Ts_mpc * np.arange(1, self.mpc.N + 1))
            sol = self.mpc.solve(np.array([v]), r, u_prev=np.array([self.Fx]))
            if np.isfinite(sol.u0[0]):
                self.Fx = float(np.clip(sol.u0[0], self.mpc.u_lower[0], self.mpc.u_upper[0]))
            sig = {"mpc_s": sol.solve_s, "mpc_ok": float(sol.success),
                   "mpc_iter": float(sol.iterations)}
        t0 = time.perf_counter()
        mu_d = self.Fx / (p.m * p.g)
        lam_d = float(self.branch(mu_d))
        omega_d = v * (1 + lam_d) / p.r
        ff = p.r * p.m * p.g * (mu_d + p.f_R) if self.config.feedforward else 0.0
        T = self.pid.step(omega_d, omega, ff)
        sig.update({"low_level_s": time.perf_counter() - t0, "Fx_d": self.Fx,
                    "slip_ref": lam_d, "omega_ref": omega_d})
        return np.array([T]), sig
