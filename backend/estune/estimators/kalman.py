"""What the compiled EKF and UKF share: the symbolic pieces of a step and the record driver.

Every Kalman-type filter is one CasADi step with the signature

    step(x[nx], P[nx,nx], d[nd], Q[nx,nx], R[nz,nz], lb[nx], ub[nx], floor[nx], theta[nt])
        -> (x+[nx], P+[nx,nx], y[ny])

where ``d = [u_prev; u; z; predict]`` is the data of one sample (``predict`` = 0 on the first
sample, whose prior is x0, P0) and ``y = [x_std; innovation; nis; residual; status]``. Only the
model, the covariance form and the filter's structure are baked into the step; the covariances,
bounds and filter parameters (``theta``) are inputs, so changing them never recompiles.

The driver loops the step with ``mapaccum`` over fixed chunks of ``CHUNK`` samples (padded with
missing measurements), so one compiled library serves every record length; Monte Carlo maps
the chunk loop over realisations. The compiled library is not CasADi's C for the ``mapaccum``
but a plain C loop around the step with the same results (``loop_c``); the VM evaluates the
``mapaccum`` itself.

Time convention: ``x_hat[0]`` is the prior x0 updated with z[0]; for k >= 1 the prediction is
``F(x_hat[k-1], u[k-1])`` and the update uses ``z[k] = h(x[k], u[k])``.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from estune.data.binding import bind

from . import compiled, loop_c
from .base import KalmanConfig, Status, Trace, as_matrix, initial_state
from .compiled import get_compiled, model_identity
from .fields import setting

#: samples per compiled loop call; records are processed in chunks of this length
CHUNK = 1024
#: threads for Monte Carlo maps (the machine this was written on has 2 cores)
MC_THREADS = 2


class FilterConfig(KalmanConfig):
    """Settings shared by the compiled EKF and UKF."""

    jitter: float = setting(1e-12, gt=0, kind="scalar", scale="log", description=(
        "variance floor, times the state's nominal value squared, used when a covariance "
        "that lost positive definiteness is repaired to its (floored) diagonal"))


# ---- symbolic helpers ----------------------------------------------------------------------
def all_finite(*es: ca.SX) -> ca.SX:
    """1 if every entry of the arguments is finite, else 0.

    Checks the sum (NaN and ±Inf propagate through it, and ``|NaN| < inf`` is false): one
    comparison instead of one per entry. Finite entries whose sum overflows (|·| ~ 1e308) also
    count as non-finite, which is what they are about to become."""
    total = ca.SX(0)
    for e in es:
        total = total + ca.sum1(ca.vec(e))
    return ca.fabs(total) < ca.inf


def any_of(flags: Sequence[ca.SX]) -> ca.SX:
    out = ca.SX(0)
    for f in flags:
        out = ca.logic_or(out, f)
    return out


def symmetrise(P: ca.SX) -> ca.SX:
    """(P + Pᵀ)/2; P itself when it is symmetric by construction (each (j, i) entry the same
    expression as (i, j)), where (a + a)/2 = a."""
    n = P.shape[0]
    if all(ca.is_equal(P[i, j], P[j, i]) for i in range(n) for j in range(i + 1, n)):
        return P
    return (P + P.T) / 2


def symmetric_product(A: ca.SX, P: ca.SX) -> ca.SX:
    """``A P Aᵀ`` for a symmetric P: the upper triangle is computed (keeping A's structural
    zeros) and mirrored, so the result is exactly symmetric at about half the operations."""
    AP = A @ P
    n = A.shape[0]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = AP[i, :] @ A[j, :].T
            if j != i:
                out[j, i] = out[i, j]
    return out


def clip(x: ca.SX, lb: ca.SX, ub: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Clip to [lb, ub] (infinite bounds are no-ops); second value is 1 when anything moved."""
    xc = ca.fmin(ca.fmax(x, lb), ub)
    return xc, any_of([a != b for a, b in zip(ca.vertsplit(xc), ca.vertsplit(x), strict=True)])


def chol_checked(A: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Upper Cholesky factor U (A = UᵀU) of a symmetric A and a flag: 1 when A is numerically
    positive definite (every pivot finite and positive)."""
    U = ca.chol(A)
    diag = ca.diag(U)
    ok = all_finite(diag)
    for i in range(A.shape[0]):
        ok = ca.logic_and(ok, diag[i] > 0)
    return U, ok


def solve_lower(L: ca.SX, B: ca.SX) -> ca.SX:
    """Forward substitution L X = B (L lower triangular, dense)."""
    n = L.shape[0]
    rows: list[ca.SX] = []
    for i in range(n):
        acc = B[i, :]
        for j in range(i):
            acc = acc - L[i, j] * rows[j]
        rows.append(acc / L[i, i])
    return ca.vertcat(*rows)


def solve_upper(U: ca.SX, B: ca.SX) -> ca.SX:
    """Back substitution U X = B (U upper triangular, dense)."""
    n = U.shape[0]
    rows: list[Any] = [None] * n
    for i in reversed(range(n)):
        acc = B[i, :]
        for j in range(i + 1, n):
            acc = acc - U[i, j] * rows[j]
        rows[i] = acc / U[i, i]
    return ca.vertcat(*rows)


def available(z: ca.SX) -> ca.SX:
    """1 per finite channel of z. (``z == z`` would be simplified away by CasADi.)"""
    return ca.fabs(z) < ca.inf


def measurement_mask(z: ca.SX, R: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Per-channel availability of z (NaN or Inf = missing) and the masked noise covariance.

    A missing channel gets zero innovation, a zero Jacobian row / constant sigma-point values,
    and a unit, uncorrelated noise entry: its Kalman gain column is then exactly zero, so the
    update uses the other channels only. Returns (mask, R_masked, any_available, any_missing).
    """
    nz = z.shape[0]
    mask = available(z)
    Rm = ca.SX(nz, nz)
    for i in range(nz):
        for j in range(nz):
            if i == j:
                Rm[i, j] = ca.if_else(mask[i], R[i, j], 1.0)
            else:
                Rm[i, j] = R[i, j] * mask[i] * mask[j]
    return mask, Rm, any_of(ca.vertsplit(mask)), any_of([1 - m for m in ca.vertsplit(mask)])


def split_data(d: ca.SX, nu: int, nz: int) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """d = [u_prev; u; z; predict]."""
    return d[:nu], d[nu:2 * nu], d[2 * nu:2 * nu + nz], d[2 * nu + nz]


def gain_and_nis(PHt: ca.SX, S: ca.SX, innov: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """K = PHᵀ S⁻¹ and NIS = νᵀ S⁻¹ ν through the Cholesky factor of S (no inverse).

    Returns (K, nis, S_ok) with S_ok = 0 when S is not numerically positive definite.
    """
    U, ok = chol_checked(S)
    # S⁻¹ B = U⁻¹ U⁻ᵀ B
    K = solve_upper(U, solve_lower(U.T, PHt.T)).T
    w = solve_lower(U.T, innov)
    return K, ca.dot(w, w), ok


def finish_step(model: Any, *, x_prior: ca.SX, P_prior: ca.SX, x_post: ca.SX, P_post: ca.SX,
                S_ok: ca.SX, innov: ca.SX, nis: ca.SX, z: ca.SX, u: ca.SX, any_meas: ca.SX,
                any_missing: ca.SX, lb: ca.SX, ub: ca.SX, floor: ca.SX,
                flags: dict[Status, ca.SX]) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Common tail of an update: fall-backs, clipping, PD repair, and the output column y."""
    # singular S or a non-finite update: keep the prediction
    fin = all_finite(x_post, P_post)
    ok = ca.logic_and(S_ok, fin)
    x_u = ca.if_else(ok, x_post, x_prior)
    P_u = ca.if_else(ok, P_post, P_prior)
    x_c, clipped = clip(x_u, lb, ub)
    P_u = symmetrise(P_u)
    _, pd = chol_checked(P_u)
    P_rep = ca.diag(ca.fmax(ca.fabs(ca.diag(P_u)), floor))
    P_out = ca.if_else(pd, P_u, P_rep)
    x_std = ca.sqrt(ca.fmax(ca.diag(P_out), 0))
    resid = z - model.H(x_c, u)  # NaN where z is missing
    innov_out = ca.if_else(available(z), innov, math.nan)
    nis_out = ca.if_else(ca.logic_and(S_ok, any_meas), nis, math.nan)
    all_flags = dict(flags)
    all_flags[Status.CLIPPED] = ca.logic_or(all_flags.get(Status.CLIPPED, 0), clipped)
    all_flags[Status.NOT_PD] = ca.logic_or(all_flags.get(Status.NOT_PD, 0), 1 - pd)
    all_flags[Status.SINGULAR_S] = ca.logic_and(1 - S_ok, any_meas)
    all_flags[Status.NONFINITE] = ca.logic_or(all_flags.get(Status.NONFINITE, 0),
                                              ca.logic_and(S_ok, 1 - fin))
    all_flags[Status.MISSING_MEASUREMENT] = any_missing
    status = sum(int(f) * v for f, v in all_flags.items())
    y = ca.vertcat(x_std, innov_out, nis_out, resid, status)
    return x_c, P_out, y


def step_symbols(model: Any, n_theta: int) -> dict[str, ca.SX]:
    nx, nu, nz = model.nx, model.nu, model.nz
    return {"x": ca.SX.sym("x", nx), "P": ca.SX.sym("P", nx, nx),
            "d": ca.SX.sym("d", 2 * nu + nz + 1), "Q": ca.SX.sym("Q", nx, nx),
            "R": ca.SX.sym("R", nz, nz), "lb": ca.SX.sym("lb", nx), "ub": ca.SX.sym("ub", nx),
            "floor": ca.SX.sym("floor", nx), "theta": ca.SX.sym("theta", max(n_theta, 1))}


STEP_INPUTS = ("x", "P", "d", "Q", "R", "lb", "ub", "floor", "theta")


def from_upper(A: ca.SX) -> ca.SX:
    """The symmetric matrix of A's upper triangle (A's lower triangle is not read)."""
    n = A.shape[0]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(i, n):
            out[i, j] = A[i, j]
            if j != i:
                out[j, i] = A[i, j]
    return out


def step_covariances(s: dict[str, ca.SX],
                     structure: dict[str, bool] | None = None) -> tuple[ca.SX, ca.SX, ca.SX]:
    """P, Q, R as the step uses its inputs: each read from its upper triangle, so that every
    covariance in the step is symmetric by construction and CSE computes each pair (i, j),
    (j, i) once; Q or R from the diagonal alone when ``structure`` says it is diagonal
    (``covariance_structure``: the products then skip the zeros)."""
    st = structure or {}
    P = from_upper(s["P"])
    Q = ca.diag(ca.diag(s["Q"])) if st.get("Q_diagonal") else from_upper(s["Q"])
    R = ca.diag(ca.diag(s["R"])) if st.get("R_diagonal") else from_upper(s["R"])
    return P, Q, R


def covariances(config: KalmanConfig, nx: int,
                nz: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, bool]]:
    """(P0, Q, R) as fed to the step: symmetrised, since the step reads the upper triangles
    (the settings are symmetric to 1e-10, ``base.check_psd_spec``); and their structure for
    ``step_covariances`` and the cache key: whether Q and R are diagonal (every
    off-diagonal entry exactly 0, e.g. given as a list)."""
    (P0, _), (Q, q_diag), (R, r_diag) = (
        _symmetric(v, n, f) for v, n, f in ((config.P0, nx, "P0"), (config.Q, nx, "Q"),
                                            (config.R, nz, "R")))
    return P0, Q, R, {"Q_diagonal": q_diag, "R_diagonal": r_diag}


def _symmetric(spec: Any, n: int, field: str) -> tuple[np.ndarray, bool]:
    """The matrix of a covariance setting, symmetrised, and whether it is diagonal (a scalar
    or a list is, with no further work: this runs on every call)."""
    a = as_matrix(spec, n, field)
    if np.ndim(spec) < 2:
        return a, True
    a = (a + a.T) / 2
    return a, bool(np.all(a[~np.eye(n, dtype=bool)] == 0))


def step_function(sym: dict[str, ca.SX], x_next: ca.SX, P_next: ca.SX, y: ca.SX) -> ca.Function:
    return ca.Function("step", [sym[k] for k in STEP_INPUTS], [x_next, P_next, y],
                       list(STEP_INPUTS), ["x_next", "P_next", "y"], {"cse": True})


def chunk_loop(step: ca.Function, name: str, nx: int) -> ca.Function:
    """The step looped over CHUNK samples: (x0, P0, D, Q, R, lb, ub, floor, theta) ->
    (X[nx×CHUNK], P_end[nx×nx], Y[ny×CHUNK]). A padding sample (predict flag < 0,
    ``pack_rows``) holds x and P, so P_end is the covariance after the record's last sample;
    the compiled loop (``loop_c``) stops at the first one instead."""
    held = [ca.MX.sym(n, *step.size_in(i)) for i, n in enumerate(STEP_INPUTS)]
    x_n, P_n, y = step(*held)
    pad = held[2][step.size1_in(2) - 1] < 0
    # not short-circuit: a Switch per sample made the VM 3x slower; if_else_zero sums are
    # NaN-safe (the padding's prediction may diverge)
    hold = ca.Function("hold", held, [ca.if_else(pad, held[0], x_n),
                                      ca.if_else(pad, held[1], P_n), y])
    acc = hold.mapaccum("acc", CHUNK, 2)
    args = [ca.MX.sym(n, *step.size_in(i)) for i, n in enumerate(STEP_INPUTS)]
    args[2] = ca.MX.sym("D", step.size1_in(2), CHUNK)
    X, P_all, Y = acc(*args)
    # dense outputs: the driver reads them as flat buffers (compiled.BufferedCall)
    outs = [ca.densify(e) for e in (X, P_all[:, (CHUNK - 1) * nx:], Y)]
    return ca.Function(name, args, outs,
                       list(STEP_INPUTS), ["X", "P_end", "Y"])


# ---- the record driver ---------------------------------------------------------------------
def source_files(model: Any, filter_module: str) -> list[Path] | None:
    """The files a filter's compiled loop is generated from (for the disk-cache key): this
    module, the filter module, the modules of the model's classes and the estune modules those
    import names from (e.g. the tyre formulas). None when a class has no source file."""
    import sys

    here = Path(__file__)
    paths = [here, Path(compiled.__file__), Path(loop_c.__file__),
             here.with_name(f"{filter_module}.py")]
    for cls in type(model).__mro__:
        if cls is object:
            continue
        try:
            paths.append(Path(inspect.getfile(cls)))
        except (TypeError, OSError):
            return None
        for value in vars(sys.modules[cls.__module__]).values():
            mod = getattr(value, "__module__", None)
            if isinstance(mod, str) and mod.startswith("estune.") and mod in sys.modules:
                file = getattr(sys.modules[mod], "__file__", None)
                if file:
                    paths.append(Path(file))
    return paths


def check_sampling(model: Any, dataset: Any) -> None:
    if abs(dataset.dt - model.Ts) > 1e-6 * max(1.0, model.Ts):
        raise ValueError(f"dataset.t: sample time {dataset.dt:g} s differs from the model's "
                         f"Ts = {model.Ts:g} s (build the model with Ts=dataset.dt)")


def pack_rows(U: np.ndarray, Z: np.ndarray, T_pad: int) -> np.ndarray:
    """Per-sample data rows d = [u_prev; u; z; predict] of R realisations (U: R×T×nu,
    Z: R×T×nz) as one R×T_pad×nd array, padded to T_pad (padding: repeated last input,
    missing measurement, predict flag −1: the loop stops or holds there, ``chunk_loop``).
    Row-major, so a chunk of it is the column-major D the compiled loop reads."""
    R, T, nu = U.shape
    nz = Z.shape[2]
    D = np.empty((R, T_pad, 2 * nu + nz + 1))
    D[:, 0, :nu] = U[:, 0]
    D[:, 1:T, :nu] = U[:, :-1]
    D[:, :T, nu:2 * nu] = U
    D[:, :T, 2 * nu:2 * nu + nz] = Z
    D[:, :, -1] = 1.0
    D[:, 0, -1] = 0.0
    if T_pad > T:
        D[:, T:, :nu] = U[:, -1:]
        D[:, T:, nu:2 * nu] = U[:, -1:]
        D[:, T:, 2 * nu:-1] = np.nan
        D[:, T:, -1] = -1.0
    return D


def pack_data(U: np.ndarray, Z: np.ndarray, T_pad: int) -> np.ndarray:
    """Per-sample data columns d = [u_prev; u; z; predict] of one record, padded to T_pad
    (nd × T_pad; see ``pack_rows``)."""
    return pack_rows(U[None], Z[None], T_pad)[0].T.copy()


def run_filter(name: str, model: Any, datasets: Sequence[Any], config: FilterConfig,
               x0s: Sequence[np.ndarray | None],
               build_step: Callable[[dict[str, bool]], ca.Function],
               options: dict[str, Any], theta: np.ndarray) -> list[Trace]:
    """Run the compiled filter over one or more records of equal length (Monte Carlo).
    ``build_step(structure)`` builds the step for the covariances' structure
    (``covariances``: which of Q, R are diagonal), which is part of the cache key.

    The per-call work around the compiled loop is a few numpy operations on whole arrays:
    the data rows are packed once, each chunk is one copy into the loop's input buffer and
    one out of its outputs, and the traces are views of the output arrays (no per-sample
    Python)."""
    nx, nz = model.nx, model.nz
    if len(datasets) == 0:
        return []
    if len(datasets) != len(x0s):
        raise ValueError(f"x0s: {len(x0s)} initial states for {len(datasets)} datasets")
    P0, Q, R, structure = covariances(config, nx, nz)
    if config.clip_to_bounds:
        lb, ub = model.x_lower, model.x_upper
    else:
        lb, ub = np.full(nx, -np.inf), np.full(nx, np.inf)
    floor = config.jitter * np.maximum(np.abs(model.x_nominal), 1e-300) ** 2
    cols = []
    for ds in datasets:
        check_sampling(model, ds)
        b = bind(model, ds)
        cols.append((b.U, b.Z))
    T = cols[0][0].shape[0]
    if any(U.shape[0] != T for U, _ in cols):
        # records of different lengths cannot share one map: run them one by one
        return [run_filter(name, model, [d], config, [x], build_step, options, theta)[0]
                for d, x in zip(datasets, x0s, strict=True)]
    X0 = np.stack([initial_state(model, d, config, x) for d, x in zip(datasets, x0s,
                                                                   strict=True)])
    n_real = len(datasets)
    n_chunks = math.ceil(T / CHUNK)
    T_pad = n_chunks * CHUNK

    key = {"filter": name, "model": model.name, "class": type(model).__qualname__,
           "params": model.p.model_dump(mode="json"), "Ts": model.Ts,
           "substeps": model.substeps, "chunk": CHUNK, **options, **structure,
           **model_identity(model)}

    def build(fname: str) -> ca.Function:
        return chunk_loop(build_step(structure), fname, nx)

    comp = get_compiled(key, build, jit=config.jit, sources=lambda: source_files(model, name),
                        generate=loop_c.write_chunk_loop)
    fn = comp.fn if n_real == 1 else compiled.mapped(comp.fn, n_real, MC_THREADS)
    # realisation r's rows; its chunk c is the block [r, c*CHUNK:(c+1)*CHUNK]
    if n_real == 1:
        D_all = pack_rows(cols[0][0][None], cols[0][1][None], T_pad)
    else:
        D_all = pack_rows(np.stack([U for U, _ in cols]), np.stack([Z for _, Z in cols]), T_pad)
    ny = fn.size1_out(2)
    X_all = np.empty((n_real, T_pad, nx))
    Y_all = np.empty((n_real, T_pad, ny))
    with compiled.pooled(fn) as call:
        # column-major buffers seen row-major: realisation-major blocks (see the docstring of
        # chunk_loop for the shapes; P blocks come out transposed, P is symmetric)
        x_in = call.arg(0).reshape(n_real, nx)
        P_in = call.arg(1).reshape(n_real, nx, nx)
        D_in = call.arg(2).reshape(n_real, CHUNK, -1)
        for i, v in ((3, Q.T), (4, R.T), (5, lb), (6, ub), (7, floor), (8, theta)):
            call.arg(i).reshape(n_real, -1)[:] = np.ravel(v)
        X_out = call.res(0).reshape(n_real, CHUNK, nx)
        P_out = call.res(1)
        Y_out = call.res(2).reshape(n_real, CHUNK, ny)
        x_in[:] = X0
        P_in[:] = P0.T
        t0, c0 = time.perf_counter(), time.process_time()
        for c in range(n_chunks):
            sl = slice(c * CHUNK, (c + 1) * CHUNK)
            D_in[:] = D_all[:, sl]
            call.evaluate()
            X_all[:, sl] = X_out
            Y_all[:, sl] = Y_out
            x_in[:] = X_out[:, -1]
            call.arg(1)[:] = P_out
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
        P_end = P_out.reshape(n_real, nx, nx).transpose(0, 2, 1).copy()
    traces = []
    for r in range(n_real):
        Y = Y_all[r, :T]
        s = Y[:, -1]
        status = np.where(np.isfinite(s), s, 0).astype(np.int64)
        traces.append(Trace(
            estimator=name, state_names=model.state_names(), x_hat=X_all[r, :T],
            x_std=Y[:, :nx].copy(), innovations=Y[:, nx:nx + nz].copy(),
            nis=Y[:, nx + nz].copy(), residuals=Y[:, nx + nz + 1:nx + 2 * nz + 1].copy(),
            status=status, time_per_sample_s=elapsed / (T * n_real), setup_s=comp.setup_s,
            extra={"backend": comp.backend, "cache": comp.cache, "batch": n_real,
                   # process CPU time (all threads) per sample of the loop
                   "cpu_per_sample_s": cpu / (T * n_real),
                   "P_final": P_end[r]}))
    return traces
