"""The model contract: every model is declared once on CasADi symbols.

A model names its states, inputs and outputs (with units, bounds and nominal scales), holds its
physical parameters in a pydantic ``Params`` class, and gives either continuous dynamics
``rhs(x, u)`` or a discrete step ``step(x, u)`` plus an output map ``output(x, u)``. Everything
else (discrete transition functions, Jacobians, filters, MHE/NMPC problems, observability) is
derived from that declaration.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .tuning_decl import TuningDecl


@dataclass(frozen=True)
class Var:
    """One named signal of a model: a state, an input or an output."""

    name: str
    unit: str = ""
    lower: float = -math.inf
    upper: float = math.inf
    nominal: float = 1.0
    description: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "unit": self.unit,
            "lower": None if math.isinf(self.lower) else self.lower,
            "upper": None if math.isinf(self.upper) else self.upper,
            "nominal": self.nominal,
            "description": self.description,
        }


class Scene(BaseModel):
    """How the 3-D view (``viz/scene.py``) draws a run of a vehicle model, by signal name (a
    state, else an output of the run): a box moving along the path with its wheels coloured
    by their longitudinal slip (ω r − v) / max(|ω r|, |v|)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    speed: str = Field(description="longitudinal speed [m/s]; integrated along a straight "
                       "line when the model gives no position")
    wheels: tuple[str, ...] = Field(min_length=2, max_length=4, description=(
        "wheel angular speeds [rad/s]: four (front left, front right, rear left, rear right) "
        "or two (front axle, rear axle)"))
    x: str | None = Field(default=None, description="world position X [m] (with y)")
    y: str | None = Field(default=None, description="world position Y [m] (with x)")
    heading: str | None = Field(default=None, description="yaw angle [rad]; default 0")
    steer: tuple[str, ...] = Field(default=(), max_length=2, description=(
        "steering angles [rad] of the front (and rear) axle; default 0"))
    wheel_radius: float = Field(default=0.3, gt=0, description="wheel radius [m]")
    length: float = Field(default=4.5, gt=0, description="body length [m]")
    width: float = Field(default=1.8, gt=0, description="body width [m]")

    @model_validator(mode="after")
    def _shape(self) -> Scene:
        if len(self.wheels) == 3:
            raise ValueError("wheels: give four wheels or two axles")
        if (self.x is None) != (self.y is None):
            raise ValueError("x: give both x and y, or neither")
        return self

    def signals(self) -> list[str]:
        """Every signal name the scene reads."""
        named = [self.speed, *self.wheels, self.x, self.y, self.heading, *self.steer]
        return [n for n in named if n is not None]


class ModelParams(BaseModel):
    """Physical constants of a model. Subclasses declare fields with defaults and docs."""

    model_config = ConfigDict(extra="forbid")


def rk4(rhs: Callable[[Any], Any], x: Any, Ts: float, substeps: int = 1) -> Any:
    """Classic 4th-order Runge–Kutta over ``Ts`` in ``substeps`` equal steps (symbolic or
    numeric ``x``; ``rhs`` maps a state to its time derivative)."""
    h = Ts / substeps
    for _ in range(substeps):
        k1 = rhs(x)
        k2 = rhs(x + h / 2 * k1)
        k3 = rhs(x + h / 2 * k2)
        k4 = rhs(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


class Model:
    """Base class of all models.

    Subclasses set the class attributes and implement ``rhs`` (continuous, integrated with RK4
    sub-steps by ``discrete``) or ``step`` (already discrete), and ``output``.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    description: ClassVar[str] = ""
    states: ClassVar[tuple[Var, ...]]
    inputs: ClassVar[tuple[Var, ...]]
    outputs: ClassVar[tuple[Var, ...]]
    Params: ClassVar[type[ModelParams]] = ModelParams
    continuous: ClassVar[bool] = True
    #: default sampling time of the data this model is used with [s]
    default_Ts: ClassVar[float] = 0.01
    #: default RK4 sub-steps per sample (stiff models need more)
    default_substeps: ClassVar[int] = 1
    #: how the 3-D view draws a run of this model; None: no 3-D view
    scene: ClassVar[Scene | None] = None
    #: default ARMSE variables and model-specific tuning objectives (``tuning_decl.py``)
    tuning: ClassVar[TuningDecl] = TuningDecl()

    def __init__(self, params: ModelParams | dict[str, Any] | None = None, *,
                 Ts: float | None = None, substeps: int | None = None) -> None:
        if params is None:
            params = self.Params()
        elif isinstance(params, dict):
            params = self.Params(**params)
        self.p = params
        self.Ts = float(Ts if Ts is not None else self.default_Ts)
        self.substeps = int(substeps if substeps is not None else self.default_substeps)
        if self.Ts <= 0:
            raise ValueError("Ts must be positive")
        if self.substeps < 1:
            raise ValueError("substeps must be >= 1")

    @classmethod
    def cache_identity(cls) -> dict[str, Any]:
        """What, besides name, params, Ts and substeps, tells this model's compiled code apart
        (added to every compiled-code cache key). Built-ins: nothing (their source files are
        hashed); a declared model: the hash of its declaration, so an edit never reuses stale
        code."""
        return {}

    # ---- declaration, implemented by subclasses -------------------------------------------
    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Continuous dynamics dx/dt = f(x, u) (continuous models)."""
        raise NotImplementedError

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        """Discrete transition x(k+1) = f(x(k), u(k)) (discrete models)."""
        raise NotImplementedError

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Measurement model z = h(x, u)."""
        raise NotImplementedError

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        """Named quantities computed from state and input (e.g. wheel slip ``slip``), which
        metrics and plots treat like states. Default: none."""
        return {}

    def warnings(self) -> list[str]:
        """One line per doubtful parameter setting that still runs (a battery OCV that is not
        monotonic), shown on run records, reports and quick runs. Default: none."""
        return []

    # ---- sizes and names ------------------------------------------------------------------
    @property
    def nx(self) -> int:
        return len(self.states)

    @property
    def nu(self) -> int:
        return len(self.inputs)

    @property
    def nz(self) -> int:
        return len(self.outputs)

    @classmethod
    def state_names(cls) -> list[str]:
        return [v.name for v in cls.states]

    @classmethod
    def input_names(cls) -> list[str]:
        return [v.name for v in cls.inputs]

    @classmethod
    def output_names(cls) -> list[str]:
        return [v.name for v in cls.outputs]

    def state_index(self, name: str) -> int:
        names = self.state_names()
        if name not in names:
            raise KeyError(f"model {self.name!r} has no state {name!r}; states: {names}")
        return names.index(name)

    @property
    def x_lower(self) -> np.ndarray:
        return np.array([v.lower for v in self.states], dtype=float)

    @property
    def x_upper(self) -> np.ndarray:
        return np.array([v.upper for v in self.states], dtype=float)

    @property
    def x_nominal(self) -> np.ndarray:
        return np.array([v.nominal for v in self.states], dtype=float)

    # ---- derived functions ----------------------------------------------------------------
    @cached_property
    def symbols(self) -> tuple[ca.SX, ca.SX]:
        return ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu)

    @cached_property
    def F(self) -> ca.Function:
        """Discrete transition ``F(x, u) -> x+`` at ``self.Ts`` with ``self.substeps`` RK4 steps."""
        x, u = self.symbols
        if self.continuous:
            xn = rk4(lambda xs: self.rhs(xs, u), x, self.Ts, self.substeps)
        else:
            xn = self.step(x, u, self.Ts)
        return ca.Function("F", [x, u], [xn], ["x", "u"], ["xnext"])

    @cached_property
    def H(self) -> ca.Function:
        """Output map ``H(x, u) -> z``."""
        x, u = self.symbols
        return ca.Function("H", [x, u], [self.output(x, u)], ["x", "u"], ["z"])

    @cached_property
    def f_cont(self) -> ca.Function:
        """Continuous dynamics ``f(x, u) -> dx/dt`` (continuous models only)."""
        x, u = self.symbols
        return ca.Function("f", [x, u], [self.rhs(x, u)], ["x", "u"], ["xdot"])

    @cached_property
    def derived_names(self) -> list[str]:
        x, u = self.symbols
        return list(self.derived(x, u))

    @cached_property
    def D(self) -> ca.Function:
        """``D(x, u) -> [derived values]`` in the order of ``derived_names``."""
        x, u = self.symbols
        vals = list(self.derived(x, u).values())
        out = ca.vertcat(*vals) if vals else ca.SX(0, 1)
        return ca.Function("D", [x, u], [out], ["x", "u"], ["d"])

    def variable(self, name: str, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Time series of a state or derived variable from a state trajectory X (T×nx)."""
        if name in self.state_names():
            return np.asarray(X)[:, self.state_index(name)]
        if name in self.derived_names:
            T = X.shape[0]
            d = np.asarray(self.D.map(T)(np.asarray(X, float).T, np.asarray(U, float).T))
            return d[self.derived_names.index(name)]
        raise KeyError(f"variable: model {self.name!r} has no state or derived variable "
                       f"{name!r}; states: {self.state_names()}, derived: {self.derived_names}")

    def simulate(self, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Noise-free open-loop trajectory: X[0] = x0, X[k+1] = F(X[k], U[k]). Shape (T, nx)."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        T = U.shape[0]
        sim = self.F.mapaccum("sim", T - 1) if T > 1 else None
        X = np.empty((T, self.nx))
        X[0] = x0
        if sim is not None:
            X[1:] = np.asarray(sim(np.asarray(x0, float), U[:-1].T)).T
        return X

    def clip(self, X: np.ndarray) -> np.ndarray:
        return np.clip(X, self.x_lower, self.x_upper)

    def describe(self) -> dict[str, Any]:
        """JSON-able description used by the CLI and the API."""
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "continuous": self.continuous,
            "Ts": self.Ts,
            "substeps": self.substeps,
            "states": [v.to_dict() for v in self.states],
            "inputs": [v.to_dict() for v in self.inputs],
            "outputs": [v.to_dict() for v in self.outputs],
            "derived": self.derived_names,
            "scene": self.scene.model_dump(mode="json") if self.scene is not None else None,
            "tuning": self.tuning.model_dump(mode="json"),
            "params": self.p.model_dump(),
            "params_schema": self.Params.model_json_schema(),
            "source": self._registry_source(),
        }

    def _registry_source(self) -> str:
        from estune.models import model_source

        try:
            return model_source(self.name)
        except KeyError:
            return "plugin"  # a class used without registering it
