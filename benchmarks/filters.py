"""Compiled EKF/UKF against filterpy: same model, data and settings, same process.

For the battery (5 states) and EV (6 states; its default 5 RK4 sub-steps and 1) models:
- a single run of SINGLE_T samples: ours = median over REPEATS runs of the mean time per
  sample (the compiled loop has no per-sample clock); filterpy = median of its per-sample times
  in one run;
- a Monte Carlo of MC_R realisations of MC_T samples: ours maps the compiled loop over all
  realisations in one call; filterpy loops in Python over the first MC_REF of them (timing it
  on all 100 would take most of an hour on the EV UKF), per-sample time as above;
- the agreement: max over states of max_k |ours − filterpy| / max_k |filterpy|;
- setup: compile time with an empty cache, then the time to get the function from the disk
  cache (new process, same machine) and from the in-process cache (a slider re-run).
Plus a long battery EKF Monte Carlo (LONG_R × LONG_T samples, target < 10 s), the EV
transition Jacobian three ways, and the opt-in build tiers (``ESTUNE_JIT_CFLAGS``) beside the
default build.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from typing import Any

import numpy as np
from estune.estimators import compiled, ekf, reference, ukf

from .cases import CASES

TITLE = "Compiled EKF/UKF vs filterpy"
SINGLE_T = 3000
REPEATS = 5
MC_R, MC_T, MC_REF = 100, 1000, 3
LONG_R, LONG_T = 100, 10_000

_FILTERS = {"ekf": (ekf, reference.filterpy_ekf), "ukf": (ukf, reference.filterpy_ukf)}


def _setup_times(mod: Any, model: Any, ds: Any, cfg: Any) -> dict[str, float]:
    """Compile, load from disk and in-memory hit times [s] with a fresh cache directory, and
    the CPU time per sample of the same loop in CasADi's VM (no compiler; what
    ESTUNE_JIT_BACKGROUND serves while gcc runs)."""
    old = os.environ.get("ESTUNE_CACHE_DIR")
    short = ds.slice(0, 10)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ESTUNE_CACHE_DIR"] = tmp
        try:
            compiled.clear_memory_cache()
            t_new = mod.run(model, short, cfg).setup_s
            compiled.clear_memory_cache()
            t_disk = mod.run(model, short, cfg).setup_s
            t_mem = mod.run(model, short, cfg).setup_s
        finally:
            if old is None:
                os.environ.pop("ESTUNE_CACHE_DIR", None)
            else:
                os.environ["ESTUNE_CACHE_DIR"] = old
    vm_cfg = cfg.model_copy(update={"jit": False})
    t_vm = mod.run(model, short, vm_cfg).setup_s
    vm_cpu = mod.run(model, ds, vm_cfg).extra["cpu_per_sample_s"]
    return {"compile_s": t_new, "disk_s": t_disk, "memory_s": t_mem, "vm_setup_s": t_vm,
            "vm_cpu_us": 1e6 * vm_cpu}


def _timed(fn: Any, *args: Any) -> tuple[Any, float]:
    """(result, CPU seconds of this process, all threads) — less sensitive than wall time to
    other jobs on a shared machine."""
    c0 = time.process_time()
    out = fn(*args)
    return out, time.process_time() - c0


def _row(**kw: Any) -> dict[str, Any]:
    kw["speedup_wall"] = kw["ref_wall_us"] / kw["ours_wall_us"]
    kw["speedup_cpu"] = kw["ref_cpu_us"] / kw["ours_cpu_us"]
    return kw


def measure(quick: bool = False) -> dict[str, Any]:
    """Run every measurement; returns rows for the table (and prints progress)."""
    single_t, mc_r, mc_t, mc_ref = (600, 10, 300, 2) if quick else (SINGLE_T, MC_R, MC_T, MC_REF)
    rows, setups = [], []
    for case_name, make_case in CASES.items():
        case = make_case()
        model = case.model
        ds = case.dataset(single_t, 0)
        mc = [case.dataset(mc_t, seed) for seed in range(mc_r)]
        for fname, (mod, ref_run) in _FILTERS.items():
            cfg = mod.Config(**case.settings)
            print(f"  {case_name} {fname}: compile", flush=True)
            setups.append({"model": case.name, "filter": fname,
                           **_setup_times(mod, model, ds, cfg)})
            ours = [_timed(mod.run, model, ds, cfg) for _ in range(REPEATS)]
            print(f"  {case_name} {fname}: filterpy single run", flush=True)
            ref_run(model, ds.slice(0, 5), cfg)  # imports filterpy outside the timing
            ref, ref_cpu = _timed(ref_run, model, ds, cfg)
            rows.append(_row(
                model=case.name, filter=fname, run=f"single, T = {single_t}",
                ours_wall_us=1e6 * statistics.median(t.time_per_sample_s for t, _ in ours),
                ours_cpu_us=1e6 * statistics.median(t.extra["cpu_per_sample_s"] for t, _ in ours),
                # the whole estimators.run() call (binding, packing, traces): process CPU
                whole_cpu_us=1e6 * statistics.median(c for _, c in ours) / single_t,
                ref_wall_us=1e6 * float(np.median(ref.sample_time_s)),
                ref_cpu_us=1e6 * ref_cpu / single_t,
                diff=reference.relative_difference(ours[0][0].x_hat, ref.x_hat)))
            print(f"  {case_name} {fname}: Monte Carlo", flush=True)
            batches = [_timed(mod.run_batch, model, mc, cfg, [None] * mc_r) for _ in range(3)]
            refs = [_timed(ref_run, model, d, cfg) for d in mc[:mc_ref]]
            diff = max(reference.relative_difference(b.x_hat, r.x_hat)
                       for b, (r, _) in zip(batches[0][0], refs, strict=False))
            rows.append(_row(
                model=case.name, filter=fname,
                run=f"Monte Carlo {mc_r} × {mc_t} (filterpy: {mc_ref} of them)",
                ours_wall_us=1e6 * statistics.median(b[0].time_per_sample_s for b, _ in batches),
                ours_cpu_us=1e6 * statistics.median(b[0].extra["cpu_per_sample_s"]
                                                    for b, _ in batches),
                whole_cpu_us=1e6 * statistics.median(c for _, c in batches) / (mc_r * mc_t),
                ref_wall_us=1e6 * float(np.median(np.concatenate(
                    [r.sample_time_s for r, _ in refs]))),
                ref_cpu_us=1e6 * sum(c for _, c in refs) / (mc_ref * mc_t), diff=diff))
    long = _long_monte_carlo(*((10, 2000) if quick else (LONG_R, LONG_T)))
    return {"rows": rows, "setups": setups, "long": long, "jacobians": _jacobian_variants(),
            "tiers": _build_tiers(quick, rows)}


def _jacobian_variants(T: int = 3000) -> list[dict[str, Any]]:
    """The EV transition and its Jacobian ∂F/∂x three ways, each compiled and mapped over T
    states: RK4 variational equations in SX (what the EKF and MHE gn use), AD of the
    unrolled RK4 in SX, and the variational equations in MX with the stage (f, ∂f/∂x) as an
    SX function called per stage (not expanded). CPU µs per evaluation, generated
    instructions, and the largest difference from the SX variational Jacobian."""
    import casadi as ca
    from estune.estimators.compiled import BufferedCall
    from estune.models import get_model

    out = []
    old = os.environ.get("ESTUNE_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ESTUNE_CACHE_DIR"] = tmp
        try:
            for ss in (1, 5):
                m = get_model("ev_longitudinal", substeps=ss)
                x, u = m.symbols
                xn, A = ekf.transition_and_jacobian(m, x, u)
                fa = m.F(x, u)
                f = m.rhs(x, u)
                stage = ca.Function("stage", [x, u], [f, ca.jacobian(f, x)], {"cse": True})
                xm, um = ca.MX.sym("x", m.nx), ca.MX.sym("u", m.nu)
                h = m.Ts / ss
                xk, Phi = xm, ca.MX.eye(m.nx)
                for _ in range(ss):
                    k1, J1 = stage(xk, um)
                    d1 = J1 @ Phi
                    k2, J2 = stage(xk + h / 2 * k1, um)
                    d2 = J2 @ (Phi + h / 2 * d1)
                    k3, J3 = stage(xk + h / 2 * k2, um)
                    d3 = J3 @ (Phi + h / 2 * d2)
                    k4, J4 = stage(xk + h * k3, um)
                    d4 = J4 @ (Phi + h * d3)
                    xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                    Phi = Phi + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
                variants = [
                    ("SX, RK4 variational equations", ca.Function(
                        "jv", [x, u], [xn, A], {"cse": True})),
                    ("SX, AD of the unrolled RK4", ca.Function(
                        "ja", [x, u], [fa, ca.jacobian(fa, x)], {"cse": True})),
                    ("MX, variational, stage calls", ca.Function("jm", [xm, um], [xk, Phi]))]
                rng = np.random.default_rng(0)
                X = np.array([5.0, 16.7, 16.7, 16.9, 16.9, 0.8])[:, None] \
                    + 0.01 * rng.random((m.nx, T))
                Uv = np.tile(np.array([0.0, 0.0, 4.0, 4.0])[:, None], (1, T))
                ref = None
                for label, fn in variants:
                    Xs, Us = ca.MX.sym("X", m.nx, T), ca.MX.sym("U", m.nu, T)
                    mapped = ca.Function(f"{fn.name()}_map{ss}", [Xs, Us],
                                         [ca.densify(e) for e in fn.map(T)(Xs, Us)])
                    lib = compiled.get_compiled(
                        {"kind": f"jacbench_{fn.name()}_{ss}"},
                        lambda name, g=mapped: ca.Function(name, g.mx_in(),
                                                           g.call(g.mx_in()))).fn
                    call = BufferedCall(lib)
                    cpus = []
                    for _ in range(7):
                        c0 = time.process_time()
                        res = call(X, Uv)
                        cpus.append(time.process_time() - c0)
                    if ref is None:
                        ref = res[1]
                    instr = (fn.expand() if fn.is_a("MXFunction") else fn).n_instructions()
                    out.append({"substeps": ss, "variant": label,
                                "cpu_us": 1e6 * statistics.median(cpus) / T,
                                "instructions": instr,
                                "diff": float(np.max(np.abs(res[1] - ref)))})
        finally:
            if old is None:
                os.environ.pop("ESTUNE_CACHE_DIR", None)
            else:
                os.environ["ESTUNE_CACHE_DIR"] = old
            compiled.clear_memory_cache()
    return out


TIERS = ("default", "native", "fast")
_FIELDS = ("x_hat", "x_std", "innovations", "nis", "residuals", "status")


def _build_tiers(quick: bool, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The EV EKF/UKF built with each ``ESTUNE_JIT_CFLAGS`` tier (default, native, fast), same
    process and data, runs interleaved: loop and whole-call CPU per sample (median of
    REPEATS), the whole call's speed-up over the single-run filterpy CPU of the main table
    (same process), and how far each tier's outputs are from the default's (bit-for-bit or
    the max relative difference over the outputs)."""
    T = 1000 if quick else 6000
    out = []
    old = os.environ.get("ESTUNE_JIT_CFLAGS")
    try:
        for case_key, fname in (("ev_longitudinal_1", "ekf"), ("ev_longitudinal", "ekf"),
                                ("ev_longitudinal_1", "ukf"), ("ev_longitudinal", "ukf")):
            case = CASES[case_key]()
            ds = case.dataset(T, 0)
            mod = _FILTERS[fname][0]
            cfg = mod.Config(**case.settings)
            runs: dict[str, list[tuple[Any, float]]] = {t: [] for t in TIERS}
            for tier in TIERS:
                os.environ["ESTUNE_JIT_CFLAGS"] = "" if tier == "default" else tier
                mod.run(case.model, ds.slice(0, 10), cfg)  # build outside the timing
            for _ in range(REPEATS):
                for tier in TIERS:
                    os.environ["ESTUNE_JIT_CFLAGS"] = "" if tier == "default" else tier
                    runs[tier].append(_timed(mod.run, case.model, ds, cfg))
            ref = next(r["ref_cpu_us"] for r in rows if r["model"] == case.name
                       and r["filter"] == fname and r["run"].startswith("single"))
            base = runs["default"][0][0]
            for tier in TIERS:
                tr = runs[tier][0][0]
                same = all(np.array_equal(getattr(tr, k), getattr(base, k), equal_nan=True)
                           for k in _FIELDS)
                diff = max(reference.relative_difference(getattr(tr, k), getattr(base, k))
                           for k in ("x_hat", "x_std", "innovations"))
                whole = 1e6 * statistics.median(c for _, c in runs[tier]) / T
                out.append({"model": case.name, "filter": fname, "tier": tier, "T": T,
                            "loop_us": 1e6 * statistics.median(
                                t.extra["cpu_per_sample_s"] for t, _ in runs[tier]),
                            "whole_us": whole, "speedup": ref / whole, "same": same,
                            "diff": diff,
                            "status_same": np.array_equal(tr.status, base.status)})
    finally:
        if old is None:
            os.environ.pop("ESTUNE_JIT_CFLAGS", None)
        else:
            os.environ["ESTUNE_JIT_CFLAGS"] = old
    return out


def _long_monte_carlo(R: int, T: int) -> dict[str, Any]:
    case = CASES["battery"]()
    datasets = [case.dataset(T, seed) for seed in range(R)]
    cfg = ekf.Config(**case.settings)
    ekf.run(case.model, datasets[0].slice(0, 10), cfg)  # compile outside the timing
    print(f"  battery ekf: Monte Carlo {R} × {T}", flush=True)
    t0 = time.perf_counter()
    traces = ekf.run_batch(case.model, datasets, cfg, [None] * R)
    wall = time.perf_counter() - t0
    failed = sum(t.failed_samples for t in traces)
    return {"R": R, "T": T, "wall_s": wall, "per_sample_us": 1e6 * wall / (R * T),
            "failed_samples": failed}


def render(res: dict[str, Any]) -> str:
    """The markdown section."""
    lines = [f"## {TITLE}", "",
             ("Same model, data and settings in one process; times in µs per sample, setup "
              "excluded. Wall: ours = median over repeated runs of the whole-record mean, "
              "filterpy = median of its per-sample times (which skips samples where it was "
              "descheduled; ours cannot). CPU: process CPU time (all threads) per sample of "
              "the filter loop, median over repeats for ours, one run for filterpy; on this "
              "shared machine the CPU columns are the steadier comparison. Max rel. diff: max "
              "over states of max_k |ours − filterpy| / max_k |filterpy| (target < 1e-8). "
              "Issue 17 goals for the whole call: battery EKF/UKF ≥ 300×, EV EKF ≥ 300×, EV "
              "UKF ≥ 200×."), "",
             ("| model | filter | run | ours wall | ours CPU | whole call CPU | whole / loop "
              "| filterpy wall | filterpy CPU | speed-up wall | speed-up CPU | speed-up CPU, "
              "whole call | max rel. diff |"),
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in res["rows"]:
        lines.append(f"| {r['model']} | {r['filter']} | {r['run']} | {r['ours_wall_us']:.2f} | "
                     f"{r['ours_cpu_us']:.2f} | {r['whole_cpu_us']:.2f} | "
                     f"{r['whole_cpu_us'] / r['ours_cpu_us']:.2f}× | {r['ref_wall_us']:.1f} | "
                     f"{r['ref_cpu_us']:.1f} | {r['speedup_wall']:.0f}× | "
                     f"{r['speedup_cpu']:.0f}× | {r['ref_cpu_us'] / r['whole_cpu_us']:.0f}× | "
                     f"{r['diff']:.1e} |")
    lines += ["", ("Whole call CPU: process CPU time of the whole `run`/`run_batch` call per "
                   "sample (binding, data packing, the compiled loop, traces; setup is a "
                   "memory-cache hit), what a quick run, a tuning trial or a Monte Carlo pays; "
                   "issue 17 target: within 1.5× of the loop.")]
    lines += ["", ("Setup [s]: compile = empty cache (CasADi code generation + gcc with "
                   "`compiled.CFLAGS`); "
                   "disk = load the cached library (a new process); memory = in-process hit "
                   "(a slider re-run). VM = the same loop in CasADi's virtual machine, no "
                   "compiler: its setup [s] and CPU time [µs/sample] (what "
                   "`ESTUNE_JIT_BACKGROUND=1` serves while gcc runs)."), "",
              "| model | filter | compile | disk | memory | VM setup | VM CPU |",
              "|---|---|---:|---:|---:|---:|---:|"]
    for s in res["setups"]:
        lines.append(f"| {s['model']} | {s['filter']} | {s['compile_s']:.2f} | "
                     f"{s['disk_s']:.4f} | {s['memory_s']:.5f} | {s['vm_setup_s']:.2f} | "
                     f"{s['vm_cpu_us']:.1f} |")
    lines += ["", ("EV transition and Jacobian ∂F/∂x (what the EKF step and every MHE gn "
                   "slot evaluate), compiled (`compiled.CFLAGS`) and mapped over 3000 states; "
                   "CPU µs per evaluation including the numpy buffer copies; instructions of "
                   "the generated function; max |A − A_SX variational|."), "",
              "| sub-steps | variant | CPU µs | instructions | max diff |",
              "|---:|---|---:|---:|---:|"]
    for j in res["jacobians"]:
        lines.append(f"| {j['substeps']} | {j['variant']} | {j['cpu_us']:.2f} | "
                     f"{j['instructions']} | {j['diff']:.1e} |")
    lines += ["", ("Build tiers (`ESTUNE_JIT_CFLAGS`): default `" + " ".join(compiled.CFLAGS)
                   + "`; native `" + " ".join(compiled.NATIVE_CFLAGS) + "` (opt-in, "
                   "`-ffp-contract=off` keeps it bit-for-bit the default's); fast `"
                   + " ".join(compiled.FAST_CFLAGS) + "` (opt-in, not bit-for-bit). CPU "
                   f"µs/sample, median of {REPEATS} interleaved runs per tier; speed-up = "
                   "filterpy's single-run CPU (table above, same process) / our whole "
                   "call; vs default: bit-for-bit, or the max relative difference of "
                   "x_hat, x_std and the innovations (and whether the status flags are "
                   "equal)."), "",
              ("| model | filter | T | tier | loop CPU | whole call CPU | speed-up CPU, whole "
               "call | vs default |"), "|---|---|---:|---|---:|---:|---:|---|"]
    for n in res["tiers"]:
        if n["same"]:
            vs = "bit-for-bit"
        else:
            vs = f"{n['diff']:.1e}" + ("" if n["status_same"] else ", status differs")
        lines.append(f"| {n['model']} | {n['filter']} | {n['T']} | {n['tier']} | "
                     f"{n['loop_us']:.2f} | {n['whole_us']:.2f} | {n['speedup']:.0f}× | "
                     f"{vs} |")
    lg = res["long"]
    lines += ["", (f"Battery EKF Monte Carlo, {lg['R']} realisations × {lg['T']} samples "
              f"(one mapped call per chunk, {compiled_threads()} threads): "
              f"**{lg['wall_s']:.2f} s** wall ({lg['per_sample_us']:.2f} µs per sample; target "
              f"< 10 s), {lg['failed_samples']} flagged samples."), ""]
    return "\n".join(lines)


def compiled_threads() -> int:
    from estune.estimators import kalman

    return kalman.MC_THREADS


def run(quick: bool = False) -> str:
    text = render(measure(quick))
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return text.rstrip() + f"\n\nLoad average after the run: {load}.\n"
