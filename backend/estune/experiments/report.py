"""``report.md`` of a job: our numbers in the thesis's table layout, published values beside
them, and the ratio ours / published."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .prose import fill, fmt
from .results import DEFINITIONS

#: metrics shown in the main tables, in this order (others go to the appendix table)
MAIN_METRICS = ("rmse", "armse", "rmse_thesis", "armse_thesis", "r2", "rmse_mc", "armse_mc")
METRIC_TITLES = {
    "rmse": "RMSE sqrt(mean e²), per run",
    "armse": "ARMSE (sqrt(mean e²) over the last S+1 samples, per run)",
    "rmse_thesis": "thesis mean RMSE(t), per run (mean |e|)",
    "armse_thesis": "thesis ARMSE (mean RMSE(t) over the last S+1 samples, per run)",
    "rmse_mc": "RMSE over realisations (time mean of RMSE(t), eq. 4-46)",
    "armse_mc": "ARMSE over realisations (eq. 4-47)",
    "r2": "R² (floored at 0)",
    "r2_raw": "R² (raw)",
    "time_per_sample_s": "time per sample [s] (setup excluded; a batched call's share, see "
                         "Timing)",
    "time_per_sample_single_s": "time per sample [s] of one realisation run alone (once per "
                                "tuning; setup excluded)",
    "posterior_std": "median posterior std (the estimator's own σ)",
    "coverage_2sigma": "fraction of samples with |e| ≤ 2σ",
    "setup_s": "setup [s]",
    "run_s": "whole-run time [s] (setup excluded)",
    "wall_s": "wall time of the estimator call [s] (setup included)",
    "residual_rmse": "output residual RMSE",
    "nis_mean": "mean NIS",
    "nis_in_band": "fraction of NIS inside the 95 % chi-square band",
    "whiteness": "fraction of innovation autocorrelation lags inside ±1.96/√T",
}


def _table(header: list[str], rows: Iterable[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def render_report(job: Any, doc: dict[str, Any], figures: list[str] | None = None,
                  command: str = "") -> str:
    """Markdown text of the report for a results document (see ``results_document``)."""
    summary = doc["summary"]
    runs = doc["runs"]
    labels = list(dict.fromkeys(e.label for e in job.estimators))
    noises = list(dict.fromkeys(float(n) for n in job.noise))
    failed = [r for r in runs if r["status"] != "ok"]
    out = [f"# {job.title or job.job}", ""]
    problems: list[str] = []
    if job.description:
        out += [fill(job.description.strip(), doc, problems), ""]
    out += [
        f"- job: `{job.job}`" + (f" (reproduces {', '.join(job.reproduces)})"
                                 if job.reproduces else ""),
        f"- model: `{job.model.name}`, dataset: "
        + (f"simulated `{job.dataset.simulate}` {job.dataset.options or ''}"
           if job.dataset.simulate else f"`{job.dataset.name}`"),
        f"- noise levels: {noises}; realisations per level: {len(job.seed_list)}; "
        f"ARMSE over the last {job.metrics.armse_last + 1} samples",
        f"- runs: {len(runs)} ({len(runs) - len(failed)} ok, {len(failed)} failed); "
        f"estune {doc.get('estune_version', '')}",
    ]
    if command:
        out += [f"- produced by: `{command}`"]
    # before the tables: a warning read after the numbers comes too late
    warned = list(dict.fromkeys([*problems,
                                 *(w for r in runs for w in r.get("warnings") or [])]))
    if warned:
        out += ["", "**Warnings** (`warnings` of the runs in results.json):", ""]
        out += [f"- {w}" for w in warned]
    out += ["", "Cells: ours mean ± std over realisations [published; ratio ours/published].",
            DEFINITIONS + " Published values are the thesis's definitions and sit beside "
            "`rmse_thesis`/`armse_thesis`. Outputs (e.g. U_t) are scored noise-free.",
            "Thesis timings are MATLAB on a 2.6 GHz i7 (the speed to beat, not to match).", ""]
    index: dict[tuple[str, str, str, float], dict[str, Any]] = {
        (r["label"], r["variable"], r["metric"], float(r["noise"])): r for r in summary}
    variables = list(job.metrics.variables)
    timings = ("time_per_sample_s", "time_per_sample_single_s", "run_s", "setup_s", "wall_s")
    for metric in (*MAIN_METRICS, *timings):
        vars_here = [""] if metric in timings else variables
        for var in vars_here:
            cells = {(lab, n): index.get((lab, var, metric, n)) for lab in labels for n in noises}
            if not any(cells.values()):
                continue
            title = METRIC_TITLES.get(metric, metric)
            out += [f"## {title}" + (f": `{var}`" if var else ""), ""]
            rows = []
            for n in noises:
                row = [fmt(n)]
                for lab in labels:
                    row.append(_cell(cells[(lab, n)]))
                rows.append(row)
            out += _table(["noise", *labels], rows) + [""]
    out += timing_note(runs)
    # consistency metrics in one compact table
    cons = [r for r in summary if r["metric"] in ("nis_mean", "nis_in_band", "whiteness",
                                                   "residual_rmse", "r2_raw", "posterior_std",
                                                   "coverage_2sigma")
            or r["metric"].endswith(("_min", "_median", "_max"))]
    if cons:
        out += ["## Other metrics", ""]
        out += _table(["label", "noise", "metric", "variable", "mean", "std", "n"],
                      ([r["label"], fmt(r["noise"]), r["metric"], r["variable"] or "–",
                        fmt(r["mean"]), fmt(r["std"]), str(r["n"])] for r in cons)) + [""]
    pubs = [r for r in summary if r.get("published") is not None]
    if pubs:
        out += ["## Ours against published", ""]
        out += _table(["source", "label", "variable", "metric", "noise", "ours (mean ± std)",
                       "published (mean ± std)", "ratio of means"],
                      ([r.get("source", ""), r["label"], r["variable"] or "–", r["metric"],
                        fmt(r["noise"]), _pm(r["mean"], r["std"], r["n"]),
                        _pm(r["published"], r.get("published_std"), 2), fmt(r["ratio"])]
                       for r in pubs)) + [""]
    ran = {e.estimator for e in job.estimators}
    others = [p for p in job.published if p.estimator not in ran]
    if others:
        out += ["## Published values of estimators not run by this job", ""]
        out += _table(["source", "estimator", "variable", "metric", "noise", "stat", "value"],
                      ([p.source, p.estimator, p.variable or "–", p.metric, fmt(p.noise),
                        p.stat, fmt(p.value)] for p in others)) + [""]
    if failed:
        out += ["## Failed runs", ""]
        out += _table(["label", "noise", "seed", "reason"],
                      ([r["label"], fmt(r["noise"]), str(r["seed"]), r["reason"]]
                       for r in failed[:50])) + [""]
    lacking = {v: why for r in runs for v, why in (r.get("metrics_missing") or {}).items()}
    if lacking:
        out += ["## Variables without truth", "",
                "Asked for in `metrics.variables` but not scored (see `metrics_missing` of "
                "the runs in results.json):", ""]
        out += [f"- `{v}`: {why}" for v, why in lacking.items()] + [""]
    degraded = [r for r in runs if r["status"] == "ok" and r.get("failed_samples")]
    if degraded:
        out += [f"{len(degraded)} run(s) had flagged samples (repaired covariance, skipped "
                "update, non-finite values); see `failed_samples` in results.json.", ""]
    if figures:
        out += ["## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures] + [""]
    return "\n".join(out)


def timing_note(runs: list[dict[str, Any]]) -> list[str]:
    """How time per sample was measured (issue 18 #5), from the run records."""
    from estune.estimators.kalman import MC_THREADS

    ok = [r for r in runs if r.get("status") == "ok"
          and (r.get("metrics") or {}).get("time_per_sample_s") is not None]
    if not ok:
        return []
    batches = sorted({int((r["metrics"]).get("timing_batch") or 0) for r in ok})
    singles = sum(1 for r in ok if r["metrics"].get("time_per_sample_single_s") is not None)
    lines = ["## Timing", "",
             "Time per sample is wall-clock time (`time.perf_counter`) of the estimator's loop "
             "over the record, setup (compilation, building the problem) excluded, on the "
             "shared 2-core development machine while other jobs ran. "]
    if any(b > 1 for b in batches):
        lines[-1] += (
            "Monte Carlo realisations of one tuning are run in one batched call "
            f"(compiled EKF/UKF: a CasADi map over the realisations on {MC_THREADS} threads; "
            "compiled Gauss–Newton MHE: one serial map of the whole run over the "
            "realisations); `time_per_sample_s` is that call's wall time divided by "
            f"realisations × samples, which can flatter one run's latency by up to "
            f"{MC_THREADS}× for the threaded maps. `time_per_sample_single_s` is the first "
            "realisation run again alone, in the same process, once per tuning and noise "
            "level (n = 1 in its row); `cpu_per_sample_s` is process CPU time (all threads) "
            "per sample, where the estimator reports it.")
    elif batches == [0]:
        lines[-1] += "(Stored before the timing method was recorded: batch size unknown.)"
    else:
        lines[-1] += ("Every run was timed alone (no batching): `time_per_sample_s` is a "
                      "single-run figure.")
    lines[-1] += (f" Realisations per timed call: {', '.join(str(b) for b in batches if b)}"
                  f"; runs with a single-run figure: {singles}.")
    return [*lines, ""]


def _pm(mean: Any, std: Any, n: int) -> str:
    return fmt(mean) + (f" ± {fmt(std)}" if std is not None and n > 1 else "")


def _cell(row: dict[str, Any] | None) -> str:
    if row is None:
        return "–"
    s = fmt(row["mean"])
    if row.get("std") is not None and row.get("n", 0) > 1:
        s += f" ± {fmt(row['std'])}"
    if row.get("published") is not None:
        s += f" [{fmt(row['published'])}; {fmt(row.get('ratio'))}]"
    return s


def write_report(job: Any, doc: dict[str, Any], out_dir: Path, figures: list[str] | None = None,
                 command: str = "") -> Path:
    path = Path(out_dir) / "report.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(render_report(job, doc, figures, command) + "\n")
    tmp.replace(path)
    return path
