"""Job kind ``observability``: window-Jacobian rank and singular values along a record.

Job options (all optional)::

    options:
      L_max: 21            # window lengths 1..L_max (samples), or give `windows: [...]`
      stride: 1            # evaluate every stride-th window start
      rtol: 1.0e-6         # numerical rank: σ_i > rtol·σ_max of the scaled Jacobian
      show_windows: [1, 5, 10, 20]
      segments_window: 20  # list the rank-deficient stretches for this window length

The trajectory is the dataset's ground truth (the first noise level and base seed of the job
build it). Writes ``results.json`` (kind ``observability``), ``report.md`` and
``observability.png``; returns one record per window length for the CLI summary.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from .kinds import Progress, WholeJobKind, validate_options
from .results import SCHEMA_VERSION
from .spec import JobError, JobSpec


class ObservabilityOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    L_max: int = Field(21, ge=1, le=500)
    windows: list[int] | None = None
    stride: int = Field(1, ge=1)
    rtol: float = Field(1e-6, gt=0, lt=1)
    show_windows: list[int] | None = None
    segments_window: int | None = None


class ObservabilityKind(WholeJobKind):
    name = "observability"
    Options = ObservabilityOptions

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_observability_job(job, out_dir, progress, executor)


def run_observability_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                          executor: Any = None) -> list[dict[str, Any]]:
    from estune.analysis.observability import plot_observability, window_observability
    from estune.data.binding import bind

    from .runner import _clean, atomic_write_text, build_dataset, build_model

    opts = validate_options(ObservabilityOptions, job)
    noise = job.noise[0] if job.noise else 0.0
    ds = build_dataset(job.dataset, noise, job.base_seed, job.limits.max_samples)
    model = build_model(job.model, ds)
    b = bind(model, ds)
    if b.X is None or len(b.truth_states) < model.nx:
        raise JobError("dataset: the observability job needs ground truth for every state "
                       f"(dataset {ds.name!r} has {list(b.truth_states)})")
    windows = opts.windows or list(range(1, opts.L_max + 1))
    res = window_observability(model, b.X, b.U, windows, stride=opts.stride, rtol=opts.rtol,
                               t=ds.t)
    seg_L = opts.segments_window or max(windows)
    if seg_L not in res.windows:
        raise JobError(f"options.segments_window: {seg_L} is not one of the windows")
    segments = res.deficient_segments(seg_L)
    records = []
    for row in res.summary():
        records.append({
            "run_id": f"{job.job}-L{row['L']}", "status": "ok", "estimator": "observability",
            "label": f"L = {row['L']}", "noise": noise, "seed": job.base_seed,
            "metrics": {"rank_min": row["rank_min"], "rank_median": row["rank_median"],
                        "rank_max": row["rank_max"],
                        "full_rank_fraction": row["full_rank_fraction"]},
        })
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figs = [plot_observability(res, b.U, str(out / "observability.png"),
                                   opts.show_windows, input_name=model.input_names()[0])]
        # written under the current metric names: without a version readers take it for v1
        doc = {"schema_version": SCHEMA_VERSION, "job": job.job, "title": job.title,
               "kind": job.kind, "reproduces": job.reproduces,
               "spec": job.model_dump(mode="json"), "dataset": ds.name,
               "observability": res.to_dict(),
               "deficient_segments": {"L": seg_L, "samples_dt": ds.dt,
                                      "segments": [list(s) for s in segments]},
               "runs": records}
        atomic_write_text(out / "results.json", json.dumps(_clean(doc), indent=1,
                                                       allow_nan=False))
        (out / "report.md").write_text(_report(job, res, segments, seg_L, ds, figs, b.U[:, 0]))
    return records


def _report(job: JobSpec, res: Any, segments: list[tuple[int, int, int]], seg_L: int,
            ds: Any, figs: list[str], u0: Any) -> str:
    """``u0``: the model's first input (the column the segment table ranges)."""
    nx = res.nx
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"Model `{res.model}` ({nx} states: {', '.join(res.state_names)}), dataset "
             f"`{ds.name}` ({ds.T} samples, Ts = {ds.dt:g} s). Window of L samples: "
             f"J = ∂[h; h∘f; …; h∘f^(L−1)]/∂x at the true state, columns scaled by the "
             f"states' nominal values, rows by the outputs'; numerical rank = number of "
             f"singular values above {res.rtol:g}·σ_max. L = N + 1 in the SPEC's F_N notation.",
             "", "| L | N | rank min | rank median | rank max | full-rank fraction | "
             "median σ_min/σ_max |", "|---|---|---|---|---|---|---|"]
    for r in res.summary():
        sv = r["median_singular_values"]
        rel = sv[-1] / sv[0] if sv[0] > 0 else 0.0
        lines.append(f"| {r['L']} | {r['N']} | {r['rank_min']} | {r['rank_median']:g} | "
                     f"{r['rank_max']} | {r['full_rank_fraction']:.3f} | {rel:.2e} |")
    lines += ["", f"Stretches where windows of L = {seg_L} samples are below full rank "
              f"({len(segments)} stretches; window start times):", ""]
    if segments:
        lines += ["| from [s] | to [s] | windows | lowest rank | input over those windows |",
                  "|---|---|---|---|---|"]
        for k0, k1, rmin in segments[:40]:
            u = u0[k0:k1 + seg_L]
            lines.append(f"| {ds.t[k0]:g} | {ds.t[k1]:g} | {k1 - k0 + 1} | {rmin} | "
                         f"{u.min():.3g} … {u.max():.3g} |")
        if len(segments) > 40:
            lines.append(f"| … | | {len(segments) - 40} more | | |")
    else:
        lines.append("none.")
    if job.reproduces:
        lines += ["", f"Reproduces: {', '.join(job.reproduces)}."]
    lines += ["", *[f"![observability]({Path(f).name})" for f in figs], ""]
    return "\n".join(lines)
