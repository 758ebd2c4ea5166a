"""Thevenin equivalent circuit of a Li-ion cell with augmented parameters (SPEC §1.5, thesis §3.5,
§9.3). Discrete: the RC branch is discretised exactly (zero-order-hold current).

    U_p(k+1) = U_p e^(−Ts/(R_p C_p)) + i R_p (1 − e^(−Ts/(R_p C_p)))
    SOC(k+1) = SOC − η i Ts / (3600 C_n)          (C_n in Ah, Ts in s, i in A, discharge > 0)
    R_s, R_p, C_p constant (augmented states)
    U_t      = OCV(SOC) − U_p − i R_s

OCV(SOC) is by default a power series in the scaled variable s = 2 SOC − 1 (ascending
coefficients, the ``numpy.polynomial.polynomial`` convention), which keeps the fit well
conditioned; ``ocv_basis: soc`` reads the coefficients as powers of SOC instead, and
``ocv_table`` gives (SOC, V) pairs (``ocv_curve.py``). The thesis's Table 9.1 coefficients are
broken (SPEC erratum); the default curve is fitted to the NASA RW26 cell's rest-end voltages
after pulsed loads by ``fit_default_ocv.py``. A dataset can carry its own curve in
``meta["model_params"]["battery"]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import Field, field_validator

from . import ocv_curve
from .base import Model, ModelParams, Var
from .tuning_decl import CoulombSOC, TuningDecl

# Fitted by backend/estune/models/fit_default_ocv.py on the NASA RW26 cell (14 pulsed-load
# tests, 187 rest-end voltages vs Coulomb-counted SOC, monotone least squares, order 9;
# residual RMSE 15.0 mV overall, 3.2 mV above SOC 0.05 where the tests agree), produced by
#   .venv/bin/python -m estune.models.fit_default_ocv
# OCV(0) = 3.528 V, OCV(0.5) = 3.831 V, OCV(1) = 4.197 V.
DEFAULT_OCV_COEFFS: tuple[float, ...] = (
    3.831085393,
    0.239815277,
    0.3382051453,
    -0.2469355046,
    -1.041962208,
    1.289203187,
    1.596192965,
    -2.033985386,
    -0.8612176122,
    1.086406587,
)


def ocv_poly(soc: Any, coeffs: Sequence[float] | np.ndarray) -> Any:
    """OCV at ``soc`` from ascending power-series coefficients in ``s = 2 soc − 1`` (Horner).
    Works on numpy arrays, floats and CasADi expressions."""
    s = 2 * soc - 1
    out: Any = 0.0
    for c in reversed(list(coeffs)):
        out = out * s + c
    return out


def fit_ocv_polynomial(soc: np.ndarray, ocv: np.ndarray, order: int = 9, *,
                       monotone: bool = True, min_slope: float = 1e-2,
                       n_check: int = 401) -> np.ndarray:
    """Least-squares OCV(SOC) fit in ``s = 2 SOC − 1``; ascending power-series coefficients.

    With ``monotone=True`` the fit is constrained to ``dOCV/dSOC ≥ min_slope`` [V per unit SOC]
    on ``n_check`` points of [0, 1] (a small quadratic programme solved with SLSQP), so a filter
    never sees an OCV curve that bends back or goes flat. Raises ValueError naming the argument
    on bad input.
    """
    soc = np.asarray(soc, dtype=float).ravel()
    ocv = np.asarray(ocv, dtype=float).ravel()
    if soc.shape != ocv.shape:
        raise ValueError(f"ocv: shape {ocv.shape} does not match soc {soc.shape}")
    if not (np.all(np.isfinite(soc)) and np.all(np.isfinite(ocv))):
        raise ValueError("soc/ocv: contain non-finite values")
    if order < 1 or soc.size <= order:
        raise ValueError(f"order: need 1 <= order < number of points ({soc.size}), got {order}")
    V = np.polynomial.polynomial.polyvander(2 * soc - 1, order)
    c0, *_ = np.linalg.lstsq(V, ocv, rcond=None)
    if not monotone:
        return np.asarray(c0)
    s_chk = np.linspace(-1, 1, n_check)
    # d/ds of sum c_j s^j = sum j c_j s^(j-1)
    dV = np.zeros((n_check, order + 1))
    for j in range(1, order + 1):
        dV[:, j] = j * s_chk ** (j - 1)
    floor = min_slope / 2  # dOCV/ds = dOCV/dSOC / 2
    if np.all(dV @ c0 >= floor):
        return np.asarray(c0)
    from scipy.optimize import minimize

    res = minimize(lambda c: float(np.sum((V @ c - ocv) ** 2)), c0,
                   jac=lambda c: 2 * V.T @ (V @ c - ocv), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda c: dV @ c - floor,
                                 "jac": lambda c: dV}],
                   options={"maxiter": 500, "ftol": 1e-14})
    if not res.success:
        raise ValueError(f"order: monotone OCV fit did not converge ({res.message})")
    return np.asarray(res.x)


class BatteryParams(ModelParams):
    """18650 cell of the thesis (§9.2) and the OCV curve."""

    C_n: float = Field(default=2.1002, gt=0, description="nominal capacity [Ah]")
    eta: float = Field(default=1.0, gt=0, le=1.0, description="coulombic efficiency [-]")
    ocv_coeffs: list[float] = Field(
        default_factory=lambda: list(DEFAULT_OCV_COEFFS),
        description="OCV(SOC) [V]: ascending power-series coefficients in the variable that "
                    "ocv_basis names")
    ocv_basis: Literal["centered", "soc"] = Field(
        default="centered",
        description="variable of ocv_coeffs: 'centered' = powers of s = 2 SOC - 1, "
                    "'soc' = powers of SOC")
    ocv_table: list[tuple[float, float]] | None = Field(
        default=None,
        description="(SOC, V) pairs with increasing SOC; when given, replaces ocv_coeffs")
    ocv_interpolation: Literal["pchip", "linear"] = Field(
        default="pchip",
        description="interpolation of ocv_table: monotone piecewise cubic (C1) or linear")

    @field_validator("ocv_coeffs")
    @classmethod
    def _check_coeffs(cls, v: list[float]) -> list[float]:
        if len(v) == 0:
            raise ValueError("ocv_coeffs must have at least one coefficient")
        if not all(np.isfinite(v)):
            raise ValueError("ocv_coeffs must be finite")
        return v

    @field_validator("ocv_table")
    @classmethod
    def _check_table(cls, v: list[tuple[float, float]] | None) -> list[tuple[float, float]] | None:
        if v is None:
            return v
        # a bound on the size of the symbolic curve the compiled filters carry
        if not 2 <= len(v) <= 500:
            raise ValueError(f"ocv_table needs 2 to 500 (SOC, V) pairs, got {len(v)}")
        a = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ValueError("ocv_table must be finite")
        bad = np.flatnonzero(np.diff(a[:, 0]) <= 0)
        if bad.size:
            k = int(bad[0])
            raise ValueError(f"ocv_table SOC must increase: pair {k + 1} has SOC {a[k + 1, 0]:g} "
                             f"after {a[k, 0]:g}")
        return v


class BatteryThevenin(Model):
    name = "battery"
    title = "Li-ion cell, Thevenin circuit with augmented R_s, R_p, C_p"
    description = ("First-order RC equivalent circuit (thesis §3.5) with the resistances and the "
                   "capacitance as constant augmented states; exact discretisation; output is "
                   "the terminal voltage.")
    states = (
        Var("U_p", "V", -1.0, 1.0, 0.05, "voltage across the RC branch"),
        Var("SOC", "", 0.0, 1.0, 0.5, "state of charge"),
        Var("R_s", "Ohm", 1e-4, 1.0, 0.05, "series resistance (augmented parameter)"),
        Var("R_p", "Ohm", 1e-4, 1.0, 0.05, "polarisation resistance (augmented parameter)"),
        Var("C_p", "F", 1.0, 1e5, 500.0, "polarisation capacitance (augmented parameter)"),
    )
    inputs = (Var("i", "A", -10.0, 10.0, 1.0, "cell current, discharge > 0"),)
    outputs = (Var("U_t", "V", 2.5, 4.5, 3.7, "terminal voltage"),)
    Params = BatteryParams
    continuous = False
    default_Ts = 10.0
    default_substeps = 1
    #: ARMSE over every state and the terminal voltage (the published tunings); real cells
    #: have a Coulomb count of the current for truth
    tuning = TuningDecl(variables=("U_p", "SOC", "R_s", "R_p", "C_p", "U_t"),
                        coulomb_soc=CoulombSOC(state="SOC", current="i", capacity="C_n",
                                               efficiency="eta"))

    p: BatteryParams

    def ocv(self, soc: Any) -> Any:
        """Open-circuit voltage [V] at ``soc`` (numpy or CasADi)."""
        return ocv_curve.ocv(soc, self.p)

    def warnings(self) -> list[str]:
        problem = ocv_curve.monotonicity_problem(self.p)
        return [problem] if problem else []

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        U_p, soc, R_s, R_p, C_p = (x[k] for k in range(5))
        i = u[0]
        a = ca.exp(-Ts / (R_p * C_p))
        U_p_next = U_p * a + i * R_p * (1 - a)
        soc_next = soc - self.p.eta * i * Ts / (3600.0 * self.p.C_n)
        return ca.vertcat(U_p_next, soc_next, R_s, R_p, C_p)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return self.ocv(x[1]) - x[0] - u[0] * x[2]
