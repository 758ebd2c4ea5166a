"""The fast MHE path: Gauss–Newton on the condensed window, the whole run in one compiled call.

One GN iteration linearises the dynamics and outputs along the current window trajectory and
expresses every slot's correction through the first slot's, ``δw_s = M_s δ + c_s`` (M_0 = I,
``M_{s+1} = A_s M_s``, ``c_{s+1} = A_s c_s + gap_s``). For multiple shooting the gaps
``f(w_s) − w_{s+1}`` are closed by the step (lifted Newton); single shooting re-propagates the
trajectory from its first state, so there are no gaps. The resulting nx×nx normal equations
(arrival weight + Σ Gᵀ Q G, plus a small Levenberg–Marquardt term) are solved by an unrolled
Cholesky factorisation. Bounds are enforced by projecting the window states. The iteration
count is ``max_iter``, except that once a scaled step is below ``tol`` the remaining iterations
are skipped (a compiled switch); the step sizes decide the reported iterations and failures.
Each slot's step and its Jacobian come from one call (RK4 variational equations for continuous
models, see ``ModelFunctions.FA``).

The per-sample step (warm start, arrival, GN iterations, fallback) is one CasADi Function,
JIT-compiled once; ``mapaccum`` loops it over the record and ``map`` over Monte Carlo runs.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..models.base import Model
from .arrival import window_prior
from .base import Status, Trace
from .compiled import BufferedCall, model_identity
from .mhe_problem import ModelFunctions, WindowSymbols, transition, window_rows
from .mhe_trace import finish_trace
from .mhe_uncertainty import gate_function, gated_row

if TYPE_CHECKING:
    from .mhe import Config, Weights



def _chol_solve(H: ca.SX, b: ca.SX) -> ca.SX:
    """Solve H x = b for a small symmetric positive definite H (unrolled Cholesky)."""
    n = H.shape[0]
    L = [[ca.SX(0)] * n for _ in range(n)]
    for j in range(n):
        s = H[j, j] - sum((L[j][k] ** 2 for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(s)
        for i in range(j + 1, n):
            t = H[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))
            L[i][j] = t / L[j][j]
    y = [ca.SX(0)] * n
    for i in range(n):
        y[i] = (b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))) / L[i][i]
    x = [ca.SX(0)] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i][i]
    return ca.vertcat(*x)


def _gn_iteration(fns: ModelFunctions, win: WindowSymbols, X: Any, x_bar: Any, P: Any,
                  Q: Any, damping: float, lifted: bool, solve: ca.Function) -> Any:
    """One Gauss–Newton step on the window trajectory X (MX: the model functions stay calls).
    Returns (X_new, scaled step size, condensed Hessian H, M_N = ∂x_N/∂x_0)."""
    nx, N = fns.nx, win.N
    Qd = Q
    eye = ca.DM.eye(nx)
    Ms: Any = eye
    cs: Any = ca.DM.zeros(nx)
    Hm = P
    g = P @ (X[:, 0] - x_bar)
    Mlist, clist = [], []
    for s in range(N + 1):
        if s > 0:
            a = win.act[s - 1]
            # one call gives the step and its Jacobian (padding slots: the identity)
            x_next, A_s = fns.FA(X[:, s - 1], win.U[:, s - 1])
            A = a * A_s + (1 - a) * eye
            Ms = A @ Ms
            cs = A @ cs
            if lifted:
                cs = cs + a * x_next + (1 - a) * X[:, s - 1] - X[:, s]
        Mlist.append(Ms)
        clist.append(cs)
        z_hat, C_s = fns.HC(X[:, s], win.U[:, s])
        C = C_s * ca.repmat(win.M[:, s], 1, nx)
        e = win.M[:, s] * (win.Z[:, s] - z_hat) - C @ cs
        G = C @ Ms
        Hm = Hm + G.T @ Qd @ G
        g = g - G.T @ Qd @ e
    delta = solve(Hm, -g)
    Xn = ca.horzcat(*[X[:, s] + Mlist[s] @ delta + clist[s] for s in range(N + 1)])
    step = ca.mmax(ca.fabs((Xn - X) / ca.repmat(ca.DM(fns.d), 1, N + 1)))
    return Xn, step, Hm, Mlist[N]


def _damped_solver(fns: ModelFunctions, damping: float) -> ca.Function:
    """``(H, b) -> x``: Levenberg–Marquardt damping in the states' scaling, then Cholesky."""
    nx = fns.nx
    H = ca.SX.sym("H", nx, nx)
    b = ca.SX.sym("b", nx)
    d2 = ca.DM(fns.d**2)
    scale = ca.mmax(ca.diag(H) * d2)
    Hd = H + ca.diag(1.0 / d2) * (damping * scale + 1e-300)
    return ca.Function("mhe_gn_solve", [H, b], [_chol_solve(0.5 * (Hd + Hd.T), b)])


def _propagate(fns: ModelFunctions, win: WindowSymbols, x0: Any) -> Any:
    cols = [x0]
    for s in range(win.N):
        cols.append(transition(fns, cols[-1], win.U[:, s], win.act[s]))
    return ca.horzcat(*cols)


def _project(X: Any, lo: np.ndarray, hi: np.ndarray) -> Any:
    n = X.shape[1]
    return ca.fmin(ca.fmax(X, ca.repmat(ca.DM(lo), 1, n)), ca.repmat(ca.DM(hi), 1, n))


def build_iteration(fns: ModelFunctions, cfg: Config, w: Weights) -> ca.Function:
    """One GN iteration with projection (and re-propagation for single shooting):
    ``(X, x̄, P, row, Q) -> (X_new, scaled step, H, M_N)``. An MX graph that calls the
    model's F, its
    Jacobians and the small solve, so the generated code holds each of them once however long
    the window and however many iterations a sample makes."""
    nx, N = fns.nx, cfg.N
    win = WindowSymbols(N, nx, fns.nu, fns.nz, sym=ca.MX)
    X = ca.MX.sym("X", nx, N + 1)
    x_bar = ca.MX.sym("x_bar", nx)
    P = ca.MX.sym("P", nx, nx)
    lo = fns.lower if cfg.bounds else np.full(nx, -np.inf)
    hi = fns.upper if cfg.bounds else np.full(nx, np.inf)
    lifted = cfg.formulation == "multiple_shooting"
    solve = _damped_solver(fns, cfg.gn_damping)
    Qm = ca.MX.sym("Q", fns.nz, fns.nz)
    Xn, _, H, MN = _gn_iteration(fns, win, X, x_bar, P, Qm, cfg.gn_damping, lifted, solve)
    Xn = _project(Xn, lo, hi)
    if not lifted:
        Xn = _propagate(fns, win, Xn[:, 0])
    # the step actually taken (after projection): at an active bound the unprojected GN step
    # never shrinks, so measuring it would call a converged, bounded window a failure
    step = ca.mmax(ca.fabs((Xn - X) / ca.repmat(ca.DM(fns.d), 1, N + 1)))
    return ca.Function("mhe_gn_iteration", [X, x_bar, P, win.vec, Qm], [Xn, step, H, MN])


def _skip_when_converged(it: ca.Function, tol: float) -> ca.Function:
    """``(converged, X, step, H, M_N, x̄, P, row, Q) -> (X, step, H, M_N)``: the iteration,
    or its inputs unchanged once the last step was below ``tol``. A switch, so the generated
    code skips the iteration's work (about a third of the EV samples converge one iteration
    early)."""
    X, xbar, P, row, Q = it.mx_in()
    step = ca.MX.sym("step")
    H = ca.MX.sym("H", *it.size_out(2))
    MN = ca.MX.sym("MN", *it.size_out(3))
    keep = ca.Function("mhe_gn_keep", [X, step, H, MN, xbar, P, row, Q], [X, step, H, MN])
    iterate = ca.Function("mhe_gn_iterate", [X, step, H, MN, xbar, P, row, Q],
                          it.call([X, xbar, P, row, Q]))
    return ca.Function.if_else("mhe_gn_maybe_iterate", keep, iterate)


def _condensed_covariance(fns: ModelFunctions, damping: float) -> ca.Function:
    """``(H, M) -> M H⁻¹ Mᵀ``: the last window state's covariance from the condensed GN
    Hessian (same scaling and damping as the step's solve)."""
    nx = fns.nx
    H = ca.SX.sym("H", nx, nx)
    M = ca.SX.sym("M", nx, nx)
    solve = _damped_solver(fns, damping)
    Y = ca.horzcat(*[solve(H, M[i, :].T) for i in range(nx)])  # H⁻¹ Mᵀ, column by column
    C = M @ Y
    return ca.Function("mhe_gn_cov", [H, M], [0.5 * (C + C.T)], {"cse": True})


#: inputs of the per-sample step and their accumulated (carried) positions in and out
STEP_INPUTS = ("X_prev", "Pi", "row", "x0", "P0", "Q", "Qa", "Ra", "Pc", "G", "R", "Qp", "gate",
               "xa")
STEP_OUTPUTS = ("X", "Pi_next", "x_hat", "info", "Pc_next", "G_next", "x_std", "keep",
                "xa_next")
ACCUM_IN = [0, 1, 8, 9, 13]
ACCUM_OUT = [0, 1, 4, 5, 8]


def build_step(fns: ModelFunctions, cfg: Config, w: Weights) -> ca.Function:
    """The per-sample function (inputs ``STEP_INPUTS``, outputs ``STEP_OUTPUTS``)
    ``(X_prev, Π, row, x0, P0, Q, Qa, Ra, Pc, G, R, Qp, gate, xa) ->
    (X, Π, x̂, info, Pc, G, x_std, keep, xa)``; the weights are inputs, so changing them never
    recompiles. info = [ok, iterations, last scaled step, finite]. ``Pc`` is the covariance
    of the previous estimate, ``G`` (nz×(N+1)) the outlier gate's keep flags of samples
    k−N−1 … k−1 (ones at the start), ``R = Q⁻¹``, ``Qp`` the gate's process noise, ``gate``
    its threshold (inf: off); ``keep`` the flags of sample k; ``xa`` the previous window's
    arrival prior (the EKF arrival's mean). ``X``, ``Π``, ``Pc``, ``G`` and ``xa`` are carried
    from sample to sample (``ACCUM_IN``/``ACCUM_OUT``; ``initial_carry``). An MX graph of calls,
    so each sub-function (model step, Jacobians, GN iteration, solve) is generated once."""
    nx, nz, N = fns.nx, fns.nz, cfg.N
    raw = WindowSymbols(N, nx, fns.nu, nz, sym=ca.MX)
    mX = ca.MX.sym("X_prev", nx, N + 1)
    mPi = ca.MX.sym("Pi", nx, nx)
    mx0 = ca.MX.sym("x0", nx)
    mP0 = ca.MX.sym("P0", nx, nx)
    mQ = ca.MX.sym("Q", nz, nz)
    mQa = ca.MX.sym("Qa", nx, nx)
    mRa = ca.MX.sym("Ra", nz, nz)
    mPc = ca.MX.sym("Pc", nx, nx)
    mG = ca.MX.sym("G", nz, N + 1)
    mR = ca.MX.sym("R", nz, nz)
    mQp = ca.MX.sym("Qp", nx, nx)
    mgate = ca.MX.sym("gate")
    mxa = ca.MX.sym("xa", nx)
    keep, P_pred, _, _ = gate_function(fns)(mX[:, N], raw.U[:, N - 1], raw.act[N - 1], mPc,
                                            raw.Z[:, N], raw.U[:, N], raw.M[:, N], mR, mQp,
                                            mgate)
    mrow = gated_row(raw, mG, keep)
    win = WindowSymbols(N, nx, fns.nu, nz, sym=ca.MX, row=mrow)
    mXg, mxbar, mP, mPin = window_prior(fns, win, mX, mPi, mx0, mP0, cfg.arrival != "fixed",
                                        mQa, mRa, mxa,
                                        smoothed_mean=cfg.arrival != "ekf_filtered")
    lo = fns.lower if cfg.bounds else np.full(nx, -np.inf)
    hi = fns.upper if cfg.bounds else np.full(nx, np.inf)
    X = _project(mXg, lo, hi)
    if cfg.formulation == "single_shooting":
        X = _propagate(fns, win, X[:, 0])
    it = build_iteration(fns, cfg, w)
    X, step, H, MN = it(X, mxbar, mP, mrow, mQ)
    steps = [step]
    skip = _skip_when_converged(it, cfg.tol)
    for _ in range(cfg.iterations_limit - 1):
        X, step, H, MN = skip(step <= cfg.tol, X, step, H, MN, mxbar, mP, mrow, mQ)
        steps.append(step)
    last = steps[-1]
    # NaN/Inf compare false against a finite bound
    finite = ca.sum1(ca.sum2(ca.fabs(X))) < 1e300
    ok = ca.logic_and(finite, last <= cfg.gn_accept_tol)
    iters: ca.MX = ca.MX(1)
    for st in steps[:-1]:
        iters = iters + ca.if_else(st > cfg.tol, 1, 0)
    X_out = ca.if_else(ok, X, _project(mXg, lo, hi))  # fallback: the bounded prediction
    cov = ca.if_else(ok, _condensed_covariance(fns, cfg.gn_damping)(H, MN), P_pred)
    G_next = ca.horzcat(mG[:, 1:], keep) if N > 0 else keep
    x_std = ca.sqrt(ca.fmax(ca.diag(cov), 0))
    info = ca.vertcat(ok, iters, last, finite)
    return ca.Function("mhe_gn_step",
                       [mX, mPi, raw.vec, mx0, mP0, mQ, mQa, mRa, mPc, mG, mR, mQp, mgate,
                        mxa],
                       [X_out, mPin, X_out[:, N], info, cov, G_next, x_std, keep, mxbar],
                       list(STEP_INPUTS), list(STEP_OUTPUTS))


def _cache_key(model: Model, cfg: Config) -> dict[str, Any]:
    return {"kind": "mhe_gn_step", "model": model.name, "params": model.p.model_dump(),
            "Ts": model.Ts, "substeps": model.substeps, "N": cfg.N,
            "formulation": cfg.formulation, "arrival": cfg.arrival,
            "iterations": cfg.iterations_limit, "tol": cfg.tol,
            "accept": cfg.gn_accept_tol, "damping": cfg.gn_damping, "bounds": cfg.bounds,
            **model_identity(model)}


def _weights_in(model: Model, w: Weights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    Qa = w.Qa if w.Qa is not None else np.zeros((model.nx, model.nx))
    Ra = w.Ra if w.Ra is not None else np.eye(model.nz)
    return w.Q, Qa, Ra


def _gate_in(cfg: Config, w: Weights) -> tuple[np.ndarray, np.ndarray, float]:
    return w.R, w.Qp, np.inf if cfg.outlier_gate is None else float(cfg.outlier_gate)


def initial_carry(model: Model, cfg: Config, w: Weights, x0: np.ndarray) -> dict[str, Any]:
    """The carried step inputs at the first sample: ``X_prev``, ``Pi``, ``Pc``, ``G``,
    ``xa`` (see ``build_step``)."""
    x0 = np.asarray(x0, dtype=float)
    Pi0 = np.linalg.inv(w.P0)
    return {"X_prev": np.tile(x0[:, None], (1, cfg.N + 1)), "Pi": Pi0, "Pc": Pi0.copy(),
            "G": np.ones((model.nz, cfg.N + 1)), "xa": x0.copy()}


def step_inputs(model: Model, cfg: Config, w: Weights, x0: np.ndarray,
                carry: dict[str, Any], row: np.ndarray) -> list[Any]:
    """The step's inputs in ``STEP_INPUTS`` order for one sample."""
    Q, Qa, Ra = _weights_in(model, w)
    R, Qp, gate = _gate_in(cfg, w)
    named = {**carry, "row": row, "x0": np.asarray(x0, dtype=float), "P0": w.P0, "Q": Q,
             "Qa": Qa, "Ra": Ra, "R": R, "Qp": Qp, "gate": gate}
    return [named[n] for n in STEP_INPUTS]


def next_carry(out: list[Any]) -> dict[str, Any]:
    """The carried inputs of the next sample from one step's outputs."""
    return {STEP_INPUTS[i]: np.asarray(out[o]) for i, o in zip(ACCUM_IN, ACCUM_OUT,
                                                               strict=True)}


def _sources(model: Model) -> list[Path] | None:
    """Files the compiled step is generated from (for the disk cache key)."""
    import inspect

    try:
        files = {Path(inspect.getfile(type(model)))}
        for cls in type(model).__mro__:
            if cls.__module__.startswith("estune."):
                files.add(Path(inspect.getfile(cls)))
    except (TypeError, OSError):
        return None
    here = Path(__file__).parent
    return sorted(files | {here / n for n in ("mhe_gn.py", "mhe_problem.py", "arrival.py",
                                                      "mhe_uncertainty.py", "ekf.py")})


def compiled_step(model: Model, cfg: Config, w: Weights) -> tuple[ca.Function, float]:
    """The compiled per-sample step (memory and disk cache, see ``compiled.py``) and the
    seconds it took to get it."""
    from .compiled import get_compiled

    def build(name: str) -> ca.Function:
        f = build_step(ModelFunctions(model), cfg, w)
        return ca.Function(name, f.mx_in(), f.call(f.mx_in()), f.name_in(), f.name_out())

    got = get_compiled(_cache_key(model, cfg), build, jit=cfg.jit,
                       sources=lambda: _sources(model))
    return got.fn, got.setup_s


def _trace(model: Model, cfg: Config, U: np.ndarray, Z: np.ndarray, X: np.ndarray,
           info: np.ndarray, x0: np.ndarray, total: float, setup: float,
           x_std: np.ndarray, keep: np.ndarray) -> Trace:
    T = X.shape[0]
    status = np.zeros(T, dtype=np.int64)
    failed = info[0] < 0.5
    status[failed] |= int(Status.SOLVER_FAILED)
    status[info[3] < 0.5] |= int(Status.NONFINITE)
    iters = info[1].astype(np.int64)
    per = np.full(T, total / T)  # one compiled call for the whole run: only the mean exists
    return finish_trace(model, cfg, U, Z, X, x0, status, iters, per, total, setup,
                        {"timing": "mean of one compiled run",
                         "last_step": info[2].tolist() if T <= 20000 else None},
                        x_std=x_std, gated=np.any(keep < 0.5, axis=0))


#: the last few whole-run loops: building ``mapaccum`` over a record costs ≈ 0.24 s on the
#: 3 241-sample battery record (more than the run), so a slider re-run reuses it; each entry
#: holds its step, so the id in the key cannot be reused while the entry lives
_LOOPS: dict[tuple[int, int], tuple[ca.Function, ca.Function]] = {}
_LOOPS_MAX = 8
_LOOPS_LOCK = threading.Lock()


def _run_loop(step: ca.Function, T: int) -> ca.Function:
    key = (id(step), T)
    with _LOOPS_LOCK:
        hit = _LOOPS.pop(key, None)
        if hit is not None:
            _LOOPS[key] = hit  # most recent last
            return hit[1]
    loop = step.mapaccum("mhe_gn_run", T, ACCUM_IN, ACCUM_OUT)
    with _LOOPS_LOCK:
        _LOOPS[key] = (step, loop)
        while len(_LOOPS) > _LOOPS_MAX:
            _LOOPS.pop(next(iter(_LOOPS)))
    return loop


def run_gn(model: Model, U: np.ndarray, Z: np.ndarray, cfg: Config, w: Weights,
           x0: np.ndarray) -> Trace:
    t_setup = time.perf_counter()
    step, _ = compiled_step(model, cfg, w)
    T = U.shape[0]
    # numpy buffers instead of DM conversions: ≈ 15 µs per EV sample otherwise (the
    # BufferedCall owns its work buffers, so each run gets its own around the shared loop)
    loop = BufferedCall(_run_loop(step, T))
    rows = window_rows(U, Z, cfg.N)
    args = step_inputs(model, cfg, w, x0, initial_carry(model, cfg, w, x0), rows.T)
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    out = loop(*args)
    total = time.perf_counter() - t0
    X = out[2].T
    info = out[3]
    return _trace(model, cfg, U, Z, X, info, x0, total, setup, out[6].T, out[7])


def run_gn_batch(model: Model, data: list[tuple[np.ndarray, np.ndarray]], cfg: Config,
                 w: Weights, x0s: list[np.ndarray]) -> list[Trace]:
    """All realisations in one call: the compiled run mapped over them."""
    t_setup = time.perf_counter()
    step, _ = compiled_step(model, cfg, w)
    T, R, N = data[0][0].shape[0], len(data), cfg.N
    loop = BufferedCall(step.mapaccum("mhe_gn_run", T, ACCUM_IN, ACCUM_OUT).map(R))
    rows = np.hstack([window_rows(U, Z, N).T for U, Z in data])
    X0 = np.hstack([np.tile(x[:, None], (1, N + 1)) for x in x0s])
    Pi0 = np.tile(np.linalg.inv(w.P0), (1, R))
    x0m = np.column_stack(x0s)
    carry = {"X_prev": X0, "Pi": Pi0, "Pc": Pi0.copy(), "G": np.ones((model.nz, (N + 1) * R)),
             "xa": x0m.copy()}
    # x0 is a per-sample input of the mapaccum: each realisation's block needs its own x0 in
    # every one of its T columns. An nx × R matrix was silently repmat'ed by CasADi instead,
    # so realisation r read x0[(r T + k) mod R] at sample k (the start transient depended on
    # the batch size; ARMSE windows did not)
    x0_per_sample = np.repeat(x0m, T, axis=1)
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    out = loop(*step_inputs(model, cfg, w, x0_per_sample, carry, rows))
    total = (time.perf_counter() - t0) / R
    Xall = out[2]
    info_all = out[3]
    traces = []
    for r, (U, Z) in enumerate(data):
        X = Xall[:, r * T:(r + 1) * T].T
        info = info_all[:, r * T:(r + 1) * T]
        traces.append(_trace(model, cfg, U, Z, X, info, x0s[r], total, setup,
                             out[6][:, r * T:(r + 1) * T].T, out[7][:, r * T:(r + 1) * T]))
    for tr in traces:  # how the time was measured: a serial map's wall time over R runs
        tr.extra["batch"] = R
    return traces


#: window lengths pre-compiled around a live N slider's setting, nearest first
NEIGHBOURS = (1, -1, 2, -2)


def prefetch_neighbours(model: Model, cfg: Config, w: Weights,
                        lock: AbstractContextManager[Any] | None = None,
                        allowed: Callable[[int], bool] | None = None) -> list[int]:
    """Queue background compilations of the step for the window lengths next to ``cfg.N``
    (``NEIGHBOURS``), so that the next move of an N slider finds compiled code instead of the
    CasADi VM. Bounded by the one gcc worker's queue (``compiled.prefetch`` keeps a slot for
    a foreground miss) and the per-model variant cap; ``allowed(N)`` filters the lengths (the
    quick-run rule). Returns the lengths queued."""
    from .compiled import prefetch

    if not cfg.jit:
        return []
    queued = []
    for d in NEIGHBOURS:
        n = cfg.N + d
        if n < 1 or (allowed is not None and not allowed(n)):
            continue
        other = cfg.model_copy(update={"N": n})

        def build(name: str, other: Config = other) -> ca.Function:
            f = build_step(ModelFunctions(model), other, w)
            return ca.Function(name, f.mx_in(), f.call(f.mx_in()), f.name_in(), f.name_out())

        if prefetch(_cache_key(model, other), build, lambda: _sources(model), lock):
            queued.append(n)
    return queued
