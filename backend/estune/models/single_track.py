"""Single-track (bicycle) model with independent front/rear traction and steering
(SPEC §1.4, thesis §3.4, eqs. 3-13 … 3-28).

State ``[vx, vy, omega_z, omega1, delta1, delta1_dot, omega2, delta2, delta2_dot, X, Y, psi]``
(body-frame velocities, yaw rate, front (1) and rear (2) wheel spin, steering angle and rate,
global position and heading), input ``[T_t1, T_s1, T_t2, T_s2]`` (traction and steering
torques per axle):

    v̇x = (Fx − R_aer,x + m ωz vy) / m        v̇y = (Fy − R_aer,y − m ωz vx) / m
    ω̇z = Mz / Iz                              ω̇i = (T_ti − M_yi − r F_wxi) / J_y
    δ̈i = (T_si − M_zwi) / J_z                 Ẋ = vx cos ψ − vy sin ψ,  Ẏ = vx sin ψ + vy cos ψ
    Fx = Σ F_wxi cos δi − F_wyi sin δi,      Fy = Σ F_wxi sin δi + F_wyi cos δi
    Mz = Σ M_zwi + a Fy,1 − b Fy,2           (r_i × body force of wheel i; wheels on the axis)

Wheel i sits at x = +a (front) or −b (rear) on the centreline; its centre moves with
(vx, vy + ωz x_i) in the body frame, attack angle β_i = atan(v_y,i / v_x,i), sideslip
α_i = β_i − δ_i, speed along the wheel heading v_wx = v_x,i cos δ_i + v_y,i sin δ_i and slip
λ_i = (ω_i r − v_wx) / v_wx (the smooth low-speed guard of ``tyres.slip``).
Tyre forces: Magic Formula μx(λ) F_z for F_wx, the linear lateral model −(Cα*(α + S_Hy) +
S_Vy) F_z for F_wy and M_zw = a_y F_wy (both thesis Table 10.1 by default) — or a
lookup-table tyre (``tyre="lookup_table"``, pass ``tyre_table=`` to the constructor).
Aerodynamic drag R_aer = c_aer |v| (vx, vy); rolling resistance M_y = f_R r F_z.

Each "wheel" of the single-track model is an axle: J_y and J_z are for two wheels and the
normal loads are the static axle loads F_z1 = m g b / L, F_z2 = m g a / L (no load transfer).
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
from pydantic import Field

from .base import Model, ModelParams, Scene, Var
from .tyres import (
    LateralTyreParams,
    LookupTableTyre,
    MagicFormulaParams,
    SlipGuard,
    guarded_speed,
    lateral_force,
    magic_formula,
    slip,
)


class SingleTrackParams(ModelParams):
    """A 1724 kg electric car (thesis Table 8.1 mass, radius, drag) on a single track."""

    m: float = Field(default=1724.0, gt=0, description="vehicle mass [kg]")
    Iz: float = Field(default=2900.0, gt=0, description="yaw inertia [kg m^2] (≈ m a b)")
    a: float = Field(default=1.2, gt=0, description="CG to front axle [m]")
    b: float = Field(default=1.4, gt=0, description="CG to rear axle [m]")
    r: float = Field(default=0.3, gt=0, description="wheel radius [m]")
    J_y: float = Field(default=5.0, gt=0,
                       description="spin inertia of an axle (two wheels, 2 × 2.5) [kg m^2]")
    J_z: float = Field(default=1.0, gt=0,
                       description="steering inertia of an axle about z [kg m^2]")
    c_aer: float = Field(default=0.5, ge=0, description="drag constant ½ρC_dA [kg/m]")
    f_R: float = Field(default=0.01, ge=0, description="rolling-resistance coefficient [-]")
    g: float = Field(default=9.81, gt=0, description="gravity [m/s^2]")
    tyre: Literal["magic_formula", "lookup_table"] = Field(
        default="magic_formula", description="tyre force model")
    magic_formula: MagicFormulaParams = Field(default_factory=MagicFormulaParams,
                                              description="μx(λ) (thesis Table 10.1)")
    lateral: LateralTyreParams = Field(default_factory=LateralTyreParams,
                                       description="linear lateral tyre (Table 10.1)")
    lookup_fz_ref: float | None = Field(
        default=None, gt=0,
        description="lookup table: load [N] at which μ = F / F_z is read (None: the table's "
                    "highest load); forces are μ times the axle load")
    slip_guard: SlipGuard = Field(default_factory=SlipGuard,
                                  description="low-speed guard of slip and attack angle")


class SingleTrack(Model):
    name = "single_track"
    title = "Single-track vehicle, independent traction and steering"
    description = ("Bicycle model (thesis §3.4): chassis, wheel spin and steering dynamics "
                   "per axle, global pose; Magic Formula or lookup-table tyres, drag.")
    #: the 3-D view: the global pose, an axle's two wheels share its slip and steering
    scene = Scene(speed="vx", wheels=("omega1", "omega2"), x="X", y="Y", heading="psi",
                  steer=("delta1", "delta2"))
    states = (
        Var("vx", "m/s", 0.0, 70.0, 10.0, "longitudinal speed (body frame)"),
        Var("vy", "m/s", -20.0, 20.0, 1.0, "lateral speed (body frame)"),
        Var("omega_z", "rad/s", -5.0, 5.0, 0.5, "yaw rate"),
        Var("omega1", "rad/s", 0.0, 250.0, 30.0, "front wheel spin"),
        Var("delta1", "rad", -0.6, 0.6, 0.05, "front steering angle"),
        Var("delta1_dot", "rad/s", -20.0, 20.0, 0.5, "front steering rate"),
        Var("omega2", "rad/s", 0.0, 250.0, 30.0, "rear wheel spin"),
        Var("delta2", "rad", -0.6, 0.6, 0.05, "rear steering angle"),
        Var("delta2_dot", "rad/s", -20.0, 20.0, 0.5, "rear steering rate"),
        Var("X", "m", nominal=50.0, description="global x position"),
        Var("Y", "m", nominal=5.0, description="global y position"),
        Var("psi", "rad", nominal=0.5, description="heading (yaw angle)"),
    )
    inputs = (
        Var("T_t1", "N m", -3000.0, 3000.0, 300.0, "front traction torque"),
        Var("T_s1", "N m", -500.0, 500.0, 50.0, "front steering torque"),
        Var("T_t2", "N m", -3000.0, 3000.0, 300.0, "rear traction torque"),
        Var("T_s2", "N m", -500.0, 500.0, 50.0, "rear steering torque"),
    )
    outputs = tuple(Var(v.name, v.unit, description=f"measured {v.description}")
                    for v in states)
    Params = SingleTrackParams
    continuous = True
    default_Ts = 0.001
    #: the wheel-spin eigenvalue is about −r² μ'(0) F_z / (J_y v) ≈ −6 400 / v 1/s: two RK4
    #: steps per 1 ms sample keep it stable down to v ≈ 1.2 m/s
    default_substeps = 2

    p: SingleTrackParams

    def __init__(self, params: Any = None, *, Ts: float | None = None,
                 substeps: int | None = None, tyre_table: LookupTableTyre | None = None) -> None:
        super().__init__(params, Ts=Ts, substeps=substeps)
        if self.p.tyre == "lookup_table" and tyre_table is None:
            raise ValueError("tyre: 'lookup_table' needs tyre_table=LookupTableTyre(...)")
        self.tyre_table = tyre_table
        if tyre_table is not None:
            self._fz_ref = float(self.p.lookup_fz_ref or tyre_table.grid[2].max())

    # ---- pieces the HMPC reuses -------------------------------------------------------------
    @property
    def axle_loads(self) -> tuple[float, float]:
        p = self.p
        L = p.a + p.b
        return p.m * p.g * p.b / L, p.m * p.g * p.a / L

    def wheel_kinematics(self, x: Any) -> list[dict[str, Any]]:
        """Per axle: body-frame centre velocity, attack angle β, sideslip α, heading speed
        v_wx and slip λ."""
        p = self.p
        out = []
        for pos, iw, idl in ((p.a, 3, 4), (-p.b, 6, 7)):
            vxi, vyi = x[0], x[1] + x[2] * pos
            delta = x[idl]
            beta = ca.atan(vyi / guarded_speed(vxi, p.slip_guard))
            v_wx = vxi * ca.cos(delta) + vyi * ca.sin(delta)
            out.append({"vx": vxi, "vy": vyi, "beta": beta, "alpha": beta - delta,
                        "delta": delta, "v_wx": v_wx,
                        "slip": slip(x[iw], v_wx, p.r, p.slip_guard)})
        return out

    def tyre_forces(self, lam: Any, alpha: Any, F_z: float) -> tuple[Any, Any, Any]:
        """(F_wx, F_wy, M_zw) in the thesis's signs (M_zw = a_y F_wy resists steering)."""
        p = self.p
        if p.tyre == "lookup_table":
            t = self.tyre_table
            assert t is not None
            lam_c = ca.fmin(ca.fmax(lam, float(t.grid[0][0])), float(t.grid[0][-1]))
            # the table is in the rig's SAE axes (y right, z down): α_SAE = −α, F_y = −F_y,SAE,
            # and the restoring moment M_zw = M_z,SAE(α_SAE) (tyre-fit report)
            a_sae = ca.fmin(ca.fmax(-alpha, float(t.grid[1][0])), float(t.grid[1][-1]))
            fx, fy, mz = t(lam_c, a_sae, self._fz_ref)
            scale = F_z / self._fz_ref
            return fx * scale, -fy * scale, mz * scale
        F_wx = magic_formula(lam, p.magic_formula) * F_z
        F_wy = lateral_force(alpha, F_z, p.lateral)
        return F_wx, F_wy, p.lateral.a_y * F_wy

    # ---- dynamics ---------------------------------------------------------------------------
    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.p
        Fz = self.axle_loads
        Fx = Fy = Mz = 0
        wheel_dots = []
        for i, (w, F_z, pos) in enumerate(zip(self.wheel_kinematics(x), Fz, (p.a, -p.b),
                                              strict=True)):
            F_wx, F_wy, M_zw = self.tyre_forces(w["slip"], w["alpha"], F_z)
            c, s = ca.cos(w["delta"]), ca.sin(w["delta"])
            fbx, fby = F_wx * c - F_wy * s, F_wx * s + F_wy * c
            Fx, Fy = Fx + fbx, Fy + fby
            Mz = Mz + M_zw + pos * fby
            iw, idd = (3, 5) if i == 0 else (6, 8)
            w_dot = (u[2 * i] - p.f_R * p.r * F_z - p.r * F_wx) / p.J_y
            dd_dot = (u[2 * i + 1] - M_zw) / p.J_z
            wheel_dots.append((w_dot, x[idd], dd_dot))
        vx, vy, wz, psi = x[0], x[1], x[2], x[11]
        speed = ca.sqrt(vx**2 + vy**2 + 1e-6)
        return ca.vertcat(
            (Fx - p.c_aer * speed * vx + p.m * wz * vy) / p.m,
            (Fy - p.c_aer * speed * vy - p.m * wz * vx) / p.m,
            Mz / p.Iz,
            *wheel_dots[0], *wheel_dots[1],
            vx * ca.cos(psi) - vy * ca.sin(psi),
            vx * ca.sin(psi) + vy * ca.cos(psi),
            wz)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        w1, w2 = self.wheel_kinematics(x)
        return {"slip1": w1["slip"], "slip2": w2["slip"], "alpha1": w1["alpha"],
                "alpha2": w2["alpha"]}
