"""Job kind ``control``: closed-loop runs of NMPC / HMPC controllers against a plant model.

The plant is the job's ``model`` (its ``Ts`` and ``substeps`` are the simulation step); each
entry of ``options.controllers`` is run from the same initial state against the same
reference. Job options::

    options:
      scenario: quarter_car          # SCENARIOS: quarter_car, double_lane_change, friction_change
      duration: 20.0                 # [s]
      x0: [20.0, 66.667]             # plant initial state (default: v0 rolling freely)
      reference: {steps: [[0, 20], [10, 25], [15, 15]]}   # speed [m/s] from time [s]
      controller_params: {}          # what the controllers believe (default: the plant's)
      controllers:
        - {label: NMPC, kind: nmpc, mpc: {N: 10, Q: 1.0e4, R: 0, S: 1.0e-3}}
        - {label: HMPC, kind: hmpc, mpc: {...}, pid: {kp: 50, ki: 100}}

``quick.options`` override these options in a ``--quick`` run (the job schema merges the
quick options into the simulated dataset's options, which this kind does not use otherwise;
that is how the quick version is recognised). The job's ``dataset`` entry is required by the
schema but not used: the closed loop generates its own record.

Writes ``results.json`` (kind ``control``), ``report.md`` and figures; returns one record
per controller.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from estune.control.hmpc import QuarterCarHMPCConfig
from estune.control.nmpc import NMPCConfig
from estune.control.pid import PIDConfig

from ..entries import is_entry, resolve
from .control_common import (
    plant_and_controller_models,
    slug,
    stats,
    write_recording,
    write_results,
    write_trajectory,
)
from .kinds import Progress, WholeJobKind
from .spec import JobError, JobSpec, format_validation_error


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SteppedReference(_Strict):
    steps: list[tuple[float, float]] = Field(min_length=1,
                                             description="(time [s], value) pairs")


class ControllerEntry(_Strict):
    label: str
    kind: Literal["nmpc", "hmpc"]
    mpc: NMPCConfig = Field(default_factory=NMPCConfig)
    #: hmpc: wheel-speed PID and feedforward
    pid: PIDConfig | None = None
    feedforward: bool = True
    #: nmpc: bound the predicted slip to the stable branch [λmin, λmax] of the controller's tyre
    slip_constraint: bool = True


class DLCOptions(_Strict):
    """Double lane change settings (scenario ``double_lane_change``)."""

    vehicle_width: float = Field(default=1.8, gt=0, description="for the ISO cone lanes [m]")
    vehicle_length: float = Field(default=4.5, gt=0,
                                  description="footprint length for the lane check [m]")
    plant_tyre: Literal["lookup_table", "magic_formula"] = Field(
        default="lookup_table",
        description="plant tyres: lookup table of the tyre test data, or the controller's fit")
    tyre_data: str | None = Field(
        default=None, description="folder with drivebrake.mat and cornering.mat (default: "
                                  "$ESTUNE_SHARED_DATASETS/ttc_tire_deidentified)")
    pressure_kpa: float = Field(default=83.0, gt=0, description="tyre-data cluster pressure")
    manoeuvre_s: float = Field(default=10.0, gt=0,
                               description="time to drive the whole track (sets the speed)")


class FrictionOptions(_Strict):
    """Friction-change settings (scenario ``friction_change``, rear-driven EV)."""

    profile: list[tuple[float, float]] = Field(
        default_factory=lambda: [(0.0, 1.0), (2.5, 0.3)],
        description="road friction level μp from time [s] (piecewise constant)")
    mu_assumed: float = Field(default=1.0, gt=0, description="μ of the fixed-μ controllers")


class EVControllerEntry(_Strict):
    label: str
    kind: Literal["hmpc_fixed_mu", "hmpc_mhe"]
    hmpc: dict[str, Any] = Field(default_factory=dict, description="EVHMPCConfig fields")
    mhe: dict[str, Any] = Field(default_factory=dict,
                                description="MHE config (solver gn) for hmpc_mhe")


class SingleTrackControllerEntry(_Strict):
    label: str
    kind: Literal["hmpc"] = "hmpc"
    hmpc: dict[str, Any] = Field(default_factory=dict,
                                 description="SingleTrackHMPCConfig fields")


@dataclass(frozen=True)
class Scenario:
    """A control scenario: its controller entry model and its runner (``"module:function"``,
    ``run(job, opts, out_dir, progress) -> records``, imported on first use)."""

    entry: type[BaseModel]
    runner: str


#: scenario name -> Scenario; ``register_scenario`` adds one
SCENARIOS: dict[str, Scenario] = {}
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def register_scenario(name: str, entry: type[BaseModel], runner: str, *,
                      replace: bool = False) -> None:
    """Register a control scenario; a malformed name or runner, an entry that is no pydantic
    model or a name taken (without ``replace``) raises ``ValueError``."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"scenario: {name!r} must match {_NAME.pattern}")
    if not (isinstance(entry, type) and issubclass(entry, BaseModel)):
        raise ValueError(f"scenario {name}: entry must be a pydantic model class")
    if not is_entry(runner):
        raise ValueError(f"scenario {name}: runner {runner!r} must be 'module:function'")
    if name in SCENARIOS and not replace:
        raise ValueError(f"scenario: {name!r} is registered already")
    SCENARIOS[name] = Scenario(entry, runner)


class ControlOptions(_Strict):
    #: a registered scenario (``SCENARIOS``: quarter_car, double_lane_change, friction_change)
    scenario: str = "quarter_car"
    duration: float = Field(default=20.0, gt=0, le=600)
    x0: list[float] | None = None
    reference: SteppedReference = Field(
        default_factory=lambda: SteppedReference(steps=[(0.0, 20.0)]))
    controller_params: dict[str, Any] = Field(default_factory=dict)
    #: validated per scenario (ControllerEntry, SingleTrackControllerEntry, EVControllerEntry)
    controllers: list[dict[str, Any]] = Field(min_length=1)
    dlc: DLCOptions = Field(default_factory=DLCOptions)
    friction: FrictionOptions = Field(default_factory=FrictionOptions)
    #: also write a Rerun recording ``control.rrd`` of every controller's signals
    recording: bool = False
    #: the controllers validated for the scenario (set by the loader)
    entries: list[Any] = Field(default_factory=list, exclude=True)

    @field_validator("scenario")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in SCENARIOS:
            raise ValueError(f"unknown scenario {v!r}; known: {sorted(SCENARIOS)}")
        return v


class ControlKind(WholeJobKind):
    name = "control"
    Options = ControlOptions

    def options(self, job: JobSpec) -> BaseModel:
        return _options(job)

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_control_job(job, out_dir, progress, executor)

    def extra_runs(self, records: list[dict[str, Any]], stored: set[str]) -> list[dict[str, Any]]:
        """Every controller whose ``trajectory`` file was stored becomes a run of its own with
        that file as its trace (``t`` and ``x:<state>`` columns), so the 3-D view can replay
        it (POST /api/scenes {run_id: "<job id>:<run id>"})."""
        return [{**rec, "trace": rec["trajectory"]} for rec in records
                if rec.get("trajectory") in stored and rec.get("run_id")]


def _options(job: JobSpec) -> ControlOptions:
    data = dict(job.options)
    quick = job.quick.options
    if quick and job.dataset.options and all(job.dataset.options.get(k) == v
                                             for k, v in quick.items()):
        data.update(quick)
    try:
        opts = ControlOptions.model_validate(data)
    except ValidationError as exc:
        raise JobError(format_validation_error(exc, "options")) from None
    entry_cls = SCENARIOS[opts.scenario].entry
    entries = []
    for i, c in enumerate(opts.controllers):
        try:
            entries.append(entry_cls.model_validate(c))
        except ValidationError as exc:
            raise JobError(format_validation_error(exc, f"options.controllers[{i}]")) \
                from None
    labels = [c.label for c in entries]  # type: ignore[attr-defined]
    if len(set(labels)) != len(labels):
        raise JobError("options.controllers: labels must be unique")
    opts.entries = entries
    return opts


def run_control_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                    executor: Any = None) -> list[dict[str, Any]]:

    opts = _options(job)
    run = resolve(SCENARIOS[opts.scenario].runner, f"runner of scenario {opts.scenario!r}")
    return run(job, opts, out_dir, progress)  # type: ignore[no-any-return]


def run_quarter_car(job: JobSpec, opts: ControlOptions, out_dir: Path | None,
                    progress: Any) -> list[dict[str, Any]]:
    """The quarter-car scenario: speed tracking with slip limits (NMPC/HMPC)."""
    if job.model.name != "quarter_car":
        raise JobError("model.name: the quarter_car scenario needs the quarter_car plant")
    plant, ctrl_model = plant_and_controller_models(job, opts)
    records, traces = [], {}
    for i, entry in enumerate(opts.entries):
        rec, tr = _run_quarter_car(job, opts, entry, plant, ctrl_model)
        records.append(rec)
        traces[entry.label] = tr
        if progress is not None:
            progress(i + 1, len(opts.entries), rec)
    comparison = _compare(records)
    if out_dir is not None:

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figs = _figures_quarter_car(traces, records, plant.Ts, out)
        for rec in records:
            rec["trajectory"] = write_trajectory(out, job, plant, str(rec["label"]),
                                                 traces[rec["label"]])
        if opts.recording:
            write_recording(out, job, {
                label: {"t": tr["t"], "series": {
                    "speed": {"v": tr["v"]}, "slip": {"slip": tr["slip"]},
                    "torque": {"T": tr["T"]}, "compute": {"step_s": tr["step_s"]}}}
                for label, tr in traces.items()},
                references={"speed/v": next(iter(traces.values()))["v_ref"]})
        load = write_results(out, job, opts.scenario, plant, records, comparison=comparison)
        (out / "report.md").write_text(_report(job, opts, records, comparison, plant, figs,
                                               load))
    return records


def _run_quarter_car(job: JobSpec, opts: ControlOptions, entry: ControllerEntry, plant: Any,
                     ctrl_model: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    import casadi as ca

    from estune.control.closed_loop import simulate_closed_loop
    from estune.control.hmpc import QuarterCarHMPC
    from estune.control.nmpc import NMPC, NMPCController, PathConstraint
    from estune.control.references import stepped
    from estune.control.static_relation import StableBranch

    steps = opts.reference.steps

    def reference(t: np.ndarray) -> np.ndarray:
        return stepped(t, steps)[:, None]

    r0 = float(reference(np.array([0.0]))[0, 0])
    x0 = np.array(opts.x0 if opts.x0 is not None else [r0, r0 / plant.p.r])
    if x0.size != plant.nx:
        raise JobError(f"options.x0: expected {plant.nx} values, got {x0.size}")
    branch = StableBranch(ctrl_model.friction)
    plant_branch = StableBranch(plant.friction)
    try:
        if entry.kind == "nmpc":
            cons = []
            if entry.slip_constraint:
                x, u = ctrl_model.symbols
                c = ca.Function("slip", [x, u], [ctrl_model.derived(x, u)["slip"]])
                cons.append(PathConstraint(c, np.array([branch.lam_min]),
                                           np.array([branch.lam_max])))
            mpc = NMPC.from_model(ctrl_model, entry.mpc, outputs=["v"], constraints=cons)
            controller: Any = NMPCController(mpc, reference, plant.Ts)
        else:
            cfg = QuarterCarHMPCConfig(mpc=entry.mpc, pid=entry.pid or PIDConfig(),
                                       feedforward=entry.feedforward)
            controller = QuarterCarHMPC(ctrl_model, cfg, reference, plant.Ts)
    except ValueError as exc:
        raise JobError(f"options.controllers[{entry.label}]: {exc}") from None
    res = simulate_closed_loop(plant, controller, x0, opts.duration)
    ok = np.all(np.isfinite(res.X), axis=1)
    lam = np.full(len(res.t), np.nan)
    lam[ok] = plant.variable("slip", res.X[ok], res.U[ok])
    e = res.X[:, 0] - reference(res.t)[:, 0]
    mpc_ok = res.signals.get("mpc_ok", np.array([]))
    mpc_ok = mpc_ok[np.isfinite(mpc_ok)]
    metrics = {
        "tracking_rmse": {"v": float(np.sqrt(np.nanmean(e**2)))},
        "tracking_mean_abs": {"v": float(np.nanmean(np.abs(e)))},
        "tracking_max_abs": {"v": float(np.nanmax(np.abs(e)))},
        "slip_min": float(np.nanmin(lam)), "slip_max": float(np.nanmax(lam)),
        "lambda_min": plant_branch.lam_min, "lambda_max": plant_branch.lam_max,
        "lambda_max_controller": branch.lam_max, "lambda_min_controller": branch.lam_min,
        "lambda_max_published": 0.1481,
        # to 1e-6: an active slip constraint puts the plant on the bound to solver tolerance
        "slip_within_stable_branch": bool(np.nanmin(lam) >= plant_branch.lam_min - 1e-6
                                          and np.nanmax(lam) <= plant_branch.lam_max + 1e-6),
        "compute_s": stats(res.step_s),
        "compute_cpu_s": stats(res.step_cpu_s),
        "mpc_solve_s": stats(res.signals.get("mpc_s", np.array([]))),
        "low_level_s": stats(res.signals.get("low_level_s", np.array([]))),
        "steps_over_sample_time": float(np.mean(res.step_s > plant.Ts)),
        "mpc_calls": int(mpc_ok.size),
        "solver_failures": int(np.sum(mpc_ok < 0.5)),
        "torque_min": float(np.nanmin(res.U[:, 0])), "torque_max": float(np.nanmax(res.U[:, 0])),
        "time_per_sample_s": float(np.nanmean(res.step_s)),
    }
    # "estimator", "noise", "seed": the keys the CLI's summary table groups by
    rec = {"run_id": f"{job.job}-{slug(entry.label)}", "label": entry.label,
           "controller": entry.kind, "estimator": entry.kind, "noise": 0.0,
           "seed": job.base_seed, "config": entry.model_dump(mode="json"),
           "status": "ok" if res.completed else "failed", "reason": res.reason,
           "samples": int(len(res.t)), "metrics": metrics}
    tr = {"t": res.t, "X": res.X, "v": res.X[:, 0], "omega": res.X[:, 1], "T": res.U[:, 0],
          "slip": lam,
          "v_ref": reference(res.t)[:, 0], "step_s": res.step_s,
          "omega_ref": res.signals.get("omega_ref")}
    return rec, tr


def _compare(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Compute-time ratios of every NMPC run over every HMPC run (mean and median)."""
    rows = []
    for a in records:
        if a["controller"] != "nmpc":
            continue
        for b in records:
            if b["controller"] != "hmpc":
                continue
            ca_, cb = a["metrics"]["compute_s"], b["metrics"]["compute_s"]
            pa, pb = a["metrics"]["compute_cpu_s"], b["metrics"]["compute_cpu_s"]
            rows.append({"nmpc": a["label"], "hmpc": b["label"],
                         "ratio_mean": ca_["mean"] / cb["mean"] if cb["mean"] else None,
                         "ratio_p50": ca_["p50"] / cb["p50"] if cb["p50"] else None,
                         "ratio_cpu_mean": pa["mean"] / pb["mean"] if pb["mean"] else None})
    return {"compute_ratio_nmpc_over_hmpc": rows}


def _figures_quarter_car(traces: dict[str, dict[str, Any]], records: list[dict[str, Any]],
                         Ts: float, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lam_max = records[0]["metrics"]["lambda_max"]
    lam_min = records[0]["metrics"]["lambda_min"]
    fig, axes = plt.subplots(5, 1, figsize=(9, 13), sharex=True)
    first = next(iter(traces.values()))
    axes[0].plot(first["t"], first["v_ref"], "k--", lw=1, label="reference")
    for label, tr in traces.items():
        axes[0].plot(tr["t"], tr["v"], lw=1, label=label)
        axes[1].plot(tr["t"], tr["v"] - tr["v_ref"], lw=1, label=label)
        axes[2].plot(tr["t"], tr["slip"], lw=1, label=label)
        axes[3].semilogy(tr["t"], tr["step_s"], ".", ms=1.5, label=label)
        axes[4].plot(tr["t"], tr["T"], lw=1, label=label)
    axes[2].axhline(lam_max, color="r", ls=":", lw=1, label=f"λmax = {lam_max:.4f}")
    axes[2].axhline(lam_min, color="r", ls="-.", lw=1, label=f"λmin = {lam_min:.4f}")
    axes[2].axhline(0.1481, color="grey", ls=":", lw=1, label="published λmax = 0.1481")
    axes[3].axhline(Ts, color="r", ls="--", lw=1, label=f"sample time {Ts:g} s")
    for ax, yl in zip(axes, ("v [m/s]", "v − v_ref [m/s]", "slip λ [-]",
                             "compute per step [s]", "torque T [N m]"), strict=True):
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    name = "quarter_car.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return [name]


def _report(job: JobSpec, opts: ControlOptions, records: list[dict[str, Any]],
            comparison: dict[str, Any], plant: Any, figs: list[str],
            load: tuple[float, ...]) -> str:
    Ts = plant.Ts
    m0 = records[0]["metrics"]
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Plant: `quarter_car` ({plant.p.tyre} tyre), Ts = {Ts:g} s, {plant.substeps} RK4 "
             f"sub-steps; {opts.duration:g} s; speed reference steps "
             f"{[tuple(s) for s in opts.reference.steps]}. Full state feedback, no noise.",
             f"Stable branch of the plant's tyre curve: λ ∈ [{m0['lambda_min']:.4f}, "
             f"{m0['lambda_max']:.4f}] (computed; the thesis prints "
             "λmax = 0.1481 for the same Table 10.1 parameters, see docs/models.md).", "",
             "| controller | status | RMSE v [m/s] | max \\|e\\| [m/s] | slip min | slip max | "
             "in stable branch | compute/step mean [ms] | p50 | p95 | max | CPU/step mean [ms] | "
             "steps > Ts | solver failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        m = r["metrics"]
        c = m["compute_s"]
        lines.append(
            f"| {r['label']} | {r['status']} | {m['tracking_rmse']['v']:.4f} | "
            f"{m['tracking_max_abs']['v']:.3f} | {m['slip_min']:.4f} | {m['slip_max']:.4f} | "
            f"{'yes' if m['slip_within_stable_branch'] else 'NO'} | {1e3 * c['mean']:.3f} | "
            f"{1e3 * c['p50']:.3f} | {1e3 * c['p95']:.3f} | {1e3 * c['max']:.2f} | "
            f"{1e3 * m['compute_cpu_s']['mean']:.3f} | "
            f"{100 * m['steps_over_sample_time']:.1f} % | {m['solver_failures']}"
            f"/{m['mpc_calls']} |")
    lines += ["", "Compute per step is the wall time of the whole controller call (MPC solve, "
              "static relation, PID, Python overhead), measured with `time.perf_counter` on a "
              f"shared machine ({os.cpu_count()} cores, load average "
              f"{', '.join(f'{x:.1f}' for x in load)} at the end): the median is the least "
              "load-sensitive wall figure; the mean and the tail include time slices lost to "
              "other processes. The process CPU time per step is steadier.", ""]
    rows = comparison["compute_ratio_nmpc_over_hmpc"]
    if rows:
        lines += ["| NMPC | HMPC | compute ratio (wall mean) | (wall median) | (CPU mean) |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['nmpc']} | {r['hmpc']} | {r['ratio_mean']:.1f}× | "
                  f"{r['ratio_p50']:.1f}× | {r['ratio_cpu_mean']:.1f}× |" for r in rows]
        lines.append("")
    lines += ["Thesis (F10.5–F10.9): similar tracking for NMPC and HMPC, errors at the 10 s "
              "and 15 s steps limited by friction, slip inside the stable region for both, "
              "HMPC below the 0.01 s sample and NMPC above it (MATLAB).", ""]
    lines += [f"![{f}]({f})" for f in figs]
    return "\n".join(lines) + "\n"


for _name, _entry, _runner in (
        ("quarter_car", ControllerEntry, "estune.experiments.control_job:run_quarter_car"),
        ("double_lane_change", SingleTrackControllerEntry,
         "estune.experiments.control_dlc:run_dlc"),
        ("friction_change", EVControllerEntry, "estune.experiments.control_friction:run_friction")):
    register_scenario(_name, _entry, _runner)
