"""Bootstrap (SIR) particle filter: particles propagated through the model's F with Gaussian
process noise, weighted by a Gaussian likelihood of z under H, resampled when the effective
sample size falls below a fraction of the particle count.

- Resampling: ``systematic`` (one uniform offset, N evenly spaced pointers) or ``residual``
  (floor(N w_i) copies, the rest drawn multinomially from the residual weights).
- Roughening (Gordon et al. 1993) after each resampling for augmented parameters (states with
  zero dynamics, found by evaluating F, or the ``roughen`` list): jitter of std
  ``K · spread_i · N^(-1/nx)``, so parameters whose process noise is ~0 keep particle diversity.
- Batched over particles: one CasADi ``map`` of F and of H per sample.
- Time convention as the Kalman filters: ``x_hat[0]`` is the prior N(x0, P0) updated with z[0];
  then predict with u[k−1] and update with z[k], u[k]. Innovations are z − h(x̄⁻) at the
  predicted mean, NIS against the particles' predicted output covariance plus R.
- Flags: NaN/Inf channels are skipped (MISSING_MEASUREMENT); non-finite particles get zero
  weight and, when no particle has a finite likelihood, the sample keeps the prediction
  (NONFINITE); an estimate clipped to the state bounds is CLIPPED.
- Seeded: ``run(..., seed=)`` (the job's run seed, ``CAPABILITIES.uses_seed``) else ``seed``.
"""

from __future__ import annotations

import time
from typing import Any, Literal

import casadi as ca
import numpy as np

from ..data.binding import bind
from .base import (
    EstimatorConfig,
    MatrixSpec,
    Status,
    Trace,
    as_matrix,
    initial_state,
)
from .capabilities import Capabilities
from .compiled import BufferedCall, get_compiled, model_identity
from .fields import setting


class Config(EstimatorConfig):
    """Bootstrap SIR particle filter (systematic/residual resampling, ESS trigger, roughening
    of augmented parameters)."""

    estimator: Literal["pf"] = "pf"
    particles: int = setting(500, ge=10, le=200_000, kind="count", range=(50, 5000),
                             scale="log", description="number of particles")
    P0: MatrixSpec = setting(kind="covariance", dim="states", scale="log", definite="positive",
                             description="covariance of the initial particle cloud around x0")
    Q: MatrixSpec = setting(kind="covariance", dim="states", scale="log",
                            definite="semidefinite",
                            description="process-noise covariance added to each particle per "
                                        "step")
    R: MatrixSpec = setting(kind="covariance", dim="outputs", scale="log", definite="positive",
                            description="measurement-noise covariance of the likelihood")
    resampling: Literal["systematic", "residual"] = setting(
        "systematic", kind="choice", description="resampling scheme")
    ess_threshold: float = setting(
        0.5, gt=0, le=1, kind="scalar", range=(0.05, 1.0), scale="linear",
        description="resample when the effective sample size is below this fraction of the "
                    "particles (1 = every sample)")
    roughening: float = setting(
        0.2, ge=0, kind="scalar", range=(0.0, 1.0), scale="linear",
        description="roughening constant K: after resampling, the roughened states get jitter "
                    "of std K · (particle spread) · N^(-1/nx); 0 = none")
    roughen: list[str] | None = setting(
        None, kind="choice",
        description="states to roughen; None = the states with zero dynamics (augmented "
                    "parameters)")
    clip_to_bounds: bool = setting(True, kind="flag", advanced=True,
                                   description="clip particles and estimates to the state "
                                               "bounds")
    jit: bool = setting(True, kind="flag", advanced=True, description=(
        "compile the particle-mapped F and H with the system C compiler (cached; falls back "
        "to CasADi's VM without one)"))
    seed: int = setting(0, ge=0, kind="count",
                        description="random seed when the run is not given one (a job passes "
                                    "its run seed)")


CAPABILITIES = Capabilities(uses_seed=True)


def systematic(w: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices of N draws: pointers (u + i)/N, u ~ U[0, 1), into the cumulative weights."""
    n = w.size
    c = np.cumsum(w)
    c[-1] = 1.0  # guard against round-off
    return np.searchsorted(c, (rng.random() + np.arange(n)) / n)


def residual(w: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """floor(N w_i) copies of i, the remaining draws multinomial on the residual weights."""
    n = w.size
    copies = np.floor(n * w).astype(np.int64)
    idx = np.repeat(np.arange(n), copies)
    rest = n - idx.size
    if rest > 0:
        r = n * w - copies
        c = np.cumsum(r / r.sum())
        c[-1] = 1.0
        idx = np.concatenate([idx, np.searchsorted(c, rng.random(rest))])
    return idx


_RESAMPLE = {"systematic": systematic, "residual": residual}


def augmented_states(model: Any, rng: np.random.Generator) -> list[int]:
    """States with zero dynamics (F_i(x, u) = x_i) at a few points inside the bounds."""
    lo = np.where(np.isfinite(model.x_lower), model.x_lower, model.x_nominal - 1.0)
    hi = np.where(np.isfinite(model.x_upper), model.x_upper, model.x_nominal + 1.0)
    X = lo[:, None] + (hi - lo)[:, None] * rng.random((model.nx, 4))
    U = rng.standard_normal((model.nu, 4))
    Xn = np.asarray(model.F.map(4)(X, U))
    return [i for i in range(model.nx) if np.allclose(Xn[i], X[i], rtol=0, atol=1e-12)]


def particle_maps(model: Any, n: int, jit: bool) -> tuple[Any, Any, float]:
    """F and H mapped over n particles (columns), each compiled and cached like the Kalman
    loops (only the model and n are baked in; MX keeps the map a loop in the C code)."""
    base = {"filter": "pf_map", "model": model.name, "class": type(model).__qualname__,
            "params": model.p.model_dump(mode="json"), "Ts": model.Ts,
            "substeps": model.substeps, "particles": n, **model_identity(model)}
    fns, setup = [], 0.0
    for which, fn in (("F", model.F), ("H", model.H)):
        def build(name: str, fn: ca.Function = fn) -> ca.Function:
            X, u = ca.MX.sym("X", model.nx, n), ca.MX.sym("u", model.nu)
            return ca.Function(name, [X, u], [fn.map(n)(X, u)], ["X", "u"], ["Y"])

        comp = get_compiled({**base, "map": which}, build, jit=jit)
        call = BufferedCall(comp.fn)  # numpy in and out without DM conversions
        fns.append(lambda X, u, call=call: call(X, u)[0])
        setup += comp.setup_s
    return fns[0], fns[1], setup


def _loglik(zp: np.ndarray, z: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Gaussian log-likelihood (up to a constant) of z for each particle's output zp (nz×N)."""
    e = np.linalg.solve(L, z[:, None] - zp) if L.size > 1 else (z[:, None] - zp) / L
    return -0.5 * np.sum(e * e, axis=0)


def run(model: Any, dataset: Any, config: Config, x0: np.ndarray | None = None,
        seed: int | None = None) -> Trace:
    t_setup = time.perf_counter()
    nx, nz, n = model.nx, model.nz, config.particles
    P0 = as_matrix(config.P0, nx, "P0")
    Q = as_matrix(config.Q, nx, "Q")
    R = as_matrix(config.R, nz, "R")
    names = model.state_names()
    if config.roughen is not None:
        unknown = [s for s in config.roughen if s not in names]
        if unknown:
            raise ValueError(f"roughen: model {model.name!r} has no state(s) {unknown}")
    rng = np.random.default_rng(config.seed if seed is None else seed)
    rough = ([names.index(s) for s in config.roughen] if config.roughen is not None
             else augmented_states(model, np.random.default_rng(0)))
    xm = initial_state(model, dataset, config, x0)
    b = bind(model, dataset)
    U, Z = np.asarray(b.U, dtype=float), np.asarray(b.Z, dtype=float)
    T = Z.shape[0]
    F, H, compile_s = particle_maps(model, n, config.jit)
    h_point = BufferedCall(model.H)

    def Hm(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return h_point(x, u)[0]
    lo, hi = model.x_lower[:, None], model.x_upper[:, None]
    sq0 = _sqrt_psd(P0)
    sqQ = _sqrt_psd(Q)
    rough_std = np.zeros(nx)
    x_hat, x_std = np.empty((T, nx)), np.empty((T, nx))
    innov, resid = np.full((T, nz), np.nan), np.full((T, nz), np.nan)
    nis, status = np.full(T, np.nan), np.zeros(T, dtype=np.int64)
    ess_out = np.empty(T)
    resampled = 0
    setup = time.perf_counter() - t_setup

    t0 = time.perf_counter()
    X = xm[:, None] + sq0 @ rng.standard_normal((nx, n))
    logw = np.full(n, -np.log(n))
    for k in range(T):
        flags = 0
        if k > 0:
            Xp = F(X, U[k - 1]) + sqQ @ rng.standard_normal((nx, n))
            X = np.where(np.isfinite(Xp), Xp, X)  # a non-finite particle keeps its state...
            logw = np.where(np.all(np.isfinite(Xp), axis=0), logw, -np.inf)  # ...weightless
        if config.clip_to_bounds:
            X = np.clip(X, lo, hi)
        w_pred = _normalised(logw)
        if w_pred is None:  # every particle went non-finite: restart the cloud at the mean
            flags |= Status.NONFINITE
            X = x_hat[k - 1][:, None] + sqQ @ rng.standard_normal((nx, n)) if k else X
            logw, w_pred = np.full(n, -np.log(n)), np.full(n, 1.0 / n)
        x_pred = X @ w_pred
        z, u = Z[k], U[k]
        seen = np.isfinite(z)
        if not seen.all():
            flags |= Status.MISSING_MEASUREMENT
        w = w_pred
        if seen.any():
            Zp = H(X, u)
            zbar = Hm(x_pred, u).ravel()
            nu = z[seen] - zbar[seen]
            innov[k, seen] = nu
            Rs = R[np.ix_(seen, seen)]
            dz = Zp[seen] - (Zp[seen] @ w_pred)[:, None]
            S = (dz * w_pred) @ dz.T + Rs
            try:
                nis[k] = float(nu @ np.linalg.solve(S, nu))
            except np.linalg.LinAlgError:
                flags |= Status.SINGULAR_S
            with np.errstate(invalid="ignore", over="ignore"):
                ll = _loglik(Zp[seen], z[seen], np.linalg.cholesky(Rs))
            ll = np.where(np.isfinite(ll), ll, -np.inf)
            w_upd = _normalised(logw + ll)
            if w_upd is None:  # no particle explains z: keep the prediction
                flags |= Status.NONFINITE
            else:
                logw, w = np.log(np.maximum(w_upd, 1e-300)), w_upd
        mean = X @ w
        var = ((X - mean[:, None]) ** 2) @ w
        if config.clip_to_bounds:
            clipped = np.clip(mean, model.x_lower, model.x_upper)
            if np.any(clipped != mean):
                flags |= Status.CLIPPED
            mean = clipped
        x_hat[k], x_std[k] = mean, np.sqrt(np.maximum(var, 0.0))
        if seen.any():
            resid[k] = z - Hm(mean, u).ravel()
        ess = 1.0 / float(np.sum(w * w))
        ess_out[k] = ess
        if ess < config.ess_threshold * n:
            idx = _RESAMPLE[config.resampling](w, rng)
            X = X[:, idx]
            logw = np.full(n, -np.log(n))
            resampled += 1
            if rough and config.roughening > 0:
                spread = X[rough].max(axis=1) - X[rough].min(axis=1)
                rough_std[rough] = config.roughening * spread * n ** (-1.0 / nx)
                X[rough] += rough_std[rough][:, None] * rng.standard_normal((len(rough), n))
        status[k] = flags
    elapsed = time.perf_counter() - t0
    return Trace(estimator="pf", state_names=names, x_hat=x_hat, x_std=x_std,
                 innovations=innov, nis=nis, residuals=resid, status=status,
                 time_per_sample_s=elapsed / max(T, 1), setup_s=setup,
                 extra={"ess": ess_out, "resampled": resampled,
                        "roughened": [names[i] for i in rough]})


def _normalised(logw: np.ndarray) -> np.ndarray | None:
    """exp(logw) / sum, through the max for range; None when no weight is finite."""
    m = np.max(logw)
    if not np.isfinite(m):
        return None
    w = np.exp(logw - m)
    return w / w.sum()  # type: ignore[no-any-return]


def _sqrt_psd(A: np.ndarray) -> np.ndarray:
    """A square root S with S Sᵀ = A for a PSD A (Cholesky, eigen-decomposition if singular)."""
    try:
        return np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(A)
        return V * np.sqrt(np.maximum(w, 0.0))  # type: ignore[no-any-return]

