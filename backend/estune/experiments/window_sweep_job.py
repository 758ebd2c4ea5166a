"""Job kind ``window_sweep``: accuracy and compute time of the MHE against its window N (and
a scale of the arrival weight), over Monte Carlo realisations — the curve a user tunes N on.

Job options::

    options:
      windows: [2, 5, 10, 20, 40]
      arrival_scales: [1.0]       # multiply rho / P by each factor
      mhe: {rho: [...], Q: [...], solver: gn}   # the base config (N is swept)

Realisations are the job's seeds at each noise level (one dataset per seed); the variables
and the ARMSE horizon come from ``metrics``. ``armse`` is sqrt(mean e²) over the realisations
and the last ``armse_last`` + 1 samples; ``armse_thesis`` is eq. 4-47 (the RMSE(t) curve over
the realisations, averaged over those samples). Writes ``results.json``
(one record per N × scale × noise, like any job), ``report.md`` and ``window_sweep.png``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .kinds import Progress, WholeJobKind, validate_options
from .results import SCHEMA_VERSION
from .spec import JobSpec, format_validation_error


class WindowSweepOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    windows: list[int] = Field(default_factory=lambda: [2, 5, 10, 20])
    arrival_scales: list[float] = Field(default_factory=lambda: [1.0])
    #: an MHE config (``N`` set per window)
    mhe: dict[str, Any] = Field(default_factory=dict)

    @field_validator("arrival_scales")
    @classmethod
    def _positive(cls, v: list[float]) -> list[float]:
        if any(s <= 0 for s in v):
            raise ValueError("factors must be positive")
        return v

    @model_validator(mode="after")
    def _mhe_configs(self) -> WindowSweepOptions:
        for N in self.windows:
            try:
                self.config(N)
            except ValidationError as exc:
                raise ValueError(f"mhe: with N = {N}: {format_validation_error(exc)}") \
                    from None
        return self

    def config(self, N: int, scale: float = 1.0) -> Any:
        """The MHE config of window ``N`` with the arrival weight scaled by ``scale``."""
        from estune.estimators import mhe

        return mhe.Config.model_validate({**_scaled(self.mhe, scale), "N": N})


class WindowSweepKind(WholeJobKind):
    name = "window_sweep"
    Options = WindowSweepOptions

    def run(self, job: JobSpec, out_dir: Path | None, progress: Progress | None = None,
            executor: Any = None) -> list[Any]:
        return run_window_sweep_job(job, out_dir, progress, executor)


def _scaled(cfg: dict[str, Any], factor: float) -> dict[str, Any]:
    out = dict(cfg)
    for key in ("rho", "P"):
        if out.get(key) is not None:
            out[key] = (np.asarray(out[key], dtype=float) * factor).tolist()
    if out.get("rho") is None and out.get("P") is None:
        out["rho"] = factor
    return out


def run_window_sweep_job(job: JobSpec, out_dir: Path | None, progress: Any = None,
                         executor: Any = None) -> list[dict[str, Any]]:
    from estune.analysis import metrics as M  # noqa: N812
    from estune.analysis.scoring import estimate_series
    from estune.data.binding import bind, truth_series
    from estune.estimators import mhe

    from .runner import _clean, atomic_write_text, build_dataset, build_model, draw_x0

    opts = validate_options(WindowSweepOptions, job)
    variables = job.metrics.variables
    records: list[dict[str, Any]] = []
    total = len(job.noise) * len(opts.windows) * len(opts.arrival_scales)
    done = 0
    for noise in job.noise:
        data = [build_dataset(job.dataset, noise, s, job.limits.max_samples)
                for s in job.seed_list]
        model = build_model(job.model, data[0])
        bound = [bind(model, d) for d in data]
        truth = [np.column_stack([truth_series(model, d, v, b) for v in variables])
                 for d, b in zip(data, bound, strict=True)]
        x0s = [draw_x0(job.x0, model, d, s) for d, s in zip(data, job.seed_list, strict=True)]
        for scale in opts.arrival_scales:
            for N in opts.windows:
                cfg = opts.config(N, scale)
                traces = mhe.run_batch(model, data, cfg, x0s)
                E = np.stack([np.column_stack([estimate_series(model, d, tr, v, b)
                                               for v in variables]) - t
                              for d, tr, b, t in zip(data, traces, bound, truth,
                                                     strict=True)])
                S = job.metrics.armse_last
                armse = {v: M.armse(E[:, :, j], S) for j, v in enumerate(variables)}
                thesis = {v: M.armse_thesis(M.rmse_t(E[:, :, j]), S)
                          for j, v in enumerate(variables)}
                tps = float(np.mean([tr.time_per_sample_s for tr in traces]))
                failed = int(sum(tr.failed_samples for tr in traces))
                records.append({
                    "run_id": f"{job.job}-N{N}-a{scale:g}-n{noise:g}", "status": "ok",
                    "estimator": "mhe", "label": f"N = {N}" + (
                        f", arrival × {scale:g}" if len(opts.arrival_scales) > 1 else ""),
                    "noise": noise, "seed": job.base_seed, "N": N, "arrival_scale": scale,
                    "realisations": len(data),
                    "schema_version": SCHEMA_VERSION,
                    "metrics": {"armse": armse, "armse_thesis": thesis,
                                "time_per_sample_s": tps,
                                "setup_s": float(traces[0].setup_s),
                                "failed_samples": failed}})
                done += 1
                if progress is not None:
                    progress(done, total, type("R", (), {"status": "ok"})())
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        fig = _figure(records, variables, out / "window_sweep.png")
        doc = {"schema_version": SCHEMA_VERSION, "job": job.job, "title": job.title,
               "kind": job.kind,
               "reproduces": job.reproduces, "spec": job.model_dump(mode="json"),
               "runs": records}
        atomic_write_text(out / "results.json", json.dumps(_clean(doc), indent=1,
                                                       allow_nan=False))
        (out / "report.md").write_text(_report(job, records, variables, fig))
    return records


def _figure(records: list[dict[str, Any]], variables: list[str], path: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(variables) + 1, figsize=(4 * (len(variables) + 1), 3.4),
                             constrained_layout=True)
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["noise"], r["arrival_scale"]), []).append(r)
    for (noise, scale), rs in groups.items():
        Ns = [r["N"] for r in rs]
        lab = f"noise {noise:g}" + (f", ×{scale:g}" if scale != 1.0 else "")
        for j, v in enumerate(variables):
            axes[j].semilogy(Ns, [max(r["metrics"]["armse"][v], 1e-300) for r in rs],
                             marker="o", label=lab)
        axes[-1].semilogy(Ns, [r["metrics"]["time_per_sample_s"] for r in rs], marker="o",
                          label=lab)
    for j, v in enumerate(variables):
        axes[j].set_title(f"ARMSE {v}")
        axes[j].set_xlabel("N")
    axes[-1].set_title("time per sample [s]")
    axes[-1].set_xlabel("N")
    axes[-1].legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _report(job: JobSpec, records: list[dict[str, Any]], variables: list[str],
            fig: str) -> str:
    lines = [f"# {job.title or job.job}", "", job.description.strip(), "",
             f"ARMSE = sqrt(mean e²) over the realisations and the last "
             f"{job.metrics.armse_last + 1} samples; thesis ARMSE = eq. 4-47 (mean of RMSE(t) "
             "over those samples).", "",
             "| noise | arrival × | N | " + " | ".join(f"ARMSE {v}" for v in variables)
             + " | " + " | ".join(f"thesis ARMSE {v}" for v in variables)
             + " | time/sample [s] | failed samples |",
             "|---|---|---|" + "---|" * (2 * len(variables)) + "---|---|"]
    for r in records:
        a, th = r["metrics"]["armse"], r["metrics"]["armse_thesis"]
        lines.append(f"| {r['noise']:g} | {r['arrival_scale']:g} | {r['N']} | "
                     + " | ".join(f"{a[v]:.3e}" for v in variables) + " | "
                     + " | ".join(f"{th[v]:.3e}" for v in variables)
                     + f" | {r['metrics']['time_per_sample_s']:.3e} | "
                     f"{r['metrics']['failed_samples']} |")
    lines += ["", "Timing: time/sample is the wall-clock time (`time.perf_counter`, setup "
              "excluded) of one `mhe.run_batch` call over the realisations (a serial map of the "
              "compiled step) divided by realisations × samples, on the shared 2-core machine "
              "while other jobs ran.", "", f"![window sweep]({fig})", ""]
    return "\n".join(lines)
