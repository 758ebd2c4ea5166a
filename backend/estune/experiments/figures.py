"""PNG figures of a job: estimate against truth (first realisation) and RMSE(t) in dB.

matplotlib is imported lazily with the Agg backend, so importing the runner stays cheap and
works without a display."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from estune.analysis.metrics import rmse_t, to_db


def write_figures(job: Any, results: list[Any], out_dir: Path, max_figures: int = 12) -> list[str]:
    """Write figures into ``out_dir``; returns their file names (relative)."""
    ok = [r for r in results if getattr(r, "status", "") == "ok" and r.truth is not None]
    if not ok:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names: list[str] = []
    labels = list(dict.fromkeys(r.run.estimator.label for r in ok))
    noises = list(dict.fromkeys(r.run.noise for r in ok))
    variables = ok[0].variables
    for noise in noises:
        if len(names) >= max_figures:
            break
        here = [r for r in ok if r.run.noise == noise]
        # estimate vs truth, first seed of each label
        first: dict[str, Any] = {}
        for r in here:
            first.setdefault(r.run.estimator.label, r)
        fig, axes = plt.subplots(len(variables), 1, figsize=(8, 2.4 * len(variables)),
                                 sharex=True, squeeze=False)
        for j, var in enumerate(variables):
            ax = axes[j][0]
            ref = next(iter(first.values()))
            ax.plot(ref.t, ref.truth[:, j], "k-", lw=1.6, label="truth")
            for lab in labels:
                if lab in first:
                    ax.plot(first[lab].t, first[lab].estimate[:, j], lw=1.0, label=lab)
            ax.set_ylabel(var)
            _robust_ylim(ax, ref.truth[:, j], [r.estimate[:, j] for r in first.values()])
        axes[0][0].legend(loc="best", fontsize=8)
        axes[-1][0].set_xlabel("t [s]")
        fig.suptitle(f"{job.job}: estimate vs truth, noise {noise:g} (seed {ref.run.seed})")
        fig.tight_layout()
        name = f"estimate_noise{noise:g}.png"
        fig.savefig(out_dir / name, dpi=90)
        plt.close(fig)
        names.append(name)
        # RMSE(t) in dB over the realisations of each label
        fig, axes = plt.subplots(len(variables), 1, figsize=(8, 2.4 * len(variables)),
                                 sharex=True, squeeze=False)
        for j, var in enumerate(variables):
            ax = axes[j][0]
            for lab in labels:
                rs = [r for r in here if r.run.estimator.label == lab]
                if not rs or len({r.truth.shape for r in rs}) != 1:
                    continue
                E = np.stack([r.estimate[:, j] - r.truth[:, j] for r in rs])
                ax.plot(rs[0].t, to_db(np.maximum(rmse_t(E), 1e-300)), lw=1.0,
                        label=f"{lab} (n={len(rs)})")
            ax.set_ylabel(f"RMSE {var} [dB]")
        axes[0][0].legend(loc="best", fontsize=8)
        axes[-1][0].set_xlabel("t [s]")
        fig.suptitle(f"{job.job}: RMSE(t), noise {noise:g}")
        fig.tight_layout()
        name = f"rmse_db_noise{noise:g}.png"
        fig.savefig(out_dir / name, dpi=90)
        plt.close(fig)
        names.append(name)
    return names


def _robust_ylim(ax: Any, truth: np.ndarray, estimates: list[np.ndarray]) -> None:
    """Show the truth and most of each estimate, but keep one diverging estimate from
    flattening the truth to a line (at most 5 truth spans beyond it)."""
    finite = truth[np.isfinite(truth)]
    if finite.size == 0:
        return
    lo, hi = float(finite.min()), float(finite.max())
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 0.1
    for e in estimates:
        e = e[np.isfinite(e)]
        if e.size:
            lo = min(lo, max(float(np.percentile(e, 2)), lo - 5 * span))
            hi = max(hi, min(float(np.percentile(e, 98)), hi + 5 * span))
    pad = 0.08 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
