"""MHE speed on the battery problem (N = 20): our solver paths against a plain CasADi/IPOPT
MHE without warm start, same data, window and weights, in one process; NNMHE inference."""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np
from estune.estimators import mhe

from .cases import battery_case

TITLE = "MHE: compiled Gauss–Newton, sqpmethod+qrqp, IPOPT vs a plain IPOPT MHE (battery, N = 20)"

N = 20
RHO = [1e-8, 10.0, 1e-8, 1e-8, 1e-8]  # the thesis tuning (T9.2)


def _plain_ipopt(model: Any, U: np.ndarray, Z: np.ndarray, x0: np.ndarray) -> tuple[
        np.ndarray, float, int]:
    """A straightforward MHE: one nlpsol (multiple shooting, bounds) with the window data as
    parameters, every solve started from the arrival prior repeated along the window (no
    shifted warm start), fixed arrival weight. Windows start once N+1 samples exist; before
    that the estimate is the initial state propagated."""
    nx, nu, nz = model.nx, model.nu, model.nz
    X = ca.SX.sym("X", nx, N + 1)
    xb = ca.SX.sym("xb", nx)
    Zp = ca.SX.sym("Z", nz, N + 1)
    Up = ca.SX.sym("U", nu, N + 1)
    d = model.x_nominal
    J = ca.sumsqr(ca.sqrt(ca.DM(RHO)) * (X[:, 0] - xb))
    g = []
    for s in range(N + 1):
        J += ca.sumsqr(Zp[:, s] - model.H(X[:, s], Up[:, s]))
        if s < N:
            g.append((X[:, s + 1] - model.F(X[:, s], Up[:, s])) / d)
    solver = ca.nlpsol("plain", "ipopt", {"x": ca.vec(X), "p": ca.vertcat(xb, ca.vec(Zp),
                                                                         ca.vec(Up)),
                                          "f": J, "g": ca.vertcat(*g)},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
    lbx = np.tile(model.x_lower, N + 1)
    ubx = np.tile(model.x_upper, N + 1)
    T = U.shape[0]
    Xh = model.simulate(x0, U)
    first = x0.copy()
    failed = 0
    t0 = time.perf_counter()
    for k in range(N, T):
        xbar = x0 if k == N else np.asarray(model.F(first, U[k - N - 1])).ravel()
        p = np.concatenate([xbar, Z[k - N:k + 1].ravel(), U[k - N:k + 1].ravel()])
        sol = solver(x0=np.tile(xbar, N + 1), p=p, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
        if not solver.stats()["success"]:
            failed += 1
        W = np.asarray(sol["x"]).reshape(N + 1, nx)
        first = W[0]
        Xh[k] = W[N]
    per = (time.perf_counter() - t0) / (T - N)
    return Xh, per, failed


def run(quick: bool = False) -> str:
    case = battery_case()
    model = case.model
    T = 300 if quick else 3000
    ds = case.dataset(T, seed=0)
    x0 = np.asarray(case.settings["x0"], dtype=float)
    rows = []
    for solver in ("gn", "sqp", "ipopt"):
        cfg = mhe.Config(N=N, rho=RHO, solver=solver, x0=x0.tolist())
        mhe.run(model, ds.slice(0, 40), cfg)  # build/compile once (disk cache for gn)
        t0 = time.process_time()
        tr = mhe.run(model, ds, cfg)
        cpu = (time.process_time() - t0) / T
        err = tr.x_hat[N:, 1] - ds.X[N:, 1]
        rows.append((f"estune MHE, {solver}", tr.time_per_sample_s, cpu, tr.setup_s,
                     float(np.sqrt(np.mean(err**2))), tr.failed_samples))
    t0 = time.process_time()
    Xp, per, failed = _plain_ipopt(model, ds.U, ds.Z, x0)
    cpu = (time.process_time() - t0) / (T - N)
    err = Xp[N:, 1] - ds.X[N:, 1]
    rows.append(("plain CasADi/IPOPT MHE, no warm start", per, cpu, float("nan"),
                 float(np.sqrt(np.mean(err**2))), failed))
    nn_row = _nnmhe_row(model, ds, x0, quick)
    lines = [f"## {TITLE}", "",
             (f"Battery case of `cases.py` ({T} samples, Ts = 10 s, 1 mV noise), N = {N}, "
             f"ρ = {RHO}, Q = 1. Time per sample: wall clock of the run (setup excluded) and "
             "process CPU time; SOC RMSE against the truth over samples ≥ N. The gn setup is a "
             "disk-cache load after the first build."), "",
             "| estimator | wall s/sample | CPU s/sample | setup [s] | SOC RMSE | failed |",
             "|---|---|---|---|---|---|"]
    for name, wall, cpu, setup, rmse, fail in rows:
        lines.append(f"| {name} | {wall:.3e} | {cpu:.3e} | {setup:.2f} | {rmse:.3e} | {fail} |")
    if nn_row:
        lines.append(nn_row)
    lines += ["", ("do-mpc's MHE is not in this table yet: its formulation estimates the inputs "
              "as decision variables measured through y, and the like-for-like set-up was not "
              "finished (issue 3)."), ""]
    return "\n".join(lines)


def _nnmhe_row(model: Any, ds: Any, x0: np.ndarray, quick: bool) -> str:
    """Batched NNMHE inference time on the same record (a 10-neuron net trained briefly on
    the gn MHE estimates: a timing, not an accuracy, figure)."""
    try:
        from estune.estimators import nnmhe
    except ImportError:
        return ""
    tr = mhe.run(model, ds, mhe.Config(N=N, rho=RHO, solver="gn", x0=x0.tolist()))
    cfg = nnmhe.TrainConfig(N=N, hidden=10, max_epochs=50 if quick else 300, patience=50)
    net, rep = nnmhe.train(model, ds.U, ds.Z, tr.x_hat, x0, cfg)
    Iv = nnmhe.information_vectors(model, ds.U, ds.Z,
                                   nnmhe.priors_from_estimates(model, tr.x_hat, ds.U, N), N, x0)
    net.forward(Iv[:10])
    t0 = time.perf_counter()
    c0 = time.process_time()
    net.forward(Iv)
    wall = (time.perf_counter() - t0) / len(Iv)
    cpu = (time.process_time() - c0) / len(Iv)
    return (f"| NNMHE 10 neurons, batched inference | {wall:.3e} | {cpu:.3e} | – | "
            f"R² val vs MHE {rep['val']['r2']['SOC']:.4f} | – |")
