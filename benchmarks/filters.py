"""Compiled EKF/UKF against filterpy: same model, data and settings, same process.

For the battery (5 states) and EV (6 states) models:
- a single run of SINGLE_T samples: ours = median over REPEATS runs of the mean time per
  sample (the compiled loop has no per-sample clock); filterpy = median of its per-sample times
  in one run;
- a Monte Carlo of MC_R realisations of MC_T samples: ours maps the compiled loop over all
  realisations in one call; filterpy loops in Python over the first MC_REF of them (timing it
  on all 100 would take most of an hour on the EV UKF), per-sample time as above;
- the agreement: max over states of max_k |ours − filterpy| / max_k |filterpy|;
- setup: compile time with an empty cache, then the time to get the function from the disk
  cache (new process, same machine) and from the in-process cache (a slider re-run).
Plus a long battery EKF Monte Carlo (LONG_R × LONG_T samples, target < 10 s).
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
            setups.append({"model": case_name, "filter": fname,
                           **_setup_times(mod, model, ds, cfg)})
            ours = [_timed(mod.run, model, ds, cfg) for _ in range(REPEATS)]
            print(f"  {case_name} {fname}: filterpy single run", flush=True)
            ref_run(model, ds.slice(0, 5), cfg)  # imports filterpy outside the timing
            ref, ref_cpu = _timed(ref_run, model, ds, cfg)
            rows.append(_row(
                model=case_name, filter=fname, run=f"single, T = {single_t}",
                ours_wall_us=1e6 * statistics.median(t.time_per_sample_s for t, _ in ours),
                ours_cpu_us=1e6 * statistics.median(t.extra["cpu_per_sample_s"] for t, _ in ours),
                ref_wall_us=1e6 * float(np.median(ref.sample_time_s)),
                ref_cpu_us=1e6 * ref_cpu / single_t,
                diff=reference.relative_difference(ours[0][0].x_hat, ref.x_hat)))
            print(f"  {case_name} {fname}: Monte Carlo", flush=True)
            batches = [_timed(mod.run_batch, model, mc, cfg, [None] * mc_r) for _ in range(3)]
            refs = [_timed(ref_run, model, d, cfg) for d in mc[:mc_ref]]
            diff = max(reference.relative_difference(b.x_hat, r.x_hat)
                       for b, (r, _) in zip(batches[0][0], refs, strict=False))
            rows.append(_row(
                model=case_name, filter=fname,
                run=f"Monte Carlo {mc_r} × {mc_t} (filterpy: {mc_ref} of them)",
                ours_wall_us=1e6 * statistics.median(b[0].time_per_sample_s for b, _ in batches),
                ours_cpu_us=1e6 * statistics.median(b[0].extra["cpu_per_sample_s"]
                                                    for b, _ in batches),
                ref_wall_us=1e6 * float(np.median(np.concatenate(
                    [r.sample_time_s for r, _ in refs]))),
                ref_cpu_us=1e6 * sum(c for _, c in refs) / (mc_ref * mc_t), diff=diff))
    long = _long_monte_carlo(*((10, 2000) if quick else (LONG_R, LONG_T)))
    return {"rows": rows, "setups": setups, "long": long}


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
              "the filter loop, median over repeats for ours, one run for filterpy; on this shared machine the "
              "CPU columns are the steadier comparison. Max rel. diff: max over states of "
              "max_k |ours − filterpy| / max_k |filterpy| (target < 1e-8). Speed-up target "
              "≥ 50×."), "",
             ("| model | filter | run | ours wall | ours CPU | filterpy wall | filterpy CPU "
              "| speed-up wall | speed-up CPU | max rel. diff |"),
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in res["rows"]:
        lines.append(f"| {r['model']} | {r['filter']} | {r['run']} | {r['ours_wall_us']:.2f} | "
                     f"{r['ours_cpu_us']:.2f} | {r['ref_wall_us']:.1f} | {r['ref_cpu_us']:.1f} | "
                     f"{r['speedup_wall']:.0f}× | {r['speedup_cpu']:.0f}× | {r['diff']:.1e} |")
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
    return render(measure(quick))
