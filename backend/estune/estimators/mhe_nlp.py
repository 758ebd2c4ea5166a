"""MHE through CasADi nlpsol (IPOPT, sqpmethod with qrqp or HPIPM, FATROP): one NLP per run,
window data as parameters, one solver call per sample.

Decision variables are scaled by the states' nominal values. Multiple shooting: all window
states (and process-noise terms) are variables, the dynamics are equality constraints, the
bounds are variable bounds. Single shooting: the first window state (and the noise terms),
the others propagated; finite bounds become inequality constraints on the propagated states.

The structure-exploiting solvers (FATROP, sqpmethod+HPIPM) detect the window's stages from
the layout: variables ordered per stage ``[x_0, w_0, x_1, w_1, …, x_N]`` (the process-noise
terms ``w_s`` are the stage "controls"), one gap per stage in the same order and nothing
else in ``g``. The gap signs differ: FATROP wants ``x_{s+1} − F(x_s, w_s)``, HPIPM's QP
``F(x_s, w_s) − x_{s+1}`` (``A x + B u − I x⁺``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..models.base import Model
from . import live
from .arrival import window_prior
from .base import Status, Trace
from .mhe_problem import ModelFunctions, WindowSymbols, measurement_error, transition, window_rows
from .mhe_trace import finish_trace
from .mhe_uncertainty import gate_function, mask_sample, std_of, window_covariance

if TYPE_CHECKING:
    from .mhe import Config, Weights


@dataclass
class NLP:
    solver: ca.Function
    traj: ca.Function  # (w, p) -> X (nx×(N+1))
    guess: ca.Function  # X (nx×(N+1)) -> w0
    cost: ca.Function  # (w, p) -> unscaled window cost
    prior: ca.Function  # (X_prev, Pi, row, x0, P0, xa) -> (X_guess, x_bar, P, Pi_next)
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


def _solver_options(cfg: Config, n_gaps: int) -> dict[str, Any]:
    # no JIT here: CasADi's nlpsol JIT writes its sources into the working directory; the
    # compiled fast path is solver "gn"
    common: dict[str, Any] = {}
    if cfg.solver == "fatrop":
        return {**common, "print_time": False, "structure_detection": "auto",
                "equality": [True] * n_gaps,
                # (FATROP rejects IPOPT's acceptable_tol: the solve raises)
                "fatrop": {"print_level": 0, "max_iter": cfg.iterations_limit, "tol": cfg.tol}}
    if cfg.solver == "sqp" and cfg.qpsol == "hpipm":
        # HPIPM's interior point needs a convex QP (the exact Lagrangian Hessian is not: the
        # flat directions of a weak arrival weight go indefinite) and tighter QP residuals
        # than its defaults, else the SQP cannot reach tol (battery: 120 ms/sample, 40 %
        # failed windows without both; 2 ms and the IPOPT solution to 1e-10 with them)
        res = {k: 1e-10 for k in ("res_g_max", "res_b_max", "res_d_max", "res_m_max")}
        return {**common, "qpsol": "hpipm", "print_header": False, "print_iteration": False,
                "print_status": False, "print_time": False, "error_on_fail": False,
                "max_iter": cfg.iterations_limit, "tol_pr": cfg.tol, "tol_du": cfg.tol,
                "convexify_strategy": "eigen-clip",
                "qpsol_options": {"error_on_fail": False,
                                  "hpipm": {"mode": "robust", "iter_max": 100, **res}}}
    if cfg.solver == "ipopt":
        return {**common, "print_time": False, "ipopt": {
            "print_level": 0, "sb": "yes", "max_iter": cfg.iterations_limit, "tol": cfg.tol,
            "acceptable_tol": max(cfg.tol, 1e-6)}}
    return {**common, "qpsol": "qrqp", "print_header": False, "print_iteration": False,
            "print_status": False, "print_time": False, "error_on_fail": False,
            "max_iter": cfg.iterations_limit, "tol_pr": cfg.tol, "tol_du": cfg.tol,
            "qpsol_options": {"print_iter": False, "print_header": False,
                              "error_on_fail": False}}


def build_nlp(fns: ModelFunctions, cfg: Config, w: Weights) -> NLP:
    """Build the window NLP once for this model, config and weights."""
    nx, N = fns.nx, cfg.N
    win = WindowSymbols(N, nx, fns.nu, fns.nz)
    x_bar = ca.SX.sym("x_bar", nx)
    Pm = ca.SX.sym("P", nx, nx)
    # 1 / cost of the warm start: makes the solver tolerances relative to the window's cost
    fscale = ca.SX.sym("fscale")
    p = ca.vertcat(x_bar, ca.vec(Pm), win.vec, fscale)
    D = ca.diag(fns.d)
    noise = w.W is not None
    Wn_s = ca.SX.sym("wn", nx, N) if noise else None
    Wn = D @ Wn_s if Wn_s is not None else None
    lo = np.where(np.isfinite(fns.lower), fns.lower, -np.inf) if cfg.bounds else \
        np.full(nx, -np.inf)
    hi = np.where(np.isfinite(fns.upper), fns.upper, np.inf) if cfg.bounds else \
        np.full(nx, np.inf)
    g: list[ca.SX] = []
    lbg: list[np.ndarray] = []
    ubg: list[np.ndarray] = []
    staged = cfg.structured and Wn_s is not None
    if cfg.formulation == "multiple_shooting":
        Xs = ca.SX.sym("X", nx, N + 1)
        X = D @ Xs
        # hpipm's QP wants F(x, u) − x⁺ gaps; FATROP (and the others) x⁺ − F(x, u)
        sign = -1.0 if cfg.solver == "sqp" and cfg.qpsol == "hpipm" else 1.0
        for s in range(N):
            nxt = transition(fns, X[:, s], win.U[:, s], win.act[s])
            if Wn is not None:
                nxt = nxt + win.act[s] * Wn[:, s]
            g.append(sign * (X[:, s + 1] - nxt) / fns.d)
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
        if staged and Wn_s is not None:
            # stage order [x_0, w_0, x_1, w_1, …, x_N]: the noise terms are the controls
            dec = [v for s in range(N) for v in (Xs[:, s], Wn_s[:, s])] + [Xs[:, N]]
            big = np.full(nx, np.inf)
            lbx = [v for _ in range(N) for v in (lo / fns.d, -big)] + [lo / fns.d]
            ubx = [v for _ in range(N) for v in (hi / fns.d, big)] + [hi / fns.d]
        else:
            dec = [ca.vec(Xs)]
            lbx = [np.tile(lo / fns.d, N + 1)]
            ubx = [np.tile(hi / fns.d, N + 1)]
    else:
        x0s = ca.SX.sym("x0", nx)
        cols = [D @ x0s]
        for s in range(N):
            nxt = transition(fns, cols[-1], win.U[:, s], win.act[s])
            if Wn is not None:
                nxt = nxt + win.act[s] * Wn[:, s]
            cols.append(nxt)
        X = ca.horzcat(*cols)
        dec = [x0s]
        lbx = [lo / fns.d]
        ubx = [hi / fns.d]
        finite = np.isfinite(lo) | np.isfinite(hi)
        if np.any(finite):
            idx = np.flatnonzero(finite)
            for s in range(1, N + 1):
                g.append(X[idx, s] / fns.d[idx])
                lbg.append(lo[idx] / fns.d[idx])
                ubg.append(hi[idx] / fns.d[idx])
    if Wn_s is not None and not staged:
        dec.append(ca.vec(Wn_s))
        lbx.append(np.full(nx * N, -np.inf))
        ubx.append(np.full(nx * N, np.inf))
    dx = X[:, 0] - x_bar
    J = ca.bilin(Pm, dx, dx)
    # the least-squares terms (residual, weight) for a Gauss–Newton Hessian
    terms: list[tuple[ca.SX, Any]] = [(dx, Pm)]
    for s in range(N + 1):
        e = measurement_error(fns, X[:, s], s, win)
        J += ca.bilin(ca.DM(w.Q), e, e)
        terms.append((e, ca.DM(w.Q)))
    if Wn is not None and w.W is not None:
        for s in range(N):
            J += ca.bilin(ca.DM(w.W), Wn[:, s], Wn[:, s])
            terms.append((Wn[:, s], ca.DM(w.W)))
    wdec = ca.vertcat(*dec)
    nlp = {"x": wdec, "p": p, "f": fscale * J, "g": ca.vertcat(*g) if g else ca.SX(0, 1)}
    plugin = {"ipopt": "ipopt", "fatrop": "fatrop", "sqp": "sqpmethod"}[cfg.solver]
    opts = _solver_options(cfg, int(nlp["g"].numel()))
    if cfg.hessian == "gauss_newton" and cfg.solver in ("ipopt", "sqp"):
        opts["hess_lag"] = gauss_newton_hessian(wdec, p, nlp["g"], fscale * 2, terms,
                                                triangle=cfg.solver == "ipopt")
        if cfg.solver == "sqp":
            opts.pop("convexify_strategy", None)  # positive semidefinite already
    solver = ca.nlpsol("mhe", plugin, nlp, opts)
    traj = ca.Function("traj", [wdec, p], [X])
    cost = ca.Function("cost", [wdec, p], [J])
    Xg = ca.SX.sym("Xg", nx, N + 1)
    Xgs = Xg / ca.repmat(ca.DM(fns.d), 1, N + 1)
    if staged:
        guess_parts = [v for s in range(N) for v in (Xgs[:, s], ca.SX.zeros(nx))] \
            + [Xgs[:, N]]
    else:
        guess_parts = [ca.vec(Xgs)] if cfg.formulation == "multiple_shooting" \
            else [Xg[:, 0] / fns.d]
        if noise:
            guess_parts.append(ca.SX.zeros(nx * N))
    guess = ca.Function("guess", [Xg], [ca.vertcat(*guess_parts)])
    prior = prior_function(fns, win, cfg, w)
    return NLP(solver=solver, traj=traj, guess=guess, prior=prior, cost=cost,
               lbx=np.concatenate(lbx), ubx=np.concatenate(ubx),
               lbg=np.concatenate(lbg) if lbg else np.zeros(0),
               ubg=np.concatenate(ubg) if ubg else np.zeros(0))


def gauss_newton_hessian(x: ca.SX, p: ca.SX, g: ca.SX, scale: ca.SX | float,
                         terms: list[tuple[ca.SX, Any]], triangle: bool) -> ca.Function:
    """The Gauss–Newton Lagrangian Hessian of ``f = scale/2 · Σ rᵢᵀ Wᵢ rᵢ``:
    ``σ · scale · Σ Jᵢᵀ Wᵢ Jᵢ`` (``Jᵢ = ∂rᵢ/∂x``), as nlpsol's ``hess_lag`` Function
    ``(x, p, lam_f, lam_g) -> H``. The constraints' second derivatives (the RK4 sub-steps of
    the dynamics) and the residuals' own are left out: only first derivatives of the model
    are evaluated, and H is positive semidefinite. ``triangle``: the upper triangle (IPOPT),
    else the full symmetric matrix (sqpmethod)."""
    sigma = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.numel())
    H = ca.SX(x.numel(), x.numel())
    for r, W in terms:
        Jr = ca.jacobian(r, x)
        H += Jr.T @ (W @ Jr)
    H = sigma * scale * H
    H = ca.triu(H) if triangle else 0.5 * (H + H.T)
    return ca.Function("mhe_hess_gn", [x, p, sigma, lam_g], [H],
                       ["x", "p", "lam_f", "lam_g"], ["hess"], {"cse": True})


def prior_function(fns: ModelFunctions, win: WindowSymbols, cfg: Config,
                   w: Weights) -> ca.Function:
    nx, N = fns.nx, win.N
    X_prev = ca.SX.sym("X_prev", nx, N + 1)
    Pi = ca.SX.sym("Pi", nx, nx)
    x0 = ca.SX.sym("x0", nx)
    P0 = ca.SX.sym("P0", nx, nx)
    xa = ca.SX.sym("xa", nx)
    out = window_prior(fns, win, X_prev, Pi, x0, P0, cfg.arrival != "fixed", w.Qa, w.Ra, xa,
                       smoothed_mean=cfg.arrival != "ekf_filtered")
    return ca.Function("prior", [X_prev, Pi, win.vec, x0, P0, xa], list(out))


def _stats(solver: ca.Function) -> dict[str, Any]:
    """Solver statistics; sqpmethod can throw after an aborted solve."""
    try:
        return dict(solver.stats())
    except Exception:  # noqa: BLE001 - any failure here means "no stats"
        return {}


def run_nlp(model: Model, U: np.ndarray, Z: np.ndarray, cfg: Config, w: Weights,
            x0: np.ndarray) -> Trace:
    t_setup = time.perf_counter()
    fns = ModelFunctions(model)
    nlp = build_nlp(fns, cfg, w)
    rows = window_rows(U, Z, cfg.N)
    T, nx, N = U.shape[0], model.nx, cfg.N
    nu, nz = model.nu, model.nz
    gate_fn = gate_function(fns)
    cov_fn = window_covariance(fns, N)
    gate = np.inf if cfg.outlier_gate is None else cfg.outlier_gate
    # offsets in a window row (mhe_problem): slot N's z and mask, slot N−1's u and activity
    o_z, o_m = N * nz, nz * (N + 1) + N * nz
    o_u = 2 * nz * (N + 1) + (N - 1) * nu  # u of slot N−1; slot N's follows it
    o_a = 2 * nz * (N + 1) + nu * (N + 1) + N - 1
    setup_s = time.perf_counter() - t_setup

    X_hat = np.empty((T, nx))
    X_std = np.empty((T, nx))
    gated = np.zeros(T, dtype=bool)
    cov = np.linalg.inv(w.P0)  # covariance of the previous estimate (the prior for k = 0)
    status = np.zeros(T, dtype=np.int64)
    iters = np.zeros(T, dtype=np.int64)
    times = np.empty(T)
    X_prev = np.tile(x0[:, None], (1, N + 1))
    Pi = np.linalg.inv(w.P0)
    P0 = w.P0
    xa = x0  # the previous window's arrival prior (EKF arrival)
    returns: dict[str, int] = {}
    t_run, c_run = time.perf_counter(), time.process_time()
    for k in range(T):
        t0 = time.perf_counter()
        row = rows[k]
        keep, P_pred, _, _ = gate_fn(X_prev[:, N], row[o_u:o_u + nu], row[o_a], cov,
                                     row[o_z:o_z + nz], row[o_u + nu:o_u + 2 * nu],
                                     row[o_m:o_m + nz], w.R, w.Qp, gate)
        keep = np.asarray(keep).ravel()
        if np.any(keep < 0.5):  # an outlier: missing in every window that holds it
            gated[k] = True
            mask_sample(rows, k, keep, N, nz, nu)
            row = rows[k]
        Xg, x_bar, P, Pi = nlp.prior(X_prev, Pi, row, x0, P0, xa)
        xa = x_bar
        p = np.concatenate([np.asarray(x_bar).ravel(), np.asarray(P).ravel(order="F"), row,
                            [1.0]])
        w0 = nlp.guess(Xg)
        p[-1] = 1.0 / max(float(nlp.cost(w0, p)), 1e-12)
        ok = False
        X = None
        try:
            sol = nlp.solver(x0=w0, p=p, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg,
                             ubg=nlp.ubg)
            st = _stats(nlp.solver)
            rs = str(st.get("return_status", "unknown"))
            # sqpmethod stops with this when the step vanishes: a stationary point, not a failure
            ok = bool(st.get("success", False)) or rs == "Search_Direction_Becomes_Too_Small"
            iters[k] = int(st.get("iter_count", 0))
            returns[rs] = returns.get(rs, 0) + 1
            X = np.asarray(nlp.traj(sol["x"], p))
        except RuntimeError:
            returns["exception"] = returns.get("exception", 0) + 1
        if X is None or not ok or not np.all(np.isfinite(X)):
            status[k] |= int(Status.SOLVER_FAILED)
            if X is not None and not np.all(np.isfinite(X)):
                status[k] |= int(Status.NONFINITE)
            X = np.asarray(Xg)  # fall back to the prediction from the previous window
            if cfg.bounds:
                X = np.clip(X, model.x_lower[:, None], model.x_upper[:, None])
        elif cfg.bounds:
            # interior-point solvers relax the bounds slightly (IPOPT, FATROP: ~1e-8 relative)
            Xc = np.clip(X, model.x_lower[:, None], model.x_upper[:, None])
            if np.any(Xc[:, N] != X[:, N]):
                status[k] |= int(Status.CLIPPED)
            X = Xc
        if status[k] & int(Status.SOLVER_FAILED):
            cov = np.asarray(P_pred)  # the prediction's covariance
        else:
            cov = np.asarray(cov_fn(X, row, P, w.R, w.Wi))
        X_prev = X
        X_hat[k] = X[:, N]
        X_std[k] = std_of(np.diag(cov))
        times[k] = time.perf_counter() - t0
        live.report(k + 1, T, X_hat, status, model.state_names())  # no-op without a sink
    total = time.perf_counter() - t_run
    # process CPU time per sample of the solve loop (steadier than wall on a loaded machine)
    cpu = (time.process_time() - c_run) / max(T, 1)
    return finish_trace(model, cfg, U, Z, X_hat, x0, status, iters, times, total, setup_s,
                        {"return_status": returns, "cpu_per_sample_s": cpu}, x_std=X_std,
                        gated=gated)
