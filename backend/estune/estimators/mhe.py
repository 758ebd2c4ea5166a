"""Moving-horizon estimation (the thesis's MHSE, SPEC §2).

At each sample k the estimator solves, over the window of the last N+1 samples,

    min  ‖x̂_{k−N} − x⁺_{k−N}‖²_P + Σ_{i=k−N..k} ‖z_i − h(x̂_i, u_i)‖²_Q  (+ Σ ‖w_i‖²_W)
    s.t. x̂_{i+1} = f(x̂_i, u_i) (+ w_i),   x_lower ≤ x̂_i ≤ x_upper

with the arrival prior ``x⁺_{k−N} = f(x̂_{k−N−1|k−1}, u_{k−N−1})``. The weights are either ρ
(``rho``: a scalar or one value per state, with Q = I) or the matrices ``P`` and ``Q``. The
window grows from the first sample until it holds N+1 samples. Each window is warm-started
from the previous solution shifted by one sample.

Solvers (one problem built once per run, window data as parameters):

- ``ipopt``: CasADi nlpsol with IPOPT, the robust default;
- ``sqp``: CasADi sqpmethod with the qrqp active-set QP solver (``qpsol: qrqp``) or with
  HPIPM (``qpsol: hpipm``), the structure-exploiting interior-point QP solver (Riccati
  recursion over the window; multiple shooting only);
- ``fatrop``: CasADi's FATROP interface, an interior-point NLP solver that factorises the
  window stage by stage (multiple shooting only);
- ``gn``: the fast path, a Gauss–Newton method with the window condensed onto its first state
  (lifted for multiple shooting), bounds by projection, a fixed number of iterations, and the
  whole run compiled into one CasADi ``mapaccum`` (JIT with the system C compiler when
  available): no Python in the loop.

A sample whose solve fails (solver status, non-finite result, or no convergence) takes the
model prediction from the previous estimate and is flagged ``SOLVER_FAILED``; NaN/Inf
measurements are masked (treated as missing, not as a failed solve) and flagged
``MISSING_MEASUREMENT``; with ``outlier_gate`` a channel whose normalised innovation fails
the gate is masked the same way and flagged ``OUTLIER``. ``Trace.x_std`` is the standard
deviation of the current estimate from the window's Gauss–Newton Hessian
(``mhe_uncertainty``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import model_validator

from ..data.binding import bind
from ..models.base import Model
from .base import (
    EstimatorConfig,
    MatrixSpec,
    Trace,
    as_matrix,
    initial_state,
)
from .capabilities import Capabilities
from .fields import setting

Solver = Literal["ipopt", "sqp", "fatrop", "gn"]


class Config(EstimatorConfig):
    """Moving-horizon estimator: window ``N``, arrival weight ``rho`` or ``P``, measurement
    weight ``Q``, optional process-noise weight, solver ``ipopt`` | ``sqp`` | ``fatrop`` |
    ``gn``."""

    estimator: Literal["mhe"] = "mhe"
    N: int = setting(10, ge=1, le=1000, kind="count", range=(1, 100), scale="linear",
                     description="window length: the window holds the last N+1 samples")
    formulation: Literal["multiple_shooting", "single_shooting"] = setting(
        "multiple_shooting", kind="choice",
        description="NLP layout: states of every slot as variables (multiple shooting) or "
                    "only the first slot's (single shooting)")
    rho: float | list[float] | None = setting(
        None, kind="weight", dim="states", scale="log", definite="positive",
        description="arrival weight ρ: a scalar or one value per state (then Q defaults to "
                    "identity)")
    P: MatrixSpec | None = setting(
        None, kind="weight", dim="states", scale="log", definite="positive",
        description="arrival weight matrix (diagonal list or full matrix); exclusive with rho")
    Q: float | MatrixSpec | None = setting(
        None, kind="weight", dim="outputs", scale="log", definite="positive",
        description="measurement weight (scalar, diagonal or full matrix; read as R⁻¹); "
                    "default identity")
    process_weight: MatrixSpec | None = setting(
        None, kind="weight", dim="states", scale="log", definite="positive",
        description="weight W of process-noise terms ‖w_i‖²_W (x_{i+1} = f + w_i); None = "
                    "exact dynamics")
    arrival: Literal["fixed", "ekf", "ekf_filtered"] = setting(
        "fixed", kind="choice",
        description="arrival cost: fixed (P or ρ, prior from the previous window's smoothed "
                    "estimate), ekf (weight from an EKF covariance recursion, smoothed prior "
                    "mean) or ekf_filtered (prior mean and weight carried by that EKF: the "
                    "Kalman filter for a linear model); see estimators/arrival.py")
    arrival_Q: MatrixSpec | None = setting(
        None, kind="covariance", dim="states", scale="log", definite="semidefinite",
        description="EKF arrival: process-noise covariance (required with arrival "
                    "ekf/ekf_filtered)")
    arrival_R: MatrixSpec | None = setting(
        None, kind="covariance", dim="outputs", scale="log", definite="positive",
        description="EKF arrival: measurement-noise covariance; default the inverse of Q")
    solver: Solver = setting(
        "ipopt", kind="choice",
        description="ipopt, sqp (sqpmethod), fatrop, or gn (compiled Gauss–Newton, the fast "
                    "path)")
    qpsol: Literal["qrqp", "hpipm"] = setting(
        "qrqp", kind="choice",
        description="QP solver of solver sqp: qrqp (dense active set) or hpipm "
                    "(OCP-structured; multiple shooting only)")
    hessian: Literal["exact", "gauss_newton"] = setting(
        "exact", kind="choice",
        description="ipopt/sqp: Hessian of the Lagrangian, exact (second derivatives through "
                    "the model, constraints included) or gauss_newton (2 JᵀWJ of the "
                    "least-squares residuals only: no second derivatives of the dynamics, "
                    "positive semidefinite; same solution, far cheaper iterations on models "
                    "with many RK4 sub-steps)")
    max_iter: int | None = setting(
        None, ge=1, le=10000, kind="count", range=(1, 200), scale="log",
        description="iteration limit; default 100 (ipopt, fatrop), 50 (sqp), 6 (gn: fewer "
                    "only once a step < tol)")
    tol: float = setting(1e-8, gt=0, kind="scalar", range=(1e-12, 1e-2), scale="log",
                         description="convergence tolerance (ipopt/sqp: solver tolerance; gn: "
                                     "scaled step size)")
    gn_accept_tol: float = setting(
        1e-3, gt=0, kind="scalar", range=(1e-8, 1.0), scale="log",
        description="gn: a sample whose last scaled step is above this is counted as failed")
    gn_damping: float = setting(
        1e-10, ge=0, kind="scalar", range=(1e-14, 1e-2), scale="log",
        description="gn: Levenberg–Marquardt damping relative to the largest scaled curvature")
    outlier_gate: float | None = setting(
        None, gt=0, kind="scalar", range=(1.0, 100.0), scale="log",
        description="outlier gate: a measurement channel whose squared innovation, normalised "
                    "by its predicted variance, exceeds this (a χ²(1) quantile, e.g. 10.8 ≈ "
                    "0.1 %) is treated as missing and the sample flagged OUTLIER; None = no "
                    "gate. Reads Q as R⁻¹.")
    bounds: bool = setting(True, kind="flag", description="enforce the model's state bounds")
    jit: bool = setting(True, kind="flag", advanced=True, description=(
        "gn: compile the per-sample step with the system C compiler (cached on disk; falls "
        "back to the CasADi VM without a compiler)"))

    @model_validator(mode="after")
    def _consistent(self) -> Config:
        if self.rho is not None and self.P is not None:
            raise ValueError("rho: give either rho or P, not both")
        if self.arrival != "fixed" and self.arrival_Q is None:
            raise ValueError("arrival_Q: required with arrival 'ekf' (process-noise covariance)")
        if self.solver == "gn" and self.process_weight is not None:
            raise ValueError("process_weight: not supported by solver 'gn' (exact dynamics "
                             "only); use solver 'ipopt', 'sqp' or 'fatrop'")
        if self.qpsol != "qrqp" and self.solver != "sqp":
            raise ValueError(f"qpsol: {self.qpsol!r} is the QP solver of solver 'sqp', not of "
                             f"{self.solver!r}")
        if self.structured and self.formulation != "multiple_shooting":
            which = "fatrop" if self.solver == "fatrop" else "sqp with qpsol 'hpipm'"
            raise ValueError(f"formulation: {which} needs the stage structure of "
                             "'multiple_shooting'; use it, or solver 'ipopt'/'sqp'/'gn' for "
                             "'single_shooting'")
        return self

    @property
    def structured(self) -> bool:
        """A solver that needs the window's stage (OCP) structure."""
        return self.solver == "fatrop" or (self.solver == "sqp" and self.qpsol == "hpipm")

    @property
    def iterations_limit(self) -> int:
        if self.max_iter is not None:
            return self.max_iter
        return {"ipopt": 100, "fatrop": 100, "sqp": 50, "gn": 6}[self.solver]


def _export_check(config: Mapping[str, Any], target: str) -> None:
    """Only the fixed-iteration Gauss–Newton step (exact dynamics) compiles to plain C."""
    solver = config.get("solver", "ipopt")
    if solver != "gn":
        raise ValueError(
            f"config.solver: MHE with solver {solver!r} cannot be exported: IPOPT and "
            "sqpmethod/qrqp solve with iterations of varying length on the heap and need "
            "CasADi's solver runtime; only solver 'gn' (a fixed-iteration Gauss-Newton "
            "step) compiles to plain C")
    if config.get("process_weight") is not None:
        raise ValueError(
            "config.process_weight: MHE with process-noise terms cannot be exported: the "
            "Gauss-Newton step (solver 'gn') supports exact dynamics only")


def _streams(config: Mapping[str, Any]) -> bool:
    # one NLP per sample is slow enough to watch; gn is one compiled call for the whole run
    return str(config.get("solver", "ipopt")) != "gn"


def _cost(model: Any, config: Any) -> float:
    # gn: one condensed window of N+1 slots per sample, ~nx² per slot; 0.2 µs × (N+1) × nx²
    # fits the bundled battery record (nx 5: measured ≈ 37 µs at N = 5, 0.1 ms at N = 20,
    # 0.4 ms at N = 80), so the quick-run rule sees a larger window cost more. NLPs ~10 ms
    # (benchmarks/results.md, EV and battery)
    if config.solver != "gn":
        return 1e-2
    nx = int(getattr(model, "nx", 1) or 1)
    return 0.2e-6 * (int(config.N) + 1) * nx * nx


CAPABILITIES = Capabilities(cost_per_sample_s=_cost, streams_live=_streams,
                            export_targets=("c",), export_check=_export_check,
                            bounded_fields={"N": "max_horizon"})



@dataclass
class Weights:
    """The config's weights as matrices sized for one model."""

    P0: np.ndarray  # arrival weight (fixed, or the EKF recursion's initial inverse covariance)
    Q: np.ndarray  # measurement weight
    W: np.ndarray | None  # process-noise weight
    Qa: np.ndarray | None  # EKF arrival process-noise covariance
    Ra: np.ndarray | None  # EKF arrival measurement-noise covariance
    R: np.ndarray  # Q⁻¹: the measurement-noise covariance the weights imply (x_std, gate)
    Qp: np.ndarray  # process-noise covariance of the gate's prediction (arrival_Q, W⁻¹ or 0)
    Wi: np.ndarray  # W⁻¹ (zeros for exact dynamics): the window covariance recursion

    @classmethod
    def resolve(cls, model: Model, cfg: Config) -> Weights:
        nx, nz = model.nx, model.nz
        if cfg.P is not None:
            P0 = as_matrix(cfg.P, nx, "P")
        else:
            P0 = as_matrix(1.0 if cfg.rho is None else cfg.rho, nx, "rho")
        Q = as_matrix(1.0 if cfg.Q is None else cfg.Q, nz, "Q")
        W = None if cfg.process_weight is None else as_matrix(cfg.process_weight, nx,
                                                              "process_weight")
        Qa = Ra = None
        if cfg.arrival != "fixed":
            Qa = as_matrix(cfg.arrival_Q, nx, "arrival_Q")
            Ra = (np.linalg.inv(Q) if cfg.arrival_R is None
                  else as_matrix(cfg.arrival_R, nz, "arrival_R"))
        R = np.linalg.inv(Q)
        Wi = np.zeros((nx, nx)) if W is None else np.linalg.inv(W)
        Qp = Qa if Qa is not None else Wi
        return cls(P0=P0, Q=Q, W=W, Qa=Qa, Ra=Ra, R=R, Qp=Qp, Wi=Wi)


def _check_dataset(model: Model, dataset: Any) -> tuple[np.ndarray, np.ndarray]:
    """U and Z in the model's order, selected by channel name (never by position)."""
    b = bind(model, dataset)
    return b.U, b.Z


def run(model: Model, dataset: Any, config: Config, x0: np.ndarray | None = None) -> Trace:
    """Run the moving-horizon estimator over a dataset; see the module docstring."""
    U, Z = _check_dataset(model, dataset)
    x_init = initial_state(model, dataset, config, x0)
    weights = Weights.resolve(model, config)
    if config.solver == "gn":
        from .mhe_gn import run_gn

        return run_gn(model, U, Z, config, weights, x_init)
    from .mhe_nlp import run_nlp

    return run_nlp(model, U, Z, config, weights, x_init)


def run_batch(model: Model, datasets: list[Any], config: Config,
              x0s: list[np.ndarray | None]) -> list[Trace]:
    """Monte Carlo: the ``gn`` path maps the compiled run over realisations of equal length."""
    if config.solver == "gn" and len({d.T for d in datasets}) == 1 and datasets:
        from .mhe_gn import run_gn_batch

        data = [_check_dataset(model, d) for d in datasets]
        inits = [initial_state(model, d, config, x) for d, x in zip(datasets, x0s, strict=True)]
        return run_gn_batch(model, data, config, Weights.resolve(model, config), inits)
    return [run(model, d, config, x0=x) for d, x in zip(datasets, x0s, strict=True)]
