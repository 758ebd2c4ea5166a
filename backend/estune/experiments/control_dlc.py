"""Control job scenario ``double_lane_change`` (thesis §10.3.2, F10.10–F10.14): the
single-track HMPC drives the ISO 3888-1 double lane change.

Plant: ``single_track`` at the job model's Ts (1 kHz) with lookup-table tyres built from the
tyre test data (``analysis.tyre_fit.lookup_table``), or the controller's Magic Formula fit
(``dlc.plant_tyre: magic_formula``). Controller: the same model with the fitted tyre
parameters given in ``options.controller_params``. Metrics: path error (lateral distance
to the reference centreline at the vehicle's X), tracking RMSE of the chassis states,
wheel speeds and steering angles against their references, the footprint's margin inside
the cone lanes and compute times per layer.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .spec import JobError, JobSpec, format_validation_error

CHASSIS_NAMES = ("vx", "vy", "omega_z", "X", "Y", "psi")


def _tyre_table(opts: Any) -> Any:
    from estune.analysis.tyre_fit import lookup_table
    from estune.data.loaders.tyre_test import read_tyre_test

    if opts.dlc.tyre_data is not None:
        folder = Path(opts.dlc.tyre_data)
    else:
        repo = Path(__file__).resolve().parents[3]
        base = Path(os.environ.get("ESTUNE_SHARED_DATASETS", repo.parent / "shared" / "datasets"))
        folder = base / "ttc_tire_deidentified"
    files = [folder / "drivebrake.mat", folder / "cornering.mat"]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise JobError(f"options.dlc.tyre_data: tyre test files not found ({', '.join(missing)}); "
                       "give the folder or set dlc.plant_tyre: magic_formula")
    return lookup_table(read_tyre_test(files[0]), read_tyre_test(files[1]),
                        P=opts.dlc.pressure_kpa)["tyre"]


def run_dlc(job: JobSpec, opts: Any, out_dir: Path | None, progress: Any) -> list[dict[str, Any]]:
    from estune.control.hmpc import SingleTrackHMPCConfig
    from estune.control.references import DoubleLaneChange
    from estune.models.single_track import SingleTrack


    if job.model.name != "single_track":
        raise JobError("model.name: the double_lane_change scenario needs the single_track plant")
    params = {**job.model.params, **opts.controller_params}
    try:
        ctrl = SingleTrack(params, Ts=job.model.Ts, substeps=job.model.substeps)
        if opts.dlc.plant_tyre == "lookup_table":
            plant = SingleTrack({**job.model.params, "tyre": "lookup_table"}, Ts=job.model.Ts,
                                substeps=job.model.substeps, tyre_table=_tyre_table(opts))
        else:
            plant = SingleTrack(params, Ts=job.model.Ts, substeps=job.model.substeps)
    except (ValidationError, ValueError) as exc:
        if isinstance(exc, JobError):
            raise
        raise JobError(f"options.controller_params: {exc}".splitlines()[0]) from None
    ref = DoubleLaneChange(opts.dlc.vehicle_width, opts.dlc.manoeuvre_s)
    records, traces = [], {}
    for i, entry in enumerate(opts.entries):
        try:
            cfg = SingleTrackHMPCConfig.model_validate(entry.hmpc)
        except ValidationError as exc:
            raise JobError(format_validation_error(exc, f"options.controllers[{i}].hmpc")) \
                from None
        rec, tr = _run_one(job, opts, entry, cfg, plant, ctrl, ref)
        records.append(rec)
        traces[entry.label] = tr
        if progress is not None:
            progress(i + 1, len(opts.entries), rec)
    if out_dir is not None:
        from .control_common import write_results, write_trajectory

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figs = _figures(traces, ref, opts, out)
        for rec in records:
            rec["trajectory"] = write_trajectory(out, job, plant, str(rec["label"]),
                                                 traces[rec["label"]])
        if opts.recording:
            from .control_common import write_recording

            first = next(iter(traces.values()))
            write_recording(out, job, {
                label: {"t": tr["t"], "pose": tr["X"][:, [9, 10, 11]], "series": {
                    "speed": {"vx": tr["X"][:, 0]}, "yaw": {"psi": tr["X"][:, 11]},
                    "wheel_speed": {"omega1": tr["X"][:, 3], "omega2": tr["X"][:, 6]},
                    "steering": {"delta1": tr["X"][:, 4], "delta2": tr["X"][:, 7]},
                    "path_error": {"e": tr["path_err"]}, "compute": {"step_s": tr["step_s"]}}}
                for label, tr in traces.items()},
                references={"speed/vx": first["R"][:, 0], "yaw/psi": first["R"][:, 5]},
                path={"lanes": ref.lanes, "reference": first["R"][:, 3:5],
                      "width": opts.dlc.vehicle_width, "length": opts.dlc.vehicle_length})
        load = write_results(out, job, opts.scenario, plant, records,
                             vehicle_width_m=opts.dlc.vehicle_width, lanes=ref.lanes,
                             plant_tyre=opts.dlc.plant_tyre)
        (out / "report.md").write_text(_report(job, opts, records, plant, ref, figs, load))
    return records


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(np.asarray(e, dtype=float) ** 2)))


def _run_one(job: JobSpec, opts: Any, entry: Any, cfg: Any, plant: Any, ctrl: Any,
             ref: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    from estune.control.closed_loop import simulate_closed_loop
    from estune.control.hmpc import CHASSIS_STATES, SingleTrackHMPC
    from estune.control.references import dlc_centreline

    from .control_common import slug, stats

    try:
        controller = SingleTrackHMPC(ctrl, cfg, ref, plant.Ts)
    except ValueError as exc:
        raise JobError(f"options.controllers[{entry.label}]: {exc}") from None
    v = ref.speed
    x0 = np.array(opts.x0 if opts.x0 is not None
                  else [v, 0, 0, v / ctrl.p.r, 0, 0, v / ctrl.p.r, 0, 0, 0, 0, 0], dtype=float)
    if x0.size != plant.nx:
        raise JobError(f"options.x0: expected {plant.nx} values, got {x0.size}")
    res = simulate_closed_loop(plant, controller, x0, opts.duration)
    ok = np.all(np.isfinite(res.X), axis=1)
    X, U, t, S = res.X[ok], res.U[ok], res.t[ok], {k: v[ok] for k, v in res.signals.items()}
    R = ref(t)
    Z = X[:, list(CHASSIS_STATES)]
    y_path, _, _ = dlc_centreline(X[:, 9], opts.dlc.vehicle_width)
    path_err = X[:, 10] - y_path
    margin = ref.footprint_margin(X[:, 9], X[:, 10], X[:, 11], opts.dlc.vehicle_length)
    D = plant.D.map(len(t))(X.T, U.T)
    der = dict(zip(plant.derived_names, np.asarray(D), strict=True))
    mpc_ok = S.get("mpc_ok", np.array([]))
    mpc_ok = mpc_ok[np.isfinite(mpc_ok)]
    mpc_s, low_s = stats(S.get("mpc_s", np.array([]))), stats(S.get("low_level_s", np.array([])))
    metrics = {
        "path_error_rms_m": _rms(path_err),
        "path_error_max_m": float(np.nanmax(np.abs(path_err))),
        "tracking_rmse": {n: _rms(Z[:, j] - R[:, j]) for j, n in enumerate(CHASSIS_NAMES)},
        "wheel_speed_rmse": {f"omega{i}": _rms(X[:, iw] - S[f"omega{i}_ref"])
                             for i, iw in ((1, 3), (2, 6))},
        "steering_rmse": {f"delta{i}": _rms(X[:, idl] - S[f"delta{i}_ref"])
                          for i, idl in ((1, 4), (2, 7))},
        "slip_max_abs": {k: float(np.nanmax(np.abs(der[k]))) for k in ("slip1", "slip2")},
        "lane_margin_m": margin,
        "inside_cone_lanes": bool(margin["min_margin_m"] >= 0),
        "speed_min": float(np.nanmin(X[:, 0])), "speed_max": float(np.nanmax(X[:, 0])),
        "compute_s": stats(res.step_s), "compute_cpu_s": stats(res.step_cpu_s),
        "mpc_solve_s": mpc_s, "low_level_s": low_s,
        "mpc_over_low_level_p50": (mpc_s["p50"] / low_s["p50"]) if low_s["p50"] else None,
        "mpc_every_samples": controller.every,
        "mpc_calls": int(mpc_ok.size), "solver_failures": int(np.sum(mpc_ok < 0.5)),
        "time_per_sample_s": float(np.nanmean(res.step_s)),
    }
    rec = {"run_id": f"{job.job}-{slug(entry.label)}", "label": entry.label,
           "controller": "hmpc", "estimator": "hmpc", "noise": 0.0, "seed": job.base_seed,
           "config": cfg.model_dump(mode="json"),
           "status": "ok" if res.completed else "failed", "reason": res.reason,
           "samples": int(len(t)), "metrics": metrics}
    tr = {"t": t, "X": X, "U": U, "R": R, "signals": S, "step_s": res.step_s[ok],
          "path_err": path_err}
    return rec, tr


def _figures(traces: dict[str, Any], ref: Any, opts: Any, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    fig, ax = plt.subplots(2, 1, figsize=(11, 7))
    for lane in ref.lanes:
        for yv in (lane["right"], lane["left"]):
            ax[0].plot([lane["x0"], lane["x1"]], [yv, yv], "o-", color="tab:orange", ms=3)
    first = next(iter(traces.values()))
    ax[0].plot(first["R"][:, 3], first["R"][:, 4], "k--", lw=1, label="reference (CG)")
    for label, tr in traces.items():
        ax[0].plot(tr["X"][:, 9], tr["X"][:, 10], lw=1.2, label=label)
        ax[1].plot(tr["X"][:, 9], 100 * tr["path_err"], lw=1, label=label)
    ax[0].set_ylabel("Y [m]")
    ax[0].set_title(f"ISO 3888-1 cone lanes for a {opts.dlc.vehicle_width:g} m wide vehicle")
    ax[1].set_ylabel("path error [cm]")
    ax[1].set_xlabel("X [m]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "path.png", dpi=110)
    plt.close(fig)
    names.append("path.png")

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for label, tr in traces.items():
        t, X, R, S = tr["t"], tr["X"], tr["R"], tr["signals"]
        axes[0, 0].plot(t, R[:, 0], "k--", lw=1)
        axes[0, 0].plot(t, X[:, 0], lw=1, label=label)
        axes[0, 1].plot(t, R[:, 5], "k--", lw=1)
        axes[0, 1].plot(t, X[:, 11], lw=1, label=label)
        axes[1, 0].plot(t, S["omega1_ref"], "k--", lw=1)
        axes[1, 0].plot(t, X[:, 3], lw=1, label=f"{label} ω1")
        axes[1, 0].plot(t, S["omega2_ref"], "k:", lw=1)
        axes[1, 0].plot(t, X[:, 6], lw=1, label=f"{label} ω2")
        axes[1, 1].plot(t, np.rad2deg(S["delta1_ref"]), "k--", lw=1)
        axes[1, 1].plot(t, np.rad2deg(X[:, 4]), lw=1, label=f"{label} δ1")
        axes[1, 1].plot(t, np.rad2deg(S["delta2_ref"]), "k:", lw=1)
        axes[1, 1].plot(t, np.rad2deg(X[:, 7]), lw=1, label=f"{label} δ2")
        axes[2, 0].plot(t, R[:, 2], "k--", lw=1)
        axes[2, 0].plot(t, X[:, 2], lw=1, label=label)
        mpc = S["mpc_s"]
        k = np.isfinite(mpc)
        axes[2, 1].semilogy(t[k], mpc[k], ".", ms=3, label=f"{label} NMPC layer")
        axes[2, 1].semilogy(t, S["low_level_s"], ",", alpha=0.5,
                            label=f"{label} static relation + PIDs")
    axes[2, 1].axhline(0.001, color="r", ls="--", lw=1, label="plant sample 1 ms")
    axes[2, 1].axhline(0.05, color="m", ls="--", lw=1, label="NMPC sample 50 ms")
    for a, yl in zip(axes.ravel(), ("vx [m/s]", "ψ [rad]", "wheel speed [rad/s]",
                                     "steering [deg]", "ωz [rad/s]", "compute [s]"),
                     strict=True):
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    axes[2, 0].set_xlabel("t [s]")
    axes[2, 1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "states.png", dpi=110)
    plt.close(fig)
    names.append("states.png")
    return names


def _report(job: JobSpec, opts: Any, records: list[dict[str, Any]], plant: Any, ref: Any,
            figs: list[str], load: tuple[float, ...]) -> str:
    lanes = ref.lanes
    ref_margin = ref.footprint_margin(*_ref_pose(ref), opts.dlc.vehicle_length)["min_margin_m"]
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Plant: `single_track`, Ts = {plant.Ts:g} s ({plant.substeps} RK4 sub-steps), "
             f"tyres: **{opts.dlc.plant_tyre.replace('_', ' ')}**"
             + (" (tyre test data, μ read at the table's highest load and scaled to the axle "
                "load)" if opts.dlc.plant_tyre == "lookup_table" else "")
             + f". Path: ISO 3888-1 in {opts.dlc.manoeuvre_s:g} s at {ref.speed:.2f} m/s, "
             f"vehicle width **{opts.dlc.vehicle_width:g} m**, footprint length "
             f"{opts.dlc.vehicle_length:g} m; "
             "lane widths "
             + ", ".join(f"{ln['left'] - ln['right']:.3f} m" for ln in lanes)
             + f"; offset-lane centre {lanes[1]['centre']:.3f} m. Full state feedback.", "",
             "| controller | status | path error RMS [cm] | max [cm] | inside cone lanes | "
             "min margin [m] | RMSE vx [m/s] | RMSE ψ [rad] | RMSE ω1/ω2 [rad/s] | "
             "RMSE δ1/δ2 [deg] | max \\|λ\\| | NMPC p50 / max [ms] | low level p50 [ms] | "
             "ratio | solver failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        m = r["metrics"]
        ws, st = m["wheel_speed_rmse"], m["steering_rmse"]
        lines.append(
            f"| {r['label']} | {r['status']} | {100 * m['path_error_rms_m']:.2f} | "
            f"{100 * m['path_error_max_m']:.2f} | "
            f"{'yes' if m['inside_cone_lanes'] else 'NO'} | "
            f"{m['lane_margin_m']['min_margin_m']:.3f} | {m['tracking_rmse']['vx']:.4f} | "
            f"{m['tracking_rmse']['psi']:.4f} | {ws['omega1']:.3f} / {ws['omega2']:.3f} | "
            f"{np.rad2deg(st['delta1']):.3f} / {np.rad2deg(st['delta2']):.3f} | "
            f"{max(m['slip_max_abs'].values()):.4f} | {1e3 * m['mpc_solve_s']['p50']:.2f} / "
            f"{1e3 * m['mpc_solve_s']['max']:.1f} | {1e3 * m['low_level_s']['p50']:.3f} | "
            f"{m['mpc_over_low_level_p50']:.0f}× | {m['solver_failures']}/{m['mpc_calls']} |")
    lines += ["", "Path error: Y minus the reference centreline at the vehicle's X. The margin "
              "is the smallest distance of the footprint rectangle inside the cone lines "
              "(the reference path itself has a margin of "
              f"{ref_margin:.3f}"
              " m: heading at the lane ends). Ratio: median NMPC solve over the median "
              "low-level step; the NMPC runs once every "
              f"{records[0]['metrics']['mpc_every_samples']} plant samples. Timings on a "
              f"shared machine ({os.cpu_count()} cores, load average "
              f"{', '.join(f'{x:.1f}' for x in load)}).", "",
              "Thesis (F10.10–F10.14): path error small against the lane width, speed and "
              "yaw tracked, wheel speeds and steering follow their references; NMPC layer "
              "≈ 100× the low level but run every 50 plant samples.", ""]
    lines += [f"![{f}]({f})" for f in figs]
    return "\n".join(lines) + "\n"


def _ref_pose(ref: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    R = ref(np.linspace(0.0, ref.duration, 2001))
    return R[:, 3], R[:, 4], R[:, 5]
