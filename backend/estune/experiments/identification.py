"""Identification jobs (``kind: identification``): LS/RLS parameter estimates against the
true parameters of simulated data (SPEC §5 T6).

Each run identifies the model's linear-in-parameters regressor on one realisation and reports
``metrics.error_pct[name] = 100 (Θ̂ − Θ) / Θ`` and ``metrics.estimate[name]`` per parameter, so
the summary rows have ``metric: "error_pct"`` and ``variable`` = the parameter name. With an
output folder it writes ``results.json`` (the runner's document), ``report.md`` (one table per
noise level in the thesis's layout, published values beside ours) and figures.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from .kinds import WholeJobKind, validate_options
from .prose import fill, fmt
from .report import timing_note
from .runner import (
    Executor,
    Progress,
    RunResult,
    RunSpec,
    _why,
    atomic_write_text,
    build_dataset,
    build_model,
    expand,
    results_document,
    summarise,
)
from .spec import JobSpec


class SweepSpec(BaseModel):
    """Rerun estimator ``labels`` (default: all) with the dataset option ``option`` set to each
    of ``values``, the ``fixed`` options held for the sweep."""

    model_config = ConfigDict(extra="forbid")
    option: str = Field(min_length=1)
    values: list[Any] = Field(min_length=1)
    labels: list[str] | None = None
    fixed: dict[str, Any] = Field(default_factory=dict)

    @field_validator("labels")
    @classmethod
    def _known(cls, v: list[str] | None, info: ValidationInfo) -> list[str] | None:
        job = (info.context or {}).get("job")
        if v is not None and job is not None:
            known = {e.label for e in job.estimators}
            unknown = [lab for lab in v if lab not in known]
            if unknown:
                raise ValueError(f"no estimators labelled {unknown}; known: {sorted(known)}")
        return v


class IdentificationOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    #: one sweep or several (results.json ``sweep``, one report table per option)
    sweep: SweepSpec | list[SweepSpec] = Field(default_factory=list)
    #: published error ranges per parameter, for the report
    published_ranges: dict[str, Any] = Field(default_factory=dict)
    #: report prose: how ours differs from the thesis, and the discussion
    differences: str = ""
    discussion: str = ""

    @property
    def sweeps(self) -> list[SweepSpec]:
        return self.sweep if isinstance(self.sweep, list) else [self.sweep]


class IdentificationKind(WholeJobKind):
    name = "identification"
    Options = IdentificationOptions

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_identification_job(job, out_dir, progress, executor)


def execute_identification_run(run: RunSpec) -> RunResult:
    """One identification run. Never raises: a failure comes back as ``status = "failed"``."""
    from estune import estimators

    try:
        ds = build_dataset(run.dataset, run.noise, run.seed, run.max_samples)
        model = build_model(run.model, ds)
        config = estimators.parse_config({**run.estimator.config,
                                          "estimator": run.estimator.estimator})
    except Exception as exc:
        return RunResult(run=run, status="failed", reason=f"setup: {_why(exc)}")
    try:
        t0 = time.perf_counter()
        trace = estimators.run(model, ds, config)
        wall = time.perf_counter() - t0
    except Exception as exc:
        return RunResult(run=run, status="failed", reason=f"estimator: {_why(exc)}")
    extra = trace.extra
    metrics: dict[str, Any] = {
        "estimate": dict(extra.get("theta", {})),
        "time_per_sample_s": float(trace.time_per_sample_s),
        "setup_s": float(trace.setup_s),
        "wall_s": float(wall),
        # every identification run is timed alone (no batching)
        "timing_batch": 1,
        "time_per_sample_single_s": float(trace.time_per_sample_s),
        "samples_used": int(extra.get("samples_used", 0)),
        "samples_excluded": int(extra.get("samples_excluded", 0)),
    }
    if "error_pct" in extra:
        metrics["error_pct"] = dict(extra["error_pct"])
    return RunResult(run=run, status="ok", metrics=metrics, samples=int(trace.T),
                     failed_samples=int(trace.failed_samples), t=np.asarray(ds.t),
                     variables=list(trace.state_names), estimate=np.asarray(trace.x_hat))


def run_identification_job(job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
                           executor: Executor | None = None) -> list[RunResult]:
    """Expand the job (noise × estimator × seed), run everything, write outputs to out_dir.

    ``options.sweep = {option, values, labels}`` (or a list of such) also reruns the listed
    estimator labels with the dataset option (e.g. the sampling interval ``dt``) set to each
    value; the mean errors go into ``results.json`` under ``sweep`` and into one table per
    option in the report."""
    runs = expand(job)
    results = _execute(runs, executor, progress)
    sweeps = validate_options(IdentificationOptions, job).sweeps
    sweep = [row for spec in sweeps for row in _sweep(job, spec, executor)] if sweeps else None
    if out_dir is not None:
        write_identification_outputs(job, results, out_dir, sweep=sweep)
    return results


def _execute(runs: list[RunSpec], executor: Executor | None,
             progress: Progress | None = None) -> list[RunResult]:
    mapper = executor.map if executor is not None else map
    results: list[RunResult] = []
    for res in mapper(execute_identification_run, runs):
        results.append(res)
        if progress is not None:
            progress(len(results), len(runs), res)
    return results


def _sweep(job: JobSpec, spec: SweepSpec, executor: Executor | None) -> list[dict[str, Any]]:
    option, values, fixed = spec.option, spec.values, spec.fixed
    labels = spec.labels if spec.labels is not None else [e.label for e in job.estimators]
    rows: list[dict[str, Any]] = []
    for value in values:
        data = job.model_dump()
        data["dataset"]["options"] = {**data["dataset"]["options"], **fixed, option: value}
        data["estimators"] = [e for e in data["estimators"] if e["label"] in labels]
        data["published"], data["options"] = [], {}
        sub = JobSpec.model_validate(data)
        for row in summarise(sub, _execute(expand(sub), executor)):
            if row["metric"] in ("error_pct", "error_pct_min", "error_pct_max"):
                rows.append({"option": option, "value": value, "fixed": dict(fixed), **row})
    return rows


# ---- outputs ---------------------------------------------------------------------------------
def write_identification_outputs(job: JobSpec, results: list[RunResult], out_dir: str | Path,
                                 figures: bool = True,
                                 sweep: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = results_document(job, results)
    if sweep is not None:
        doc["sweep"] = sweep
    atomic_write_text(out / "results.json", json.dumps(doc, indent=1, allow_nan=False))
    truth = _true_parameters(job)
    figs = _figures(job, results, out, truth) if figures else []
    atomic_write_text(out / "report.md", render_identification_report(job, doc, figs, out, truth))
    return doc


def _true_parameters(job: JobSpec) -> dict[str, float]:
    """The true parameters of the job's data (the noise-free first realisation)."""
    try:
        ds = build_dataset(job.dataset, 0.0, job.seed_list[0], job.limits.max_samples)
    except Exception:
        return {}
    return {str(k): float(v) for k, v in (ds.meta or {}).get("true_params", {}).items()}


def _parameter_names(doc: dict[str, Any]) -> list[str]:
    names: list[str] = []
    for run in doc["runs"]:
        for n in (run.get("metrics", {}).get("error_pct") or {}):
            if n not in names:
                names.append(n)
    return names


def render_identification_report(job: JobSpec, doc: dict[str, Any], figures: list[str],
                                 out: Path, truth: dict[str, float]) -> str:
    names = _parameter_names(doc)
    labels = list(dict.fromkeys(e.label for e in job.estimators))
    rows = {(r["label"], r["variable"], r["metric"], r["noise"]): r for r in doc["summary"]}
    opts = validate_options(IdentificationOptions, job)
    ranges = dict(opts.published_ranges)
    lines = [f"# {job.title or job.job}", ""]
    lines += [f"Generated by `.venv/bin/estune run jobs/{job.job}.yaml --out {out}`"
              f" ({len(doc['runs'])} runs, {len(job.seed_list)} noise realisations per cell; "
              "errors are mean ± std over the realisations, in %).", ""]
    problems: list[str] = []
    differences = opts.differences
    if differences:
        lines += ["## How ours differs from the thesis, and why", "",
                  fill(str(differences).strip(), doc, problems), ""]
    if job.description:
        lines += [fill(job.description.strip(), doc, problems), ""]
    noise_model = job.dataset.options.get("noise_model")
    noise_what = {"relative_sample": "of each sample (multiplicative)",
                  "relative_rms": "of each signal's RMS (additive)"}.get(
        str(noise_model), "of each signal's RMS")
    failed = [r for r in doc["runs"] if r["status"] != "ok"]
    if failed:
        lines += [f"**{len(failed)} runs failed**, e.g. {failed[0]['label']}: "
                  f"{failed[0]['reason']}", ""]
    for noise in job.noise:
        lines += [f"## Noise {100 * noise:g} % {noise_what}", ""]
        header = ["parameter", "true"] + [f"{lab} error %" for lab in labels] + \
            ["thesis (LS/KF) error %"]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for n in names:
            cells = [n, fmt(truth.get(n))]
            for lab in labels:
                r = rows.get((lab, n, "error_pct", noise))
                cells.append("–" if r is None else f"{fmt(r['mean'])} ± {fmt(r['std'])}")
            pub = next((r["published"] for (lab, v, m, nz), r in rows.items()
                        if v == n and m == "error_pct" and nz == noise
                        and r.get("published") is not None), None)
            cells.append(fmt(pub) if pub is not None else "–")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    if ranges:
        lines += ["Published ranges over Tables 6.1–6.3 (LS and KF, all noise levels): "
                  + "; ".join(f"{k} {v}" for k, v in ranges.items()) + ".", ""]
    timing = [r for r in doc["summary"] if r["metric"] == "time_per_sample_s"]
    if timing:
        lines += ["Time per regressor sample (setup = building Φ excluded): "
                  + ", ".join(f"{r['label']} {fmt(r['mean'])} s" for r in timing
                              if r["noise"] == job.noise[0]) + ".", ""]
    sweep = doc.get("sweep") or []
    if sweep:
        groups = dict.fromkeys((r["option"], json.dumps(r.get("fixed") or {}, sort_keys=True))
                               for r in sweep)
        for option, fixed in groups:
            lines += _sweep_table([r for r in sweep if r.get("option") == option and json.dumps(
                r.get("fixed") or {}, sort_keys=True) == fixed], names)
    notes = opts.discussion
    if notes:
        lines += ["## Discussion", "", fill(str(notes).strip(), doc, problems), ""]
    lines += timing_note(doc["runs"])
    if problems:  # placed last but never silent: a stale reference prints ‹?› in the text
        lines += ["**Warnings**", ""] + [f"- {p}" for p in problems] + [""]
    for f in figures:
        lines += [f"![{f}]({f})", ""]
    return "\n".join(lines)


def _sweep_table(rows: list[dict[str, Any]], names: list[str]) -> list[str]:
    option = rows[0]["option"]
    fixed = rows[0].get("fixed") or {}
    held = (" (with " + ", ".join(f"`{k}: {fmt(v)}`" for k, v in fixed.items()) + ")"
            if fixed else "")
    lines = [f"## Sweep of the dataset option `{option}`{held}", "",
             "Mean ± std of the error in % over the same realisations, per estimator and "
             "noise level.", "",
             "| estimator | " + option + " | noise | " + " | ".join(names) + " |",
             "|" + "---|" * (3 + len(names))]
    def key(value: Any) -> Any:  # list values (e.g. noise channels) as their JSON text
        return value if isinstance(value, int | float | str) else json.dumps(value)

    order = {v: i for i, v in enumerate(dict.fromkeys(key(r["value"]) for r in rows))}
    cells: dict[tuple[str, Any, float], dict[str, dict[str, Any]]] = {}
    for r in rows:
        cells.setdefault((r["label"], key(r["value"]), r["noise"]), {})[r["variable"]] = r
    numeric = all(isinstance(v, int | float) for v in order)
    for (label, value, noise), per in sorted(
            cells.items(), key=lambda kv: (kv[0][0], kv[0][2],
                                           kv[0][1] if numeric else order[kv[0][1]])):
        vals = [f"{fmt(per[n]['mean'])} ± {fmt(per[n]['std'])}" if n in per else "–"
                for n in names]
        lines.append(f"| {label} | {fmt(value)} | {100 * noise:g} % | " + " | ".join(vals)
                     + " |")
    return lines + [""]


def _figures(job: JobSpec, results: list[RunResult], out: Path,
             truth: dict[str, float]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[str] = []
    ok = [r for r in results if r.status == "ok" and r.estimate is not None]
    if not ok:
        return written
    # running estimates (RLS) of the first realisation at each noise level
    shown = {job.noise[0], job.noise[-1]}  # lowest and highest noise keep the plot readable
    recursive = [r for r in ok if r.run.estimator.estimator == "rls"
                 and r.run.seed == job.seed_list[0] and r.run.noise in shown]
    if recursive and truth:
        names = recursive[0].variables
        fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.8 * len(names)), sharex=True)
        for r in recursive:
            for j, (ax, n) in enumerate(zip(np.atleast_1d(axes), names, strict=True)):
                true = truth.get(n, math.nan)
                e = 100 * (np.asarray(r.estimate)[:, j] - true) / true
                ax.plot(r.t, e, lw=0.8, label=f"{r.run.estimator.label}, noise {r.run.noise:g}")
                ax.set_ylabel(f"{n} error %")
                ax.set_ylim(-20, 20)
                ax.axhline(0, color="k", lw=0.5)
        np.atleast_1d(axes)[0].legend(fontsize=6, ncol=2)
        np.atleast_1d(axes)[-1].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(out / "rls_convergence.png", dpi=90)
        plt.close(fig)
        written.append("rls_convergence.png")
    # the drop test itself (first realisation, highest noise)
    try:
        ds = build_dataset(job.dataset, max(job.noise), job.seed_list[0],
                           job.limits.max_samples)
    except Exception:
        return written
    show = [n for n in ("z", "theta", "zdot", "thetadot", "Fz", "Fb") if n in ds.output_names]
    if show:
        fig, axes = plt.subplots(len(show), 1, figsize=(8, 1.6 * len(show)), sharex=True)
        for ax, n in zip(np.atleast_1d(axes), show, strict=True):
            j = ds.output_names.index(n)
            ax.plot(ds.t, ds.Z[:, j], lw=0.6)
            ax.set_ylabel(f"{n} [{ds.units.get(n, '')}]")
        np.atleast_1d(axes)[0].set_title(f"measured drop test, noise {max(job.noise):g}")
        np.atleast_1d(axes)[-1].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(out / "drop_test.png", dpi=90)
        plt.close(fig)
        written.append("drop_test.png")
    return written
