"""Quarter car, longitudinal (SPEC §1.2, thesis §3.3).

    v̇ = μx(λ) g − c v²,                       c = c_aer / m
    ω̇ = T / J − (μx(λ) + f_R) m g r / J,       λ = (ω r − v) / v_g   (v_g: guarded speed)

State ``[v, omega]``, input the wheel torque ``T`` [N m], output the wheel speed ``omega`` only
(the slip-estimation experiment measures ω). ``Params.input = "current"`` makes the input the
motor current ``i`` [A] with T = K_t i (``get_model("quarter_car", {"input": "current"})``
returns a :class:`QuarterCarCurrent`).

Constants of a typical passenger car (1500 kg) quarter, chosen here (docs/models.md):
m = 375 kg, r = 0.3 m, J = 1.0 kg m² (wheel, tyre, hub), f_R = 0.01, c_aer = 0.1 kg/m (a
quarter of ½ ρ C_d A = ½ · 1.2 · 0.3 · 2.2 ≈ 0.4 kg/m), so c ≈ 2.7e-4 1/m.
Tyre: Burckhardt dry asphalt (default) or the thesis's Magic Formula (Table 10.1).

Stiffness: near λ = 0 the wheel-spin eigenvalue is −μ'(0) g (1 + m r²/J) / v (−10 300/v 1/s
on dry asphalt, μ'(0) = θ1 θ2 − θ3 = 30.2; about −15 000/v with the Magic Formula). Classic RK4
is stable for h|λ| ≤ 2.785, so at Ts = 0.01 s one step per sample is unstable below v ≈ 37 m/s.
``default_substeps = 20`` keeps the step stable for v ≥ 1.85 m/s (Burckhardt) and
v ≥ 2.7 m/s (Magic Formula) at zero slip; slower starts need ``substeps ≥ 37 / v``
(Burckhardt). Away from zero slip the friction curve is flatter and the system less stiff.
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
from pydantic import Field

from .base import Model, ModelParams, Var
from .tuning_decl import TuningDecl
from .tyres import (
    BurckhardtParams,
    MagicFormulaParams,
    SlipGuard,
    burckhardt,
    magic_formula,
    slip,
)


class QuarterCarParams(ModelParams):
    """Quarter of a 1500 kg passenger car on dry asphalt."""

    m: float = Field(default=375.0, gt=0, description="quarter-car mass [kg]")
    r: float = Field(default=0.3, gt=0, description="wheel radius [m]")
    J: float = Field(default=1.0, gt=0, description="wheel moment of inertia [kg m^2]")
    c_aer: float = Field(default=0.1, ge=0,
                         description="aerodynamic drag constant of the quarter [kg/m]")
    f_R: float = Field(default=0.01, ge=0, description="rolling-resistance coefficient [-]")
    g: float = Field(default=9.81, gt=0, description="gravity [m/s^2]")
    K_t: float = Field(default=50.0, gt=0,
                       description="motor torque constant [N m/A] (input = 'current')")
    input: Literal["torque", "current"] = Field(
        default="torque", description="model input: wheel torque T or motor current i")
    tyre: Literal["burckhardt", "magic_formula"] = Field(
        default="burckhardt", description="friction curve μx(λ)")
    burckhardt: BurckhardtParams = Field(default_factory=BurckhardtParams,
                                         description="Burckhardt θ (default dry asphalt)")
    magic_formula: MagicFormulaParams = Field(default_factory=MagicFormulaParams,
                                              description="Magic Formula (thesis Table 10.1)")
    slip_guard: SlipGuard = Field(default_factory=SlipGuard,
                                  description="low-speed guard of the slip denominator")


def _input_kind(params: Any) -> str:
    if isinstance(params, dict):
        return str(params.get("input", "torque"))
    return str(getattr(params, "input", "torque"))


class QuarterCar(Model):
    name = "quarter_car"
    title = "Quarter car, longitudinal slip"
    description = ("Single wheel carrying a quarter of the car (thesis §3.3). Input wheel torque "
                   "(or motor current with input='current'), output wheel speed; derived slip.")
    states = (
        Var("v", "m/s", 0.01, 70.0, 10.0, "longitudinal speed"),
        Var("omega", "rad/s", 0.0, 500.0, 30.0, "wheel angular speed"),
    )
    inputs = (Var("T", "N m", -3000.0, 3000.0, 500.0, "wheel torque"),)
    outputs = (Var("omega", "rad/s", description="measured wheel speed"),)
    Params = QuarterCarParams
    continuous = True
    default_Ts = 0.01
    default_substeps = 20
    #: the model is for the wheel slip: ARMSE of slip, v and ω by default (the slip jobs)
    tuning = TuningDecl(variables=("slip", "v", "omega"))

    p: QuarterCarParams

    def __new__(cls, params: Any = None, **kwargs: Any) -> QuarterCar:
        # the input is part of the declaration (name, unit), so "current" selects the subclass
        if cls is QuarterCar and _input_kind(params) == "current":
            cls = QuarterCarCurrent
        return super().__new__(cls)

    def __init__(self, params: Any = None, **kwargs: Any) -> None:
        super().__init__(params, **kwargs)
        expected = "current" if isinstance(self, QuarterCarCurrent) else "torque"
        if self.p.input != expected:
            raise ValueError(f"input: {type(self).__name__} takes input={expected!r}, "
                             f"got {self.p.input!r}")

    def torque(self, u: ca.SX) -> ca.SX:
        """Wheel torque [N m] from the input vector."""
        return u[0]

    def friction(self, lam: Any) -> Any:
        """μx(λ) of the configured tyre."""
        if self.p.tyre == "magic_formula":
            return magic_formula(lam, self.p.magic_formula)
        return burckhardt(lam, self.p.burckhardt)

    def _slip(self, x: ca.SX) -> ca.SX:
        return slip(x[1], x[0], self.p.r, self.p.slip_guard)

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        p = self.p
        mu = self.friction(self._slip(x))
        v_dot = mu * p.g - p.c_aer / p.m * x[0] ** 2
        w_dot = self.torque(u) / p.J - (mu + p.f_R) * p.m * p.g * p.r / p.J
        return ca.vertcat(v_dot, w_dot)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return x[1]

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        return {"slip": self._slip(x)}


class QuarterCarCurrent(QuarterCar):
    """Quarter car driven by an in-wheel motor: input current i [A], T = K_t i."""

    inputs = (Var("i", "A", -60.0, 60.0, 10.0, "motor current (T = K_t i)"),)

    def torque(self, u: ca.SX) -> ca.SX:
        return self.p.K_t * u[0]
