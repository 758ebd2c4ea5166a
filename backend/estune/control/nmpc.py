"""Nonlinear MPC by multiple shooting (SPEC §3).

Over a horizon of N samples of the controller's own sampling time ``Ts`` it minimises

    Σ_k ‖z_{k+1} − r_k‖²_Q + ‖u_k − u_r,k‖²_R + ‖u_k − u_{k−1}‖²_S  (+ ‖z_N − r_{N−1}‖²_{Q_N})

with z_{k+1} = h(x_{k+1}, u_k) the tracked outputs, the dynamics x_{k+1} = F(x_k, u_k) as
equality constraints (multiple shooting: every predicted state is a decision variable), box
bounds on inputs and states and optional path constraints lb ≤ c(x_{k+1}, u_k) ≤ ub. The
NLP is built once; the initial state, the reference trajectory, the input reference and the
previous input (u_{−1} of the Δu term) are its parameters, so each call is one solve. The
first input is applied (receding horizon); the previous solution, shifted by one sample,
is the initial guess of the next solve (warm start).

Solvers: ``ipopt`` (interior point, robust) or ``sqpmethod`` with the ``qrqp`` QP solver
(exact-Hessian SQP, the fast path for small problems that start near the solution), or
``sqp_rti``: the real-time iteration (Diehl et al. 2002) — one Gauss–Newton SQP step per
sample (sqpmethod, one QP with qrqp, Hessian 2 JᵀWJ of the least-squares cost, no second
derivatives of the model) from the shifted previous solution and multipliers; the QP's answer
is applied whether or not the NLP has converged, the next samples keep iterating.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from estune.estimators.base import as_matrix, check_psd_spec

MatrixOrScalar = float | list[float] | list[list[float]]


def weight_matrix(spec: MatrixOrScalar | None, n: int, field_name: str) -> np.ndarray:
    """A scalar (times identity), a diagonal list or a full symmetric PSD matrix as n×n."""
    if spec is None:
        return np.zeros((n, n))
    a = as_matrix(spec, n, field_name)
    check_psd_spec(a, field_name, strict=False)
    return a


class NMPCConfig(BaseModel):
    """Settings of one NMPC controller (weights are scalars, diagonals or full matrices)."""

    model_config = ConfigDict(extra="forbid")

    N: int = Field(default=10, ge=1, le=500, description="prediction horizon [samples]")
    Ts: float | None = Field(default=None, gt=0,
                             description="controller sampling time [s] (None: the model's Ts)")
    Q: MatrixOrScalar = Field(default=1.0, description="weight of the output tracking error")
    R: MatrixOrScalar = Field(default=0.0, description="weight of u − u_r")
    S: MatrixOrScalar = Field(default=0.0, description="weight of the input increment Δu")
    Q_N: MatrixOrScalar | None = Field(
        default=None, description="extra weight on the last predicted output (terminal cost)")
    solver: Literal["ipopt", "sqpmethod", "sqp_rti"] = Field(
        default="ipopt", description="ipopt, sqpmethod with qrqp (fast path), or sqp_rti "
                                     "(one Gauss–Newton SQP step per sample, real time)")
    max_iter: int = Field(default=100, ge=1, le=10000)
    tol: float = Field(default=1e-8, gt=0, description="solver tolerance")
    warm_start: bool = Field(default=True,
                             description="start from the shifted previous solution")
    u_lower: list[float] | None = Field(default=None,
                                    description="input lower bounds (None: model's)")
    u_upper: list[float] | None = Field(default=None,
                                    description="input upper bounds (None: model's)")
    x_lower: list[float] | None = Field(default=None,
                                    description="state lower bounds (None: model's)")
    x_upper: list[float] | None = Field(default=None,
                                    description="state upper bounds (None: model's)")

    @field_validator("Q", "R", "S", "Q_N")
    @classmethod
    def _finite(cls, v: Any, info: Any) -> Any:
        if v is None:
            return v
        a = np.asarray(v, dtype=float)
        if a.ndim > 2 or not np.all(np.isfinite(a)):
            raise ValueError(f"{info.field_name}: give a finite scalar, diagonal or matrix")
        if a.ndim < 2 and np.any(a < 0):
            raise ValueError(f"{info.field_name}: weights must be >= 0")
        return v


@dataclass
class NMPCSolution:
    """One solve: the applied input, the predicted trajectories and solver statistics."""

    u0: np.ndarray
    U: np.ndarray  # (N, nu)
    X: np.ndarray  # (N+1, nx)
    success: bool
    status: str
    iterations: int
    solve_s: float
    cost: float
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class PathConstraint:
    """``lower ≤ c(x, u) ≤ upper`` at every predicted sample (x_{k+1}, u_k)."""

    c: ca.Function
    lower: np.ndarray
    upper: np.ndarray


class NMPC:
    """Multiple-shooting NMPC on a discrete transition ``F(x, u) -> x+`` and an output map
    ``h(x, u) -> z`` (both CasADi functions; ``F`` must use the controller's ``Ts``)."""

    def __init__(self, F: ca.Function, h: ca.Function, config: NMPCConfig, *,
                 u_lower: np.ndarray, u_upper: np.ndarray,
                 x_lower: np.ndarray, x_upper: np.ndarray,
                 constraints: list[PathConstraint] | None = None,
                 Ts: float | None = None) -> None:
        self.config = config
        self.Ts = config.Ts if config.Ts is not None else Ts
        nx, nu = F.size1_in(0), F.size1_in(1)
        nz = h.size1_out(0)
        self.nx, self.nu, self.nz, self.N = nx, nu, nz, config.N
        self.Q = weight_matrix(config.Q, nz, "Q")
        self.R = weight_matrix(config.R, nu, "R")
        self.S = weight_matrix(config.S, nu, "S")
        self.Q_N = weight_matrix(config.Q_N, nz, "Q_N")
        self.u_lower = _vec(config.u_lower, u_lower, nu, "u_lower")
        self.u_upper = _vec(config.u_upper, u_upper, nu, "u_upper")
        self.x_lower = _vec(config.x_lower, x_lower, nx, "x_lower")
        self.x_upper = _vec(config.x_upper, x_upper, nx, "x_upper")
        for name, lo, hi in (("u", self.u_lower, self.u_upper), ("x", self.x_lower,
                                                                  self.x_upper)):
            if np.any(lo > hi):
                raise ValueError(f"{name}_lower: must not exceed {name}_upper")
        self.constraints = constraints or []
        self._build(F, h)
        self._w0: np.ndarray | None = None
        self._lam_x: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None

    # ---- construction ----------------------------------------------------------------------
    def _build(self, F: ca.Function, h: ca.Function) -> None:
        nx, nu, nz, N = self.nx, self.nu, self.nz, self.N
        # decision vector interleaved [x0, u0, x1, u1, ..., x_{N-1}, u_{N-1}, x_N]: banded KKT
        w = ca.SX.sym("w", (N + 1) * nx + N * nu)
        Xs = [w[k * (nx + nu): k * (nx + nu) + nx] for k in range(N + 1)]
        Us = [w[k * (nx + nu) + nx: (k + 1) * (nx + nu)] for k in range(N)]
        p_x0 = ca.SX.sym("x0", nx)
        p_r = ca.SX.sym("r", nz, N)
        p_ur = ca.SX.sym("ur", nu, N)
        p_uprev = ca.SX.sym("uprev", nu)
        Q, R, S, QN = (ca.DM(m) for m in (self.Q, self.R, self.S, self.Q_N))
        J = ca.SX(0)
        terms: list[tuple[ca.SX, Any]] = []  # (residual, weight): the Gauss–Newton Hessian
        g: list[ca.SX] = [Xs[0] - p_x0]
        lbg: list[np.ndarray] = [np.zeros(nx)]
        ubg: list[np.ndarray] = [np.zeros(nx)]
        u_last = p_uprev
        for k in range(N):
            xn = Xs[k + 1]
            g.append(xn - F(Xs[k], Us[k]))
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
            for pc in self.constraints:
                g.append(pc.c(xn, Us[k]))
                lbg.append(pc.lower)
                ubg.append(pc.upper)
            e = h(xn, Us[k]) - p_r[:, k]
            du = Us[k] - u_last
            eu = Us[k] - p_ur[:, k]
            J += ca.bilin(Q, e, e) + ca.bilin(R, eu, eu) + ca.bilin(S, du, du)
            terms += [(e, Q), (eu, R), (du, S)]
            if k == N - 1:
                J += ca.bilin(QN, e, e)
                terms.append((e, QN))
            u_last = Us[k]
        p = ca.vertcat(p_x0, ca.vec(p_r), ca.vec(p_ur), p_uprev)
        nlp = {"x": w, "f": J, "g": ca.vertcat(*g), "p": p}
        c = self.config
        if c.solver == "ipopt":
            opts: dict[str, Any] = {
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": c.max_iter, "ipopt.tol": c.tol,
                "ipopt.acceptable_tol": max(c.tol, 1e-6),
                "error_on_fail": False}
            if c.warm_start:
                opts["ipopt.warm_start_init_point"] = "yes"
                opts["ipopt.mu_init"] = 1e-3
                opts["ipopt.warm_start_bound_push"] = 1e-8
                opts["ipopt.warm_start_mult_bound_push"] = 1e-8
        else:
            opts = {"qpsol": "qrqp", "print_header": False, "print_iteration": False,
                    "print_status": False, "print_time": False, "max_iter": c.max_iter,
                    "tol_pr": c.tol, "tol_du": c.tol, "error_on_fail": False,
                    "qpsol_options": {"print_iter": False, "print_header": False,
                                      "print_info": False, "error_on_fail": False}}
        if c.solver == "sqp_rti":
            from estune.estimators.mhe_nlp import gauss_newton_hessian

            opts["max_iter"] = 1
            opts["hess_lag"] = gauss_newton_hessian(w, p, nlp["g"], 2.0, terms,
                                                    triangle=False)
        self.solver = ca.nlpsol("nmpc", "ipopt" if c.solver == "ipopt" else "sqpmethod",
                                nlp, opts)
        self.lbg = np.concatenate(lbg)
        self.ubg = np.concatenate(ubg)
        lbx = np.concatenate([np.concatenate([self.x_lower, self.u_lower])] * N
                             + [self.x_lower])
        ubx = np.concatenate([np.concatenate([self.x_upper, self.u_upper])] * N
                             + [self.x_upper])
        self.lbw, self.ubw = lbx, ubx
        self.nw = w.numel()

    @classmethod
    def from_model(cls, model: Any, config: NMPCConfig, outputs: list[str] | None = None,
                   constraints: list[PathConstraint] | None = None) -> NMPC:
        """An NMPC on a registered model: ``outputs`` names the tracked states (default all);
        the model is re-discretised at the controller's ``Ts`` when it differs."""
        from estune.models import get_model

        Ts = config.Ts if config.Ts is not None else model.Ts
        if Ts != model.Ts:
            sub = max(1, int(np.ceil(model.substeps * Ts / model.Ts)))
            model = get_model(model.name, model.p.model_dump(), Ts=Ts, substeps=sub)
        x, u = model.symbols
        names = outputs or model.state_names()
        z = ca.vertcat(*[x[model.state_index(n)] for n in names])
        h = ca.Function("h", [x, u], [z])
        lo = np.array([v.lower for v in model.inputs])
        hi = np.array([v.upper for v in model.inputs])
        return cls(model.F, h, config, u_lower=lo, u_upper=hi, x_lower=model.x_lower,
                   x_upper=model.x_upper, constraints=constraints, Ts=Ts)

    # ---- solving ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the warm start."""
        self._w0 = self._lam_x = self._lam_g = None

    def _initial_guess(self, x0: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        nx, nu, N = self.nx, self.nu, self.N
        if self._w0 is not None and self.config.warm_start:
            w = self._w0
            # shift one stage: drop (x0, u0), repeat the last (u, x) pair
            return np.concatenate([w[nx + nu:], w[-(nu + nx):]])
        u = np.clip(u_prev, self.u_lower, self.u_upper)
        x = np.clip(x0, self.x_lower, self.x_upper)
        return np.concatenate([np.concatenate([x, u])] * N + [x])

    def solve(self, x0: np.ndarray, r: np.ndarray, u_prev: np.ndarray | None = None,
              u_ref: np.ndarray | None = None) -> NMPCSolution:
        """Solve for the current state ``x0`` and references ``r`` (N×nz, or one row held over
        the horizon; row k is the reference of z_{k+1}). Never raises for solver failure:
        ``success`` is False and the input is still the solver's last iterate."""
        nx, nu, nz, N = self.nx, self.nu, self.nz, self.N
        x0 = np.asarray(x0, dtype=float).reshape(nx)
        R = np.broadcast_to(np.asarray(r, dtype=float).reshape(-1, nz), (N, nz)) \
            if np.asarray(r).size in (nz, N * nz) else None
        if R is None:
            raise ValueError(f"r: expected {nz} or {N}×{nz} values, got {np.asarray(r).shape}")
        up = np.zeros(nu) if u_prev is None else np.asarray(u_prev, float).reshape(nu)
        UR = np.zeros((N, nu)) if u_ref is None else np.broadcast_to(
            np.asarray(u_ref, float).reshape(-1, nu), (N, nu))
        # row-major ravel of (N, nz) = column-major vec of the nz×N parameter
        p = np.concatenate([x0, R.ravel(), UR.ravel(), up])
        args: dict[str, Any] = {"x0": self._initial_guess(x0, up), "p": p,
                                "lbx": self.lbw, "ubx": self.ubw,
                                "lbg": self.lbg, "ubg": self.ubg}
        if self.config.warm_start and self._lam_x is not None:
            args["lam_x0"] = self._lam_x
            args["lam_g0"] = self._lam_g
        t0 = time.perf_counter()
        sol = self.solver(**args)
        dt = time.perf_counter() - t0
        st = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(w)))
        if self.config.solver == "sqp_rti":  # one step by design: a solved QP is the answer
            ok = bool(np.all(np.isfinite(w))) and st.get("return_status") in (
                "Maximum_Iterations_Exceeded", "Solve_Succeeded")
        if np.all(np.isfinite(w)):
            self._w0 = w
            self._lam_x = np.asarray(sol["lam_x"]).ravel()
            self._lam_g = np.asarray(sol["lam_g"]).ravel()
        else:
            self.reset()
        blk = w[:N * (nx + nu)].reshape(N, nx + nu)
        X = np.vstack([blk[:, :nx], w[-nx:][None, :]])
        U = blk[:, nx:].copy()
        iters = int(st.get("iter_count", 0))
        return NMPCSolution(u0=U[0].copy(), U=U, X=X, success=ok,
                            status=str(st.get("return_status", "")), iterations=iters,
                            solve_s=dt, cost=float(sol["f"]))


def _vec(override: list[float] | None, default: np.ndarray, n: int, name: str) -> np.ndarray:
    a = np.asarray(override if override is not None else default, dtype=float).ravel()
    if a.size != n:
        raise ValueError(f"{name}: expected {n} values, got {a.size}")
    if np.any(np.isnan(a)):
        raise ValueError(f"{name}: contains NaN")
    return a


def plant_steps_per_update(Ts: float, plant_Ts: float, field: str) -> int:
    """Plant samples per controller update; a ValueError naming ``field`` unless the
    controller's ``Ts`` is a whole multiple of the plant's."""
    ratio = Ts / plant_Ts
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"{field}: {Ts:g} s must be a whole multiple of the plant's "
                         f"{plant_Ts:g} s")
    return int(round(ratio))


class NMPCController:
    """Closed-loop wrapper: solves every ``every`` plant samples (the NMPC's ``Ts`` over the
    plant's) with the reference previewed over the horizon, and holds the first input.

    ``reference(t) -> (len(t), nz)`` gives the tracked outputs' references at times t;
    ``u_ref`` is a constant input reference (the R term)."""

    def __init__(self, mpc: NMPC, reference: Any, plant_Ts: float,
                 u_ref: np.ndarray | None = None) -> None:
        if mpc.Ts is None:
            raise ValueError("Ts: the NMPC needs a sampling time")
        self.mpc, self.reference = mpc, reference
        self.every = plant_steps_per_update(mpc.Ts, plant_Ts, "Ts")
        self.u_ref = u_ref
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        self.u = np.zeros(self.mpc.nu)
        self.last: NMPCSolution | None = None

    def __call__(self, k: int, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        sig: dict[str, float] = {}
        if k % self.every == 0:
            Ts = float(self.mpc.Ts)  # type: ignore[arg-type]
            r = self.reference(t + Ts * np.arange(1, self.mpc.N + 1))
            sol = self.mpc.solve(x, r, u_prev=self.u, u_ref=self.u_ref)
            self.last = sol
            if np.all(np.isfinite(sol.u0)):
                self.u = np.clip(sol.u0, self.mpc.u_lower, self.mpc.u_upper)
            sig = {"mpc_s": sol.solve_s, "mpc_ok": float(sol.success),
                   "mpc_iter": float(sol.iterations)}
        return self.u.copy(), sig
