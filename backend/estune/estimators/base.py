"""The estimator contract shared by every estimator.

``run(model, dataset, config, x0=None) -> Trace``: the same call for EKF, UKF, MHE, NNMHE and
the least-squares identifiers. A failing sample never raises: it is flagged in ``Trace.status``
and the run goes on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntFlag
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationInfo, field_validator

from .fields import setting

#: a covariance/weight given as a diagonal (list) or a full matrix (list of lists)
MatrixSpec = list[float] | list[list[float]]


class Status(IntFlag):
    """Per-sample flags in ``Trace.status`` (0 = all good)."""

    OK = 0
    CLIPPED = 1  # estimate was clipped to the state bounds
    NOT_PD = 2  # covariance lost positive definiteness and was repaired
    SINGULAR_S = 4  # innovation covariance singular: update skipped
    NONFINITE = 8  # NaN/Inf appeared: the sample fell back to the prediction
    SOLVER_FAILED = 16  # an optimiser did not converge (MHE/NMPC)
    MISSING_MEASUREMENT = 32  # z was NaN: update skipped
    OUTLIER = 64  # a measurement channel failed the outlier gate: treated as missing (MHE)


class EstimatorConfig(BaseModel):
    """Base of every estimator config. ``estimator`` is the registry name."""

    model_config = ConfigDict(extra="forbid")
    estimator: str
    x0: list[float] | None = setting(
        None, kind="vector", dim="states",
        description="initial estimate; None = the dataset's first true state, else the "
                    "model's nominal state")

    @field_validator("*")
    @classmethod
    def _definite(cls, v: Any, info: ValidationInfo) -> Any:
        """Every covariance and weight is checked as its ``x-definite`` declares."""
        field_name = info.field_name or ""
        extra = cls.model_fields[field_name].json_schema_extra if field_name in \
            cls.model_fields else None
        definite = extra.get("x-definite") if isinstance(extra, dict) else None
        return check_definite(v, field_name, definite) if isinstance(definite, str) else v


def check_definite(value: Any, name: str, definite: str) -> Any:
    """A covariance or weight as declared (``fields.DEFINITENESS``): a scalar or diagonal > 0
    (``positive``) or >= 0 (``semidefinite``), a full matrix symmetric and positive (semi-)
    definite; a scalar comes back as a float."""
    if value is None:
        return value
    strict = definite == "positive"
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not math.isfinite(value) or (value <= 0 if strict else value < 0):
            raise ValueError(f"{name}: must be finite and {'positive' if strict else '>= 0'}")
        return float(value)
    return check_psd_spec(value, name, strict=strict)


def as_matrix(spec: MatrixSpec | float | None, n: int, field_name: str) -> np.ndarray:
    """Turn a diagonal, a full matrix or a scalar into an n×n array, with a clear error."""
    if spec is None:
        raise ValueError(f"{field_name}: required")
    a = np.asarray(spec, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.ndim == 1:
        if a.size != n:
            raise ValueError(f"{field_name}: diagonal has {a.size} entries, expected {n}")
        a = np.diag(a)
    if a.shape != (n, n):
        raise ValueError(f"{field_name}: matrix has shape {a.shape}, expected ({n}, {n})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{field_name}: contains NaN or Inf")
    return a


def check_psd_spec(v: Any, field_name: str, strict: bool = True) -> Any:
    """Validate a MatrixSpec shape-independently: symmetric and positive (semi-)definite."""
    if v is None:
        return v
    a = np.asarray(v, dtype=float)
    if a.ndim == 1:
        bad = a <= 0 if strict else a < 0
        if np.any(bad) or not np.all(np.isfinite(a)):
            rel = "positive" if strict else "non-negative"
            raise ValueError(f"{field_name}: diagonal entries must be finite and {rel}")
    elif a.ndim == 2:
        if a.shape[0] != a.shape[1]:
            raise ValueError(f"{field_name}: matrix must be square")
        if not np.allclose(a, a.T, rtol=1e-10, atol=1e-14):
            raise ValueError(f"{field_name}: matrix must be symmetric")
        w = np.linalg.eigvalsh(a)
        if (strict and w.min() <= 0) or w.min() < -1e-12 * max(1.0, abs(w).max()):
            raise ValueError(f"{field_name}: matrix must be positive definite")
    else:
        raise ValueError(f"{field_name}: give a diagonal list or a square matrix")
    return v


class KalmanConfig(EstimatorConfig):
    """Shared settings of the Kalman-type filters."""

    P0: MatrixSpec = setting(kind="covariance", dim="states", scale="log", definite="positive",
                             description="initial state covariance (diagonal or full matrix)")
    Q: MatrixSpec = setting(kind="covariance", dim="states", scale="log",
                            definite="semidefinite",
                            description="process-noise covariance per step (diagonal or full)")
    R: MatrixSpec = setting(kind="covariance", dim="outputs", scale="log", definite="positive",
                            description="measurement-noise covariance (diagonal or full)")
    clip_to_bounds: bool = setting(True, kind="flag", advanced=True,
                                   description="clip the estimates to the model's state bounds")
    covariance_update: str = setting(
        "joseph", kind="choice", advanced=True,
        description="covariance update: 'joseph' (default, robust) or 'symmetrised' simple form")
    jit: bool = setting(True, kind="flag", advanced=True, description=(
        "compile the looped filter with the system C compiler (falls back to the VM without "
        "one)"))

    @field_validator("covariance_update")
    @classmethod
    def _cov(cls, v: str) -> str:
        if v not in ("joseph", "symmetrised"):
            raise ValueError("covariance_update: must be 'joseph' or 'symmetrised'")
        return v


@dataclass
class Trace:
    """What every estimator returns for one run over a dataset of T samples."""

    estimator: str
    state_names: list[str]
    x_hat: np.ndarray  # (T, nx) updated estimates
    #: per-sample standard deviations of the estimate (T, nx), when the estimator has them
    x_std: np.ndarray | None = None
    innovations: np.ndarray | None = None  # (T, nz) z - h(x_pred)
    nis: np.ndarray | None = None  # (T,) normalised innovation squared
    residuals: np.ndarray | None = None  # (T, nz) z - h(x_hat)
    status: np.ndarray | None = None  # (T,) Status flags
    iterations: np.ndarray | None = None  # (T,) solver iterations (optimisers)
    sample_time_s: np.ndarray | None = None  # (T,) wall time per sample where measured
    time_per_sample_s: float = float("nan")  # mean wall time per sample, setup excluded
    setup_s: float = 0.0  # one-time build/compile time
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status is None:
            self.status = np.zeros(len(self.x_hat), dtype=np.int64)

    @property
    def T(self) -> int:
        return int(self.x_hat.shape[0])

    @property
    def failed_samples(self) -> int:
        assert self.status is not None
        return int(np.count_nonzero(self.status & ~int(Status.CLIPPED)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (no big arrays)."""
        assert self.status is not None
        return {
            "estimator": self.estimator,
            "samples": self.T,
            "time_per_sample_s": self.time_per_sample_s,
            "setup_s": self.setup_s,
            "failed_samples": self.failed_samples,
            "status_counts": {f.name: int(np.count_nonzero(self.status & f))
                              for f in Status if f and f.name},
        }


def initial_state(model: Any, dataset: Any, config: EstimatorConfig,
                  x0: np.ndarray | None = None) -> np.ndarray:
    """x0 argument > config.x0 > dataset truth at t0 > model nominal state."""
    if x0 is not None:
        out = np.asarray(x0, dtype=float)
    elif config.x0 is not None:
        out = np.asarray(config.x0, dtype=float)
    else:
        truth = _truth_x0(model, dataset) if getattr(dataset, "X", None) is not None else None
        out = model.x_nominal if truth is None else truth
    if out.shape != (model.nx,):
        raise ValueError(f"x0: expected {model.nx} values, got {out.size}")
    return out


def _truth_x0(model: Any, dataset: Any) -> np.ndarray | None:
    """The truth at t0 in state order (by name); None when the dataset has truth for no
    model state. Partial truth cannot start a filter: the caller must give x0."""
    from estune.data.binding import bind

    b = bind(model, dataset)
    if b.X is None:
        return None
    if len(b.truth_states) < model.nx:
        lacking = [n for n in model.state_names() if n not in b.truth_states]
        raise ValueError(f"x0: dataset {dataset.name!r} has no truth for states {lacking} "
                         "to start from; give x0")
    return np.array(b.X[0], dtype=float)
