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

from estune.models.base import rk4

from .nmpc import NMPC, NMPCConfig, plant_steps_per_update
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

    def f(vv: ca.SX) -> ca.SX:
        return fx / m - c_aer / m * vv**2

    return ca.Function("chassis", [v, fx], [rk4(f, v, Ts, substeps)])


class QuarterCarHMPC:
    """The controller: call once per plant (PID) sample with the true state [v, ω].

    ``model`` is the controller's quarter-car model (its parameters and tyre curve are what
    the controller believes); ``reference(t) -> (len(t), 1)`` the speed reference."""

    def __init__(self, model: Any, config: QuarterCarHMPCConfig, reference: Any,
                 plant_Ts: float) -> None:
        p = model.p
        self.p, self.config, self.reference = p, config, reference
        Ts_mpc = config.mpc.Ts if config.mpc.Ts is not None else plant_Ts
        self.every = plant_steps_per_update(Ts_mpc, plant_Ts, "mpc.Ts")
        self.Ts_mpc, self.plant_Ts = Ts_mpc, plant_Ts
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


# ---- single-track car ------------------------------------------------------------------------
class SingleTrackHMPCConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mpc: NMPCConfig = Field(default_factory=lambda: NMPCConfig(
        N=20, Ts=0.05, Q=[10.0, 1.0, 10.0, 1.0, 100.0, 100.0], R=1e-8, S=1e-7,
        solver="sqpmethod"), description="chassis NMPC on [vx, vy, ωz, X, Y, ψ]")
    wheel_pid: PIDConfig = Field(default_factory=lambda: PIDConfig(
        kp=200.0, ki=2000.0, u_min=-3000.0, u_max=3000.0), description="wheel-speed PIDs")
    steer_pid: PIDConfig = Field(default_factory=lambda: PIDConfig(
        kp=3000.0, ki=3000.0, kd=60.0, u_min=-500.0, u_max=500.0),
        description="steering-angle PIDs")
    feedforward: bool = Field(default=True,
                              description="add r F_wx + f_R r F_z and M_zw(δ^d) to the PIDs")
    mu_x_limit: float = Field(default=0.8, gt=0, description="|F_x,i| ≤ μ F_z,i in the NMPC")
    mu_y_limit: float = Field(default=0.6, gt=0, description="|F_y,i| ≤ μ F_z,i in the NMPC")
    slip_limit: float | None = Field(
        default=None, gt=0, description="cap of |λ^d| below the tyre curve's peak (e.g. the "
                                        "largest slip of the tyre data)")
    chassis_substeps: int = Field(default=5, ge=1)


def single_track_chassis(p: Any, Ts: float, substeps: int) -> ca.Function:
    """Discrete rigid-body chassis ``F(z, f) -> z+``, z = [vx, vy, ωz, X, Y, ψ], f = body-frame
    forces [F_x1, F_y1, F_x2, F_y2] of the front and rear axle (RK4)."""
    z, f = ca.SX.sym("z", 6), ca.SX.sym("f", 4)

    def rhs(s: ca.SX) -> ca.SX:
        vx, vy, wz, psi = s[0], s[1], s[2], s[5]
        speed = ca.sqrt(vx**2 + vy**2 + 1e-6)
        Fx, Fy = f[0] + f[2], f[1] + f[3]
        return ca.vertcat((Fx - p.c_aer * speed * vx + p.m * wz * vy) / p.m,
                          (Fy - p.c_aer * speed * vy - p.m * wz * vx) / p.m,
                          (p.a * f[1] - p.b * f[3]) / p.Iz,
                          vx * ca.cos(psi) - vy * ca.sin(psi),
                          vx * ca.sin(psi) + vy * ca.cos(psi), wz)

    return ca.Function("chassis", [z, f], [rk4(rhs, z, Ts, substeps)])


CHASSIS_STATES = (0, 1, 2, 9, 10, 11)  # vx, vy, ωz, X, Y, ψ in the single-track state


class SingleTrackHMPC:
    """HMPC of the single-track car: chassis NMPC (slow) → per-axle static relation and
    stable-branch slip → wheel-speed and steering PIDs (every plant sample).

    ``model`` is the controller's single-track model (its tyre parameters are what the
    controller believes); ``reference(t) -> (len(t), 6)`` the chassis references."""

    def __init__(self, model: Any, config: SingleTrackHMPCConfig, reference: Any,
                 plant_Ts: float) -> None:
        self.m, self.p, self.config, self.reference = model, model.p, config, reference
        Ts_mpc = config.mpc.Ts if config.mpc.Ts is not None else plant_Ts
        self.every = plant_steps_per_update(Ts_mpc, plant_Ts, "mpc.Ts")
        self.Ts_mpc = Ts_mpc
        self.Fz = np.array(model.axle_loads)
        mf = self.p.magic_formula
        from estune.models.tyres import magic_formula

        self.branch = StableBranch(lambda lam: magic_formula(lam, mf))
        F = single_track_chassis(self.p, Ts_mpc, config.chassis_substeps)
        z = ca.SX.sym("z", 6)
        h = ca.Function("h", [z, ca.SX.sym("f", 4)], [z])
        fx = config.mu_x_limit * self.Fz
        fy = config.mu_y_limit * self.Fz
        lim = np.array([fx[0], fy[0], fx[1], fy[1]])
        self.mpc = NMPC(F, h, config.mpc.model_copy(update={"Ts": Ts_mpc}),
                        u_lower=-lim, u_upper=lim,
                        x_lower=np.array([0.0, -np.inf, -np.inf, -np.inf, -np.inf, -np.inf]),
                        x_upper=np.full(6, np.inf))
        self.wheel = [PID(config.wheel_pid, plant_Ts) for _ in range(2)]
        self.steer = [PID(config.steer_pid, plant_Ts) for _ in range(2)]
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        for c in (*self.wheel, *self.steer):
            c.reset()
        self.f = np.zeros(4)

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        from estune.models.tyres import lateral_force

        from .static_relation import wheel_commands

        p, cfg = self.p, self.config
        sig: dict[str, float] = {}
        if k % self.every == 0:
            r = self.reference(t + self.Ts_mpc * np.arange(1, self.mpc.N + 1))
            sol = self.mpc.solve(x[list(CHASSIS_STATES)], r, u_prev=self.f)
            if np.all(np.isfinite(sol.u0)):
                self.f = np.clip(sol.u0, self.mpc.u_lower, self.mpc.u_upper)
            sig = {"mpc_s": sol.solve_s, "mpc_ok": float(sol.success),
                   "mpc_iter": float(sol.iterations)}
        t0 = time.perf_counter()
        vx, vy, wz = float(x[0]), float(x[1]), float(x[2])
        u = np.zeros(4)
        for i, pos in enumerate((p.a, -p.b)):
            vxi, vyi = vx, vy + wz * pos
            beta = float(np.arctan2(vyi, max(vxi, p.slip_guard.v_min)))
            Fz = float(self.Fz[i])
            fwx_a, delta_a = wheel_commands(self.f[2 * i], self.f[2 * i + 1], beta, Fz,
                                            p.lateral)
            F_wx, delta = float(fwx_a), float(np.clip(delta_a, -0.5, 0.5))
            lam = float(self.branch(F_wx / Fz))
            if cfg.slip_limit is not None:
                lam = float(np.clip(lam, -cfg.slip_limit, cfg.slip_limit))
            v_wx = vxi * float(np.cos(delta)) + vyi * float(np.sin(delta))
            omega_d = v_wx * (1 + lam) / p.r
            iw, idl = (3, 4) if i == 0 else (6, 7)
            ff_t = ff_s = 0.0
            if cfg.feedforward:
                ff_t = p.r * F_wx + p.f_R * p.r * Fz
                ff_s = p.lateral.a_y * float(lateral_force(beta - delta, Fz, p.lateral))
            u[2 * i] = self.wheel[i].step(omega_d, float(x[iw]), ff_t)
            u[2 * i + 1] = self.steer[i].step(delta, float(x[idl]), ff_s)
            sig.update({f"omega{i + 1}_ref": omega_d, f"delta{i + 1}_ref": delta,
                        f"slip{i + 1}_ref": lam, f"F_wx{i + 1}": F_wx})
        sig["low_level_s"] = time.perf_counter() - t0
        return u, sig


# ---- four-wheel EV with an estimated friction level ------------------------------------------
class EVHMPCConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    mpc: NMPCConfig = Field(default_factory=lambda: NMPCConfig(
        N=10, Ts=0.02, Q=1e4, R=0.0, S=1e-3, solver="sqpmethod"))
    pid: PIDConfig = Field(default_factory=lambda: PIDConfig(
        kp=20.0, ki=50.0, u_min=-10000.0, u_max=10000.0))
    feedforward: bool = Field(default=True,
                              description="add r μ̂ p(λ^d) F_z + f_R r F_z to the PID torque")
    chassis_substeps: int = Field(default=2, ge=1)
    mu_filter_s: float = Field(default=0.0, ge=0,
                               description="time constant of a first-order low-pass on μ̂ [s]")


class EVHMPC:
    """HMPC of the rear-driven four-wheel EV (``ev_longitudinal``): chassis NMPC for the
    traction force, split equally on the two rear wheels, μ^d = F / (2 μ̂ F_z) inverted on the
    stable branch of p(λ), wheel-speed PIDs giving the motor currents (T / K_t).

    μ̂ is ``mu_fixed`` or, with an ``estimator`` (an :class:`OnlineMHE` on the same model),
    the estimate of the augmented state μp from the measured outputs, updated every sample.
    The controller never reads the plant's true μp."""

    def __init__(self, model: Any, config: EVHMPCConfig, reference: Any, plant_Ts: float,
                 estimator: Any = None, mu_fixed: float = 1.0) -> None:
        from estune.models.tyres import ev_shape

        self.m, self.p, self.config, self.reference = model, model.p, config, reference
        Ts_mpc = config.mpc.Ts if config.mpc.Ts is not None else plant_Ts
        self.every = plant_steps_per_update(Ts_mpc, plant_Ts, "mpc.Ts")
        self.Ts_mpc, self.plant_Ts = Ts_mpc, plant_Ts
        shape = self.p.shape
        self.shape = lambda lam: ev_shape(lam, shape)
        self.branch = StableBranch(self.shape)
        self.Fz_rear = float(model.wheel_loads()[2])
        c_aer = self.p.c_aer
        F = chassis_model(self.p.m, c_aer, Ts_mpc, config.chassis_substeps)
        v = ca.SX.sym("v")
        h = ca.Function("h", [v, ca.SX.sym("Fx")], [v])
        self._mpc_cfg = config.mpc.model_copy(update={"Ts": Ts_mpc})
        self.mpc = NMPC(F, h, self._mpc_cfg, u_lower=np.array([-1.0]),
                        u_upper=np.array([1.0]), x_lower=np.array([0.0]),
                        x_upper=np.array([np.inf]))
        self.pids = [PID(config.pid, plant_Ts) for _ in range(2)]
        self.estimator, self.mu_fixed = estimator, mu_fixed
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        for c in self.pids:
            c.reset()
        if self.estimator is not None:
            self.estimator.reset()
        self.F = 0.0
        self.u = np.zeros(4)
        self.mu_hat = self.mu_fixed if self.estimator is None else float(
            self.estimator.x_hat[5])

    def _force_bound(self) -> float:
        return 2 * self.mu_hat * self.branch.mu_max * self.Fz_rear

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        p = self.p
        sig: dict[str, float] = {}
        if self.estimator is not None:
            z = np.asarray(self.m.H(x, self.u)).ravel()  # noise-free v, ω1..ω4
            t0 = time.perf_counter()
            xh = self.estimator.update(self.u, z)
            sig["estimator_s"] = time.perf_counter() - t0
            sig["estimator_ok"] = float(self.estimator.ok)
            if np.isfinite(xh[5]):
                mu = float(np.clip(xh[5], 0.05, 1.5))
                tau = self.config.mu_filter_s
                a = 1.0 if tau == 0 else self.plant_Ts / (tau + self.plant_Ts)
                self.mu_hat += a * (mu - self.mu_hat)
        sig["mu_hat"] = self.mu_hat
        v = float(x[0])
        if k % self.every == 0:
            Fmax = self._force_bound()
            self.mpc.u_lower[:] = -Fmax
            self.mpc.u_upper[:] = Fmax
            # the NLP's bounds are arrays passed at each solve: a new μ̂ needs no rebuild
            self.mpc.lbw, self.mpc.ubw = _stage_bounds(self.mpc)
            r = self.reference(t + self.Ts_mpc * np.arange(1, self.mpc.N + 1))
            sol = self.mpc.solve(np.array([v]), r, u_prev=np.array([self.F]))
            if np.isfinite(sol.u0[0]):
                self.F = float(np.clip(sol.u0[0], -Fmax, Fmax))
            sig.update({"mpc_s": sol.solve_s, "mpc_ok": float(sol.success)})
        t0 = time.perf_counter()
        mu_d = self.F / (2 * self.mu_hat * self.Fz_rear)
        lam_d = float(self.branch(mu_d))
        omega_d = v * (1 + lam_d) / p.r
        u = np.zeros(4)
        for j, iw in enumerate((3, 4)):  # rear wheels: states omega3, omega4
            ff = 0.0
            if self.config.feedforward:
                ff = p.r * self.Fz_rear * (self.mu_hat * float(self.shape(lam_d)) + p.f_R)
            T = self.pids[j].step(omega_d, float(x[iw]), ff)
            u[2 + j] = float(np.clip(T / p.K_t, -200.0, 200.0))
        self.u = u
        sig.update({"low_level_s": time.perf_counter() - t0, "F_d": self.F,
                    "slip_ref": lam_d, "omega_ref": omega_d})
        return u, sig


def _stage_bounds(mpc: NMPC) -> tuple[np.ndarray, np.ndarray]:
    lo = np.concatenate([np.concatenate([mpc.x_lower, mpc.u_lower])] * mpc.N + [mpc.x_lower])
    hi = np.concatenate([np.concatenate([mpc.x_upper, mpc.u_upper])] * mpc.N + [mpc.x_upper])
    return lo, hi
