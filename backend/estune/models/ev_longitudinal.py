"""Four-wheel EV, longitudinal, with the road friction level μp as an augmented state (SPEC §1.3,
thesis §8.3).

    v̇   = (1/m) Σ μp p(λi) F_zi − c v²,          c = c_aer / m
    ω̇i  = K_t ii / J − (μp p(λi) + f_R) r F_zi / J
    μ̇p  = 0

Wheels 1, 2 are the (unpowered) front wheels, 3, 4 the rear in-wheel motors; F_zi = m g / 4
(``front_share`` = 0.5; another static split can be set).

Choices (see docs/models.md):
- ``c``: Table 8.1 prints c = 0.5 1/m, which would decelerate the car by 12.5 m/s² at 5 m/s.
  We read it as c_aer = 0.5 kg/m and use c = c_aer / m ≈ 2.9e-4 1/m.
- Sub-steps: near λ = 0 the wheel-spin eigenvalue is ≈ −μp C2 C3 r² F_z / (J v)
  (≈ −2 280 1/s at μp = 1, v = 1 m/s). Classic RK4 is stable for h|λ| ≤ 2.785, so with
  Ts = 0.002 s a single step is unstable below v ≈ 1.6 m/s (μp = 1). ``default_substeps = 5``
  keeps the discrete model stable down to v ≈ 0.33 m/s at μp = 1 and ≈ 0.5 m/s at the upper
  bound μp = 1.5; lower speeds need ``substeps = ceil(Ts μp C2 C3 r² F_z / (2.785 J v))``.
- Slip denominator guarded smoothly at v_min = 0.1 m/s (``tyres.SlipGuard``).
"""

from __future__ import annotations

import casadi as ca
from pydantic import Field

from .base import Model, ModelParams, Scene, Var
from .tuning_decl import TuningDecl
from .tyres import EVShapeParams, SlipGuard, ev_shape, slip

_N_WHEELS = 4


class EVParams(ModelParams):
    """Table 8.1 of the thesis, with the checked aerodynamic constant."""

    m: float = Field(default=1724.0, gt=0, description="vehicle mass [kg]")
    r: float = Field(default=0.3, gt=0, description="wheel radius [m]")
    c_aer: float = Field(default=0.5, ge=0,
                         description="aerodynamic drag constant [kg/m]; c = c_aer/m")
    f_R: float = Field(default=0.01, ge=0, description="rolling-resistance coefficient [-]")
    J: float = Field(default=2.5, gt=0, description="wheel moment of inertia [kg m^2]")
    K_t: float = Field(default=50.0, gt=0, description="motor torque constant [N m/A]")
    g: float = Field(default=9.81, gt=0, description="gravity [m/s^2]")
    front_share: float = Field(default=0.5, gt=0, lt=1,
                               description="static share of the weight on the front axle; "
                                           "0.5 gives the thesis's F_zi = m g / 4")
    shape: EVShapeParams = Field(default_factory=EVShapeParams,
                                 description="friction shape p(λ): C2, C3, C4")
    slip_guard: SlipGuard = Field(default_factory=SlipGuard,
                                  description="low-speed guard of the slip denominator")


class EVLongitudinal(Model):
    name = "ev_longitudinal"
    title = "Four-wheel EV, longitudinal, friction μp as augmented state"
    description = ("Bucknell-style EV with rear in-wheel motors (thesis §8.3). Inputs are motor "
                   "currents, outputs vehicle speed and the four wheel speeds; μp has zero "
                   "dynamics and is estimated.")
    #: the 3-D view: a straight line (position = ∫v), four wheels
    scene = Scene(speed="v", wheels=("omega1", "omega2", "omega3", "omega4"))
    states = (
        Var("v", "m/s", 0.01, 70.0, 10.0, "longitudinal vehicle speed"),
        *(Var(f"omega{i}", "rad/s", 0.0, 250.0, 30.0, f"angular speed of wheel {i}")
          for i in range(1, _N_WHEELS + 1)),
        Var("mu_p", "", 0.05, 1.5, 1.0, "peak road friction level (augmented parameter)"),
    )
    inputs = tuple(Var(f"i{i}", "A", -200.0, 200.0, 10.0, f"motor current of wheel {i}")
                   for i in range(1, _N_WHEELS + 1))
    outputs = (
        Var("v", "m/s", description="measured vehicle speed"),
        *(Var(f"omega{i}", "rad/s", description=f"measured speed of wheel {i}")
          for i in range(1, _N_WHEELS + 1)),
    )
    Params = EVParams
    continuous = True
    default_Ts = 0.002
    default_substeps = 5
    #: the model is for the road friction: ARMSE of μp by default (the published tunings)
    tuning = TuningDecl(variables=("mu_p",))

    p: EVParams

    def wheel_loads(self) -> list[float]:
        """Static normal loads [N] of wheels 1..4 (front left/right, rear left/right)."""
        p = self.p
        front = p.m * p.g * p.front_share / 2
        rear = p.m * p.g * (1 - p.front_share) / 2
        return [front, front, rear, rear]

    def _slips(self, x: ca.SX) -> list[ca.SX]:
        v = x[0]
        return [slip(x[i], v, self.p.r, self.p.slip_guard) for i in range(1, _N_WHEELS + 1)]

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.p
        v, mu_p = x[0], x[5]
        F_z = self.wheel_loads()
        mus = [mu_p * ev_shape(lam, p.shape) for lam in self._slips(x)]
        # constant factors folded: one multiplication each, not a division per RK4 stage
        v_dot = sum((fz / p.m) * mu for mu, fz in zip(mus, F_z, strict=True)) \
            - (p.c_aer / p.m) * v**2
        w_dot = [(p.K_t / p.J) * u[i] - (p.r * F_z[i] / p.J) * (mus[i] + p.f_R)
                 for i in range(_N_WHEELS)]
        return ca.vertcat(v_dot, *w_dot, 0)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[0:5]

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        return {f"slip{i + 1}": lam for i, lam in enumerate(self._slips(x))}
