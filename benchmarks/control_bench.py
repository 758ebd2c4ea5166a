"""Controllers on the quarter car at 100 Hz: estune's NMPC and HMPC against do-mpc.

The same closed loop for every controller: plant ``quarter_car`` (Magic Formula, Table
10.1; 20 RK4 sub-steps per 0.01 s), speed reference 20 → 25 m/s at 1 s and → 15 m/s at
2.5 s, STEPS samples from v = 20 m/s. Costs as in jobs/hmpc-quarter-car.yaml
(Q = 1e4, R = 0, S = 1e-3, N = 10) and the slip bounded to the stable branch:
- estune NMPC on the full model (IPOPT), the problem of the job;
- do-mpc 5.1 on the same discrete model (the same RK4 transition function, IPOPT with the
  same options, the slip as a hard nonlinear constraint, the reference as a time-varying
  parameter): the peer;
- estune HMPC with the chassis NMPC on sqpmethod + qrqp (the job's setting) and on IPOPT.
Per step: wall time (median, p95) and process CPU time (mean), which moves less with the
machine's load; setup (building the NLP) separately; the tracking RMSE as a check that the
controllers solve the same problem.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

TITLE = "Quarter-car NMPC / HMPC per-step compute vs do-mpc"
STEPS = 400


def _reference(t: np.ndarray) -> np.ndarray:
    from estune.control.references import stepped

    return stepped(t, [(0.0, 20.0), (1.0, 25.0), (2.5, 15.0)])[:, None]


def _loop(plant: Any, controller: Any, steps: int) -> dict[str, Any]:
    x = np.array([20.0, 20.0 / plant.p.r])
    wall, cpu, err = [], [], []
    for k in range(steps):
        t = k * plant.Ts
        w0, c0 = time.perf_counter(), time.process_time()
        u = controller(k, t, x)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
        err.append(x[0] - float(_reference(np.array([t]))[0, 0]))
        x = np.asarray(plant.F(x, u)).ravel()
    w = np.array(wall)
    c = np.array(cpu)
    return {"p50": float(np.median(w)), "p95": float(np.percentile(w, 95)),
            "cpu_mean": float(np.mean(cpu)), "rmse": float(np.sqrt(np.mean(np.square(err)))),
            # share of steps whose compute exceeds the sample time (the real-time budget)
            "over_wall": float(np.mean(w > plant.Ts)), "over_cpu": float(np.mean(c > plant.Ts))}


def _estune_nmpc(model: Any, solver: str = "ipopt") -> Any:
    import casadi as ca
    from estune.control.nmpc import NMPC, NMPCConfig, NMPCController, PathConstraint
    from estune.control.static_relation import StableBranch

    br = StableBranch(model.friction)
    x, u = model.symbols
    c = ca.Function("slip", [x, u], [model.derived(x, u)["slip"]])
    mpc = NMPC.from_model(model, NMPCConfig(N=10, Q=1e4, R=0.0, S=1e-3, solver=solver),
                          outputs=["v"], constraints=[PathConstraint(
                              c, np.array([br.lam_min]), np.array([br.lam_max]))])
    ctl = NMPCController(mpc, _reference, model.Ts)
    ctl.reset()
    return lambda k, t, xx: ctl(k, t, xx)[0]


def _estune_hmpc(model: Any, solver: str) -> Any:
    from estune.control.hmpc import QuarterCarHMPC, QuarterCarHMPCConfig
    from estune.control.nmpc import NMPCConfig
    from estune.control.pid import PIDConfig

    cfg = QuarterCarHMPCConfig(mpc=NMPCConfig(N=10, Q=1e4, R=0.0, S=1e-3, solver=solver),
                               pid=PIDConfig(kp=50.0, ki=100.0, u_min=-3000, u_max=3000))
    ctl = QuarterCarHMPC(model, cfg, _reference, model.Ts)
    return lambda k, t, xx: ctl(k, t, xx)[0]


def _do_mpc(model: Any) -> Any:
    import warnings

    import casadi as ca

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    from estune.control.static_relation import StableBranch

    br = StableBranch(model.friction)
    m = do_mpc.model.Model("discrete", "SX")
    v = m.set_variable("_x", "v")
    w = m.set_variable("_x", "omega")
    T = m.set_variable("_u", "T")
    m.set_variable("_tvp", "v_ref")
    xn = model.F(ca.vertcat(v, w), T)
    m.set_rhs("v", xn[0])
    m.set_rhs("omega", xn[1])
    lam = model.derived(ca.vertcat(v, w), T)["slip"]
    m.set_expression("slip", lam)
    m.setup()
    mpc = do_mpc.controller.MPC(m)
    mpc.set_param(n_horizon=10, t_step=model.Ts, store_full_solution=False,
                  nlpsol_opts={"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                               "ipopt.tol": 1e-8})
    mpc.settings.supress_ipopt_output()
    e = m.x["v"] - m.tvp["v_ref"]
    mpc.set_objective(lterm=1e4 * e**2, mterm=1e4 * e**2)
    mpc.set_rterm(T=1e-3)
    mpc.bounds["lower", "_u", "T"] = -3000.0
    mpc.bounds["upper", "_u", "T"] = 3000.0
    mpc.set_nl_cons("slip_hi", m.aux["slip"], ub=br.lam_max)
    mpc.set_nl_cons("slip_lo", -m.aux["slip"], ub=-br.lam_min)
    tvp = mpc.get_tvp_template()

    def tvp_fun(t_now: float) -> Any:
        r = _reference(t_now + model.Ts * np.arange(11))[:, 0]
        for k in range(11):
            tvp["_tvp", k, "v_ref"] = r[k]
        return tvp

    mpc.set_tvp_fun(tvp_fun)
    mpc.setup()
    mpc.x0 = np.array([20.0, 20.0 / model.p.r])
    mpc.set_initial_guess()
    return lambda k, t, xx: np.asarray(mpc.make_step(np.asarray(xx).reshape(-1, 1))).ravel()


def run(quick: bool = False) -> str:
    from estune.models import get_model

    steps = 60 if quick else STEPS
    model = get_model("quarter_car", {"tyre": "magic_formula"})
    rows = []
    for label, build in (("estune NMPC, full model (IPOPT)", lambda: _estune_nmpc(model)),
                         ("do-mpc 5.1, full model (IPOPT)", lambda: _do_mpc(model)),
                         ("estune NMPC, full model, SQP-RTI (1 Gauss–Newton QP, qrqp)",
                          lambda: _estune_nmpc(model, "sqp_rti")),
                         ("estune HMPC (chassis NMPC sqpmethod+qrqp, PID)",
                          lambda: _estune_hmpc(model, "sqpmethod")),
                         ("estune HMPC (chassis NMPC IPOPT, PID)",
                          lambda: _estune_hmpc(model, "ipopt"))):
        t0 = time.perf_counter()
        ctl = build()
        setup = time.perf_counter() - t0
        res = _loop(model, ctl, steps)
        rows.append((label, setup, res))
    base = rows[0][2]["p50"]
    lines = [f"## {TITLE}", "",
             (f"{steps} closed-loop samples at 100 Hz (Ts = 0.01 s), N = 10, Q = 1e4, R = 0, "
             "S = 1e-3, slip bounded to the stable branch; see the module docstring."), "",
             ("| controller | setup [s] | wall / step p50 [ms] | p95 [ms] | CPU / step mean [ms] "
             "| steps over the 10 ms sample: wall / CPU | vs estune NMPC (p50) "
             "| tracking RMSE [m/s] |"),
             "|---|---|---|---|---|---|---|---|"]
    for label, setup, r in rows:
        lines.append(f"| {label} | {setup:.2f} | {1e3 * r['p50']:.3f} | {1e3 * r['p95']:.3f} | "
                     f"{1e3 * r['cpu_mean']:.3f} | {100 * r['over_wall']:.1f} % / "
                     f"{100 * r['over_cpu']:.1f} % | {r['p50'] / base:.3g}× | "
                     f"{r['rmse']:.4f} |")
    lines += ["", ("The 0.01 s sample time is the budget of one step. do-mpc's step includes its "
              "own bookkeeping (data object, time-varying-parameter callback); the NLPs have the "
              "same size (N = 10 shooting intervals of the same RK4 transition). One run per "
              "controller on a shared machine: the load average is in the header."), "",
              ("SQP-RTI (`solver: sqp_rti`, Diehl et al. 2002): one sqpmethod iteration per "
               "sample with a Gauss–Newton Hessian and qrqp from the shifted previous primal "
               "and dual solution; the answer is applied unconverged. Literature, not "
               "measured here (acados is not installed): acados' RTI with HPIPM reports "
               "per-step times well below a millisecond for OCPs of this size (Verschueren "
               "et al., acados, Math. Prog. Comp. 2022); the structure-exploiting QP (HPIPM "
               "or FATROP inside the RTI) is not wired here yet.")]
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return "\n".join(lines) + f"\n\nLoad average after the run: {load}.\n"
