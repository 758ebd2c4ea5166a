"""MHE speed on the battery problem (N = 20): our solver paths against a plain CasADi/IPOPT
MHE without warm start, same data, window and weights, in one process; NNMHE inference."""

from __future__ import annotations

import os
import time
from typing import Any

import casadi as ca
import numpy as np
from estune.estimators import mhe

TITLE = ("MHE: compiled Gauss–Newton, sqpmethod (qrqp, HPIPM), FATROP, IPOPT vs a plain IPOPT "
         "MHE and do-mpc (battery, N = 20; EV, N = 10)")

#: our NLP solver paths, side by side (fatrop and sqp+hpipm exploit the stage structure)
SOLVERS: dict[str, dict[str, Any]] = {
    "gn": {"solver": "gn"},
    "sqp+qrqp": {"solver": "sqp"},
    "sqp+hpipm": {"solver": "sqp", "qpsol": "hpipm"},
    "fatrop": {"solver": "fatrop"},
    "ipopt": {"solver": "ipopt"},
}

N = 20
RHO = [1e-8, 10.0, 1e-8, 1e-8, 1e-8]  # the thesis tuning (T9.2)


def _plain_ipopt(model: Any, U: np.ndarray, Z: np.ndarray, x0: np.ndarray,
                 plugin: str = "ipopt", n: int = N, rho: Any = None,
                 q: Any = None) -> tuple[np.ndarray, float, int, float]:
    """A straightforward MHE: one nlpsol (multiple shooting, bounds) with the window data as
    parameters, every solve started from the arrival prior repeated along the window (no
    shifted warm start), fixed arrival weight diag(rho), measurement weight diag(q) (default
    identity), exact Hessian. Windows start once n+1 samples exist; before that the estimate
    is the initial state propagated. ``plugin``: ipopt, or sqpmethod with qrqp. Returns
    (estimates, wall s/sample, failed solves, CPU s/sample) over the solved windows."""
    N = n
    nx, nu, nz = model.nx, model.nu, model.nz
    X = ca.SX.sym("X", nx, N + 1)
    xb = ca.SX.sym("xb", nx)
    Zp = ca.SX.sym("Z", nz, N + 1)
    Up = ca.SX.sym("U", nu, N + 1)
    d = model.x_nominal
    J = ca.sumsqr(ca.sqrt(ca.DM(RHO if rho is None else rho)) * (X[:, 0] - xb))
    sq = ca.sqrt(ca.DM(np.ones(nz) if q is None else q))
    g = []
    for s in range(N + 1):
        J += ca.sumsqr(sq * (Zp[:, s] - model.H(X[:, s], Up[:, s])))
        if s < N:
            g.append((X[:, s + 1] - model.F(X[:, s], Up[:, s])) / d)
    opts: dict[str, Any] = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    if plugin == "sqpmethod":
        opts = {"print_time": False, "qpsol": "qrqp", "print_header": False,
                "print_iteration": False, "print_status": False, "error_on_fail": False,
                "qpsol_options": {"print_iter": False, "print_header": False,
                                  "error_on_fail": False}}
    solver = ca.nlpsol("plain", plugin, {"x": ca.vec(X), "p": ca.vertcat(xb, ca.vec(Zp),
                                                                        ca.vec(Up)),
                                         "f": J, "g": ca.vertcat(*g)}, opts)
    lbx = np.tile(model.x_lower, N + 1)
    ubx = np.tile(model.x_upper, N + 1)
    T = U.shape[0]
    Xh = model.simulate(x0, U)
    first = x0.copy()
    failed = 0
    t0, c0 = time.perf_counter(), time.process_time()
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
    return Xh, per, failed, (time.process_time() - c0) / (T - N)


def run(quick: bool = False) -> str:
    from estune.data.simulate import simulate
    from estune.models import get_model

    # the T9.2 record (random-walk current, drifting parameters, ≈ 1.1 mV noise), thesis x0
    T = 300 if quick else 3000
    ds = simulate("battery-soc", seed=0, noise=0.0003, duration=10.0 * (T - 1))
    model = get_model("battery")
    x0 = np.array([0.0, 0.9, 0.05, 0.05, 500.0])
    rows = []
    for solver, kw in SOLVERS.items():
        cfg = mhe.Config(N=N, rho=RHO, x0=x0.tolist(), **kw)
        mhe.run(model, ds.slice(0, 40), cfg)  # build/compile once (disk cache for gn)
        t0 = time.process_time()
        tr = mhe.run(model, ds, cfg)
        cpu = (time.process_time() - t0) / T
        err = tr.x_hat[N:, 1] - ds.X[N:, 1]
        rows.append((f"estune MHE, {solver}", tr.time_per_sample_s, cpu, tr.setup_s,
                     float(np.sqrt(np.mean(err**2))), tr.failed_samples))
    Xp, per, failed, cpu = _plain_ipopt(model, ds.U, ds.Z, x0)
    err = Xp[N:, 1] - ds.X[N:, 1]
    rows.append(("plain CasADi/IPOPT MHE, no warm start", per, cpu, float("nan"),
                 float(np.sqrt(np.mean(err**2))), failed))
    T_dm = 100 if quick else 300
    short = ds.slice(0, T_dm)
    try:
        Xd, wall_d, cpu_d, setup_d = _do_mpc(model, short, x0)
        err = Xd[N:, 1] - short.X[N:, 1]
        rows.append(((f"do-mpc MHE (IPOPT, collocation-free discrete model), first {T_dm} "
                     "samples"), wall_d, cpu_d, setup_d, float(np.sqrt(np.mean(err**2))), 0))
        cfg = mhe.Config(N=N, rho=RHO, solver="gn", x0=x0.tolist())
        tr = mhe.run(model, short, cfg)
        err = tr.x_hat[N:, 1] - short.X[N:, 1]
        rows.append((f"estune MHE, gn, same first {T_dm} samples", tr.time_per_sample_s,
                     float("nan"), tr.setup_s, float(np.sqrt(np.mean(err**2))),
                     tr.failed_samples))
    except ImportError:
        pass
    nn_row = _nnmhe_row(model, ds, x0, quick)
    ev_lines = _ev_rows(quick)
    lines = [f"## {TITLE}", "",
             (f"Simulated battery record of T9.2 ({T} samples, Ts = 10 s, 1.1 mV noise, "
             f"x0 = [0, 0.9, 0.05, 0.05, 500]), N = {N}, "
             f"ρ = {RHO}, Q = 1. Time per sample: wall clock of the run (setup excluded) and "
             "process CPU time; SOC RMSE against the truth over samples ≥ N. The gn setup is a "
             "disk-cache load after the first build."), "",
             "| estimator | wall s/sample | CPU s/sample | setup [s] | SOC RMSE | failed |",
             "|---|---|---|---|---|---|"]
    for name, wall, cpu, setup, rmse, fail in rows:
        lines.append(f"| {name} | {wall:.3e} | {cpu:.3e} | {setup:.2f} | {rmse:.3e} | {fail} |")
    if nn_row:
        lines.append(nn_row)
    lines += ["", ("do-mpc: discrete model x+ = F(x, u) (the same F), U_t measured with noise "
              "weight 1, the current as a noise-free measurement (do-mpc estimates inputs), "
              "arrival weight diag(ρ), n_horizon = N + 1 measurements, IPOPT defaults, its "
              "own warm start. Run on a shorter record because it is slow."), ""]
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return "\n".join(lines + ev_lines) + f"\nLoad average after the run: {load}.\n"


#: the MHE rows of jobs/ev-friction-sim.yaml (issue 3's target: ≤ 1 ms per sample)
EV_ROWS = {
    "thesis weights": {"Q": [0.1, 1.0, 1.0, 1.0, 1.0]},
    "wheel-weighted, EKF arrival": {"Q": [0.1, 1e4, 1e4, 1e4, 1e4], "arrival": "ekf",
                                    "arrival_Q": [1e-6] * 5 + [1e-4]},
}


def _ev_rows(quick: bool) -> list[str]:
    """The gn MHE on the EV friction problem as jobs/ev-friction-sim.yaml runs it: 6 states,
    Ts = 2 ms, 10 RK4 sub-steps, N = 10, 3 GN iterations; one seeded record, noise 0.01 on v."""
    from estune.data.simulate import simulate
    from estune.models import get_model

    duration = 2.0 if quick else 8.0
    ds = simulate("ev-friction", seed=0, noise=0.01, duration=duration, substeps=10,
                  mu_profile_kind="ramp", mu_dry=1.0, mu_wet=0.5, ramp_time=1.0,
                  noise_channels=["v"])
    model = get_model("ev_longitudinal", Ts=0.002, substeps=10)
    x0 = np.array([0.8, 2.5, 2.5, 2.5, 2.5, 0.7])  # a start inside the job's x0 box
    lines = [(f"EV friction level (ev_longitudinal, Ts = 2 ms, 10 RK4 sub-steps, {ds.T} "
              "samples, noise 0.01 on v, x0 = [0.8, 2.5, 2.5, 2.5, 2.5, 0.7]), the MHE rows "
              "of jobs/ev-friction-sim.yaml: gn, N = 10, 3 iterations, P = diag(1, 1, 1, 1, "
              "1, 100); the NLP solvers (to convergence) on the thesis weights, on the first "
              "samples only (and gn beside them). μp ARMSE over the last 1000 samples (the "
              "short rows: the last half). Issue 3 target: ≤ 1 ms per sample (thesis Table "
              "8.4: 12.7 ms)."), "",
             ("| estimator | wall s/sample | CPU s/sample | setup [s] | μp ARMSE | failed | "
              "max rel. dev. |"),
             "|---|---|---|---|---|---|---|"]
    # the NLP solvers are slow here (10 RK4 sub-steps expanded in the NLP): the first
    # T_nlp samples (constant μp before the ramp at 1 s: a timing row), beside gn on them
    T_nlp = 101 if quick else 201
    short = ds.slice(0, T_nlp)
    runs = [(f"gn, {label}", {"solver": "gn", "max_iter": 3, **extra}, ds, 1000)
            for label, extra in EV_ROWS.items()]
    # IPOPT first: the reference of the deviation column
    nlp = {"ipopt": SOLVERS["ipopt"], **{k: v for k, v in SOLVERS.items() if k != "ipopt"},
           "sqp+qrqp, Gauss–Newton Hessian": {"solver": "sqp",
                                                         "hessian": "gauss_newton"},
           "sqp+hpipm, Gauss–Newton Hessian": {"solver": "sqp", "qpsol": "hpipm",
                                               "hessian": "gauss_newton"},
           "ipopt, Gauss–Newton Hessian": {"solver": "ipopt", "hessian": "gauss_newton"}}
    runs += [(f"{name}, thesis weights, first {T_nlp} samples",
              {**kw, **EV_ROWS["thesis weights"], **({"max_iter": 3} if name == "gn" else {})},
              short, T_nlp // 2)
             for name, kw in nlp.items()]
    cpus: dict[str, float] = {}
    ref = None
    model5 = get_model("ev_longitudinal", Ts=0.002, substeps=5)
    runs.insert(1, ("gn, thesis weights, estimator model with 5 RK4 sub-steps",
                    {"solver": "gn", "max_iter": 3, **EV_ROWS["thesis weights"]}, ds, 1000))
    gn_iters = {}
    for label, kw, data, last in runs:
        cfg = mhe.Config(N=10, P=[1.0] * 5 + [100.0], **kw)
        mdl = model5 if "5 RK4" in label else model
        if kw["solver"] == "gn":
            mhe.run(mdl, data.slice(0, 30), cfg, x0=x0)  # compile once (disk cache)
        t0 = time.process_time()
        tr = mhe.run(mdl, data, cfg, x0=x0)
        if kw["solver"] == "gn":
            gn_iters[label] = float(np.mean(tr.iterations))
        # the NLP paths time their solve loop (their setup builds the NLP on every run)
        cpu = tr.extra.get("cpu_per_sample_s", (time.process_time() - t0) / data.T)
        cpus[label] = cpu
        if label.startswith("ipopt, thesis"):
            ref = tr.x_hat
        dev = "" if ref is None or data is not short else \
            f"{float(np.max(np.abs(tr.x_hat - ref) / np.max(np.abs(ref), axis=0))):.1e}"
        err = tr.x_hat[-last:, 5] - data.X[-last:, 5]
        lines.append(f"| estune MHE, {label} | {tr.time_per_sample_s:.3e} | {cpu:.3e} | "
                     f"{tr.setup_s:.2f} | {float(np.sqrt(np.mean(err**2))):.3e} | "
                     f"{tr.failed_samples} | {dev} |")
        print(f"  ev {label}: {1e3 * cpu:.2f} ms/sample CPU", flush=True)
    wp = [1.0] * 5 + [100.0]
    for plugin, name in (("sqpmethod", "sqpmethod+qrqp"), ("ipopt", "IPOPT")):
        Xp, per, failed, cpu = _plain_ipopt(model, short.U, short.Z, x0, plugin, 10, wp,
                                            EV_ROWS["thesis weights"]["Q"])
        cpus[f"plain {name}"] = cpu
        err = Xp[-(T_nlp // 2):, 5] - short.X[-(T_nlp // 2):, 5]
        dev = "" if ref is None else \
            f"{float(np.max(np.abs(Xp[10:] - ref[10:]) / np.max(np.abs(ref), axis=0))):.1e}"
        lines.append(f"| plain CasADi {name} MHE (exact Hessian, no warm start), first "
                     f"{T_nlp} samples | {per:.3e} | {cpu:.3e} | nan | "
                     f"{float(np.sqrt(np.mean(err**2))):.3e} | {failed} | {dev} |")
    sq = cpus[f"sqp+qrqp, Gauss–Newton Hessian, thesis weights, first {T_nlp} samples"]
    ex = cpus[f"sqp+qrqp, thesis weights, first {T_nlp} samples"]
    lines += ["", (f"Peer ratios (CPU): plain sqpmethod+qrqp / estune sqp+qrqp with the "
                   f"Gauss–Newton Hessian = {cpus['plain sqpmethod+qrqp'] / sq:.2f}× (exact "
                   f"Hessian: {cpus['plain sqpmethod+qrqp'] / ex:.2f}×; issue 17 goal ≥ 2×); "
                   f"plain IPOPT / estune gn (thesis weights, whole record) = "
                   f"{cpus['plain IPOPT'] / cpus['gn, thesis weights']:.0f}×. Max rel. dev.: "
                   "max over states of max_k |x − x_ipopt| / max_k |x_ipopt| against estune "
                   "IPOPT (exact Hessian) on the same samples (the plain peers from sample N "
                   "on). The exact-Hessian sqp+qrqp goes through the second derivatives of 10 "
                   "RK4 sub-steps per interval and its indefinite QPs; the Gauss–Newton "
                   "Hessian (`hessian: gauss_newton`, 2 JᵀWJ of the residuals) needs first "
                   "derivatives only and is positive semidefinite.")]
    from estune.estimators.mhe_problem import ModelFunctions

    fa10 = ModelFunctions(model).FA.n_instructions()
    fa5 = ModelFunctions(model5).FA.n_instructions()
    it = gn_iters["gn, thesis weights"]
    lines += ["", (f"gn's floor: a GN iteration evaluates the RK4 step and its variational "
                   f"Jacobian (`ModelFunctions.FA`) once per interval, N = 10 calls of {fa10} "
                   f"generated instructions at 10 sub-steps ({fa5} at 5; the filters section "
                   "times one such call at 1 and 5 sub-steps, ≈ 2 µs per sub-step here); "
                   f"the thesis-weight run takes {it:.2f} iterations per sample on average, so "
                   f"its model work alone is ≈ {it * 10 * fa10 / 1e3:.0f}k instructions "
                   "per sample before the gate, arrival and covariance. The issue's 0.1 ms "
                   "per sample is out of reach at 10 sub-steps and 3 iterations on this "
                   "machine; the 5-sub-step estimator model row shows the cost halving.")]
    return [*lines, ""]


def _do_mpc(model: Any, ds: Any, x0: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    import warnings

    import do_mpc

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dm = do_mpc.model.Model("discrete", "SX")
        x = dm.set_variable("_x", "x", (model.nx, 1))
        u = dm.set_variable("_u", "u", (model.nu, 1))
        dm.set_rhs("x", model.F(x, u))
        dm.set_meas("U_t", model.H(x, u), meas_noise=True)
        dm.set_meas("u_meas", u, meas_noise=False)
        dm.setup()
        est = do_mpc.estimator.MHE(dm)
        est.settings.n_horizon = N + 1
        est.settings.t_step = model.Ts
        est.settings.meas_from_data = True
        est.settings.store_full_solution = False
        est.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
        est.set_default_objective(np.diag(RHO), np.eye(model.nz))
        est.bounds["lower", "_x", "x"] = model.x_lower
        est.bounds["upper", "_x", "x"] = model.x_upper
        est.setup()
        est.x0 = x0
        est.set_initial_guess()
        setup = time.perf_counter() - t0
        T = ds.T
        X = np.empty((T, model.nx))
        t0 = time.perf_counter()
        c0 = time.process_time()
        for k in range(T):
            y = np.concatenate([ds.Z[k], ds.U[k]])
            X[k] = np.asarray(est.make_step(y)).ravel()
    return X, (time.perf_counter() - t0) / T, (time.process_time() - c0) / T, setup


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
