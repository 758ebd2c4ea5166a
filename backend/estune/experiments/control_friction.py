"""Control job scenario ``friction_change``: closed loop with estimation (issue 7, item 5;
the thesis's future work).

Plant: the rear-driven four-wheel EV (``ev_longitudinal``), whose augmented friction state μp
is set to the road profile ``options.friction.profile`` before every sample. Controllers: the
EV HMPC (``control.hmpc.EVHMPC``) either assuming a fixed μ (``hmpc_fixed_mu``) or fed every
sample by the moving-horizon estimator run online on the measured v, ω1..ω4 (``hmpc_mhe``;
``control.online_mhe``, the compiled Gauss–Newton step). Speed reference: ``options.reference``.
Metrics: speed tracking, rear-wheel slip before/after the friction change against the
stable-branch bound of p(λ), μ̂ error, compute per layer.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .spec import JobError, JobSpec, format_validation_error


def run_friction(job: JobSpec, opts: Any, out_dir: Path | None,
                 progress: Any) -> list[dict[str, Any]]:
    if job.model.name != "ev_longitudinal":
        raise JobError("model.name: the friction_change scenario needs the ev_longitudinal "
                       "plant")
    prof = opts.friction.profile
    if any(b[0] <= a[0] for a, b in zip(prof, prof[1:], strict=False)) or not prof:
        raise JobError("options.friction.profile: give (time, μ) pairs with increasing times")
    from .control_common import plant_and_controller_models

    plant, ctrl = plant_and_controller_models(job, opts)
    records, traces = [], {}
    for i, entry in enumerate(opts.entries):
        rec, tr = _run_one(job, opts, i, entry, plant, ctrl)
        records.append(rec)
        traces[entry.label] = tr
        if progress is not None:
            progress(i + 1, len(opts.entries), rec)
    if out_dir is not None:

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figs = _figures(traces, records, out)
        from .control_common import write_results, write_trajectory

        for rec in records:
            rec["trajectory"] = write_trajectory(out, job, plant, str(rec["label"]),
                                                 traces[rec["label"]])
        if opts.recording:
            from .control_common import write_recording

            first = next(iter(traces.values()))
            write_recording(out, job, {
                label: {"t": tr["t"], "series": {
                    "speed": {"v": tr["X"][:, 0]}, "slip": {"slip3": tr["slip3"]},
                    "friction": {"mu_hat": tr["mu_hat"], "mu_true": tr["X"][:, 5]},
                    "current": {"i3": tr["U"][:, 2]}}}
                for label, tr in traces.items()},
                references={"speed/v": first["v_ref"]})
        load = write_results(out, job, opts.scenario, plant, records,
                             friction_profile=[list(p) for p in prof])
        (out / "report.md").write_text(_report(job, opts, records, plant, figs, load))
    return records


def _profile(prof: list[tuple[float, float]]) -> Any:
    from estune.control.references import stepped

    def mu(t: float) -> float:
        return float(stepped(np.array([t]), prof)[0])

    return mu


def _run_one(job: JobSpec, opts: Any, i: int, entry: Any, plant: Any,
             ctrl: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    from estune.control.closed_loop import simulate_closed_loop
    from estune.control.hmpc import EVHMPC, EVHMPCConfig
    from estune.control.online_mhe import OnlineMHE
    from estune.control.references import stepped
    from estune.estimators.mhe import Config as MHEConfig

    from .control_common import slug, stats

    steps = opts.reference.steps

    def reference(t: np.ndarray) -> np.ndarray:
        return stepped(t, steps)[:, None]

    mu = _profile(opts.friction.profile)
    where = f"options.controllers[{i}]"
    try:
        cfg = EVHMPCConfig.model_validate(entry.hmpc)
    except ValidationError as exc:
        raise JobError(format_validation_error(exc, f"{where}.hmpc")) from None
    v0 = float(reference(np.array([0.0]))[0, 0])
    x0 = np.array(opts.x0 if opts.x0 is not None
                  else [v0] + [v0 / plant.p.r] * 4 + [opts.friction.mu_assumed], dtype=float)
    if x0.size != plant.nx:
        raise JobError(f"options.x0: expected {plant.nx} values, got {x0.size}")
    est = None
    if entry.kind == "hmpc_mhe":
        try:
            mcfg = MHEConfig.model_validate({**entry.mhe, "estimator": "mhe"})
            est = OnlineMHE(ctrl, mcfg, x0)
        except ValidationError as exc:
            raise JobError(format_validation_error(exc, f"{where}.mhe")) from None
        except ValueError as exc:
            raise JobError(f"{where}.mhe.{exc}") from None
    try:
        controller = EVHMPC(ctrl, cfg, reference, plant.Ts, estimator=est,
                            mu_fixed=opts.friction.mu_assumed)
    except ValueError as exc:
        raise JobError(f"{where}.hmpc: {exc}") from None

    def disturbance(k: int, t: float, x: np.ndarray) -> np.ndarray:
        x[5] = mu(t)
        return x

    res = simulate_closed_loop(plant, controller, x0, opts.duration, disturbance=disturbance)
    ok = np.all(np.isfinite(res.X), axis=1)
    t, X, U = res.t[ok], res.X[ok], res.U[ok]
    S = {k: v[ok] for k, v in res.signals.items()}
    lam = {n: plant.variable(n, X, U) for n in ("slip3", "slip4")}
    lam_rear = np.maximum(np.abs(lam["slip3"]), np.abs(lam["slip4"]))
    t_change = opts.friction.profile[1][0] if len(opts.friction.profile) > 1 else t[-1]
    after = t >= t_change
    bound = controller.branch.lam_max
    e = X[:, 0] - reference(t)[:, 0]
    mu_true = X[:, 5]
    mpc_ok = S.get("mpc_ok", np.array([]))
    mpc_ok = mpc_ok[np.isfinite(mpc_ok)]
    metrics = {
        "tracking_rmse": {"v": float(np.sqrt(np.mean(e**2)))},
        "slip_abs_max_before": float(lam_rear[~after].max()) if (~after).any() else None,
        "slip_abs_max_after": float(lam_rear[after].max()) if after.any() else None,
        "lambda_max": bound,
        "slip_within_stable_branch_after": bool(after.any() and lam_rear[after].max()
                                                <= bound + 1e-6),
        "samples_over_lambda_max": int(np.sum(lam_rear > bound + 1e-6)),
        "mu_hat_rmse": float(np.sqrt(np.mean((S["mu_hat"] - mu_true) ** 2))),
        "mu_hat_final": float(S["mu_hat"][-1]),
        "compute_s": stats(res.step_s[ok]),
        "compute_cpu_s": stats(res.step_cpu_s[ok]),
        "mpc_solve_s": stats(S.get("mpc_s", np.array([]))),
        "low_level_s": stats(S.get("low_level_s", np.array([]))),
        "estimator_s": stats(S.get("estimator_s", np.array([]))),
        "estimator_failures": int(np.sum(S["estimator_ok"] < 0.5)) if "estimator_ok" in S
        else 0,
        "mpc_calls": int(mpc_ok.size), "solver_failures": int(np.sum(mpc_ok < 0.5)),
        "time_per_sample_s": float(np.mean(res.step_s[ok])),
    }
    rec = {"run_id": f"{job.job}-{slug(entry.label)}", "label": entry.label,
           "controller": entry.kind, "estimator": entry.kind, "noise": 0.0,
           "seed": job.base_seed, "config": entry.model_dump(mode="json"),
           "status": "ok" if res.completed else "failed", "reason": res.reason,
           "samples": int(len(t)), "metrics": metrics}
    tr = {"t": t, "X": X, "v_ref": reference(t)[:, 0], "slip3": lam["slip3"],
          "mu_hat": S["mu_hat"], "U": U, "bound": bound}
    return rec, tr


def _figures(traces: dict[str, Any], records: list[dict[str, Any]], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    first = next(iter(traces.values()))
    ax[0].plot(first["t"], first["v_ref"], "k--", lw=1, label="reference")
    ax[2].plot(first["t"], first["X"][:, 5], "k--", lw=1, label="true μp")
    for label, tr in traces.items():
        ax[0].plot(tr["t"], tr["X"][:, 0], lw=1, label=label)
        ax[1].plot(tr["t"], tr["slip3"], lw=1, label=label)
        ax[2].plot(tr["t"], tr["mu_hat"], lw=1, label=f"{label}: μ used")
        ax[3].plot(tr["t"], tr["U"][:, 2], lw=1, label=label)
    b = first["bound"]
    ax[1].axhline(b, color="r", ls=":", lw=1, label=f"±λmax = {b:.4f}")
    ax[1].axhline(-b, color="r", ls=":", lw=1)
    ax[1].set_ylim(-1.0, 1.0)
    for a, yl in zip(ax, ("v [m/s]", "rear slip λ3 [-]", "friction level", "rear current [A]"),
                     strict=True):
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    ax[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "friction_change.png", dpi=110)
    plt.close(fig)
    return ["friction_change.png"]


def _f(x: float | None) -> str:
    return "–" if x is None else f"{x:.4f}"


def _report(job: JobSpec, opts: Any, records: list[dict[str, Any]], plant: Any,
            figs: list[str], load: tuple[float, ...]) -> str:
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Plant: `ev_longitudinal`, Ts = {plant.Ts:g} s, {plant.substeps} RK4 sub-steps, "
             f"rear-wheel drive; road friction μp {opts.friction.profile} (time [s], μp); "
             f"speed reference {[tuple(s) for s in opts.reference.steps]}; "
             f"{opts.duration:g} s. Noise-free measurements of v, ω1..ω4; the controller "
             "never reads the true μp.", "",
             "| controller | status | RMSE v [m/s] | max \\|λ\\| before | max \\|λ\\| after | "
             "within λmax after | samples over λmax | μ̂ RMSE | NMPC p50 [ms] | "
             "estimator p50 [ms] | low level p50 [ms] | NMPC failures | estimator failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        m = r["metrics"]
        est = m["estimator_s"]
        lines.append(
            f"| {r['label']} | {r['status']} | {m['tracking_rmse']['v']:.3f} | "
            f"{_f(m['slip_abs_max_before'])} | {_f(m['slip_abs_max_after'])} | "
            f"{'yes' if m['slip_within_stable_branch_after'] else 'NO'} | "
            f"{m['samples_over_lambda_max']} | {m['mu_hat_rmse']:.4f} | "
            f"{1e3 * m['mpc_solve_s']['p50']:.3f} | "
            f"{(1e3 * est['p50']) if est['n'] else float('nan'):.3f} | "
            f"{1e3 * m['low_level_s']['p50']:.3f} | {m['solver_failures']}/{m['mpc_calls']} | "
            f"{m['estimator_failures']}/{r['samples'] if est['n'] else 0} |")
    lam = records[0]["metrics"]["lambda_max"]
    lines += ["", f"λmax = {lam:.4f} is the peak of the EV's friction shape p(λ) (C2 = 2.5, "
              "C3 = 6, C4 = 1): atan(C3 λmax) = π/(2 C2). It equals the thesis's quoted "
              "λmax = 0.1481, which the Magic Formula of Table 10.1 does not reproduce "
              "(0.1302; docs/models.md).", "",
              "The slip reference is always on the stable branch (|λ^d| ≤ λmax, whatever μ̂); "
              "what μ̂ changes is the force the NMPC plans (bounded by 2 μ̂ F_z) and the "
              "torque feedforward r μ̂ p(λ^d) F_z. A controller that assumes dry asphalt on a "
              "wet road feeds forward more torque than the tyre can transmit, the wheel spins "
              "up (or locks when braking) faster than the wheel-speed PID recovers, and the "
              "slip leaves the stable branch. Timings on a shared machine "
              f"({os.cpu_count()} cores, load average {', '.join(f'{x:.1f}' for x in load)}); "
              "the online MHE step includes building its window row in Python. An estimator "
              "failure is a sample whose Gauss–Newton step did not reach the acceptance "
              "tolerance (the estimate is then the model prediction). On the wet road the loop "
              "with μ̂ keeps a small oscillation of μ̂ and of the current (figure; "
              "docs/control.md).", ""]
    lines += [f"![{f}]({f})" for f in figs]
    return "\n".join(lines) + "\n"
