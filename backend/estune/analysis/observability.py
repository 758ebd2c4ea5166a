"""Observability over a window (SPEC §2, thesis eq. 4-42/4-43, after Hanba 2009).

For a window of L samples starting at sample k, the observation map is
``F(x) = [h(x, u_k); h(f(x, u_k), u_{k+1}); …; h(f^{L−1}(x), u_{k+L−1})]`` and ``J = ∂F/∂x``
(automatic differentiation). The state is locally observable from that window when J has full
column rank. The SPEC writes the map as F_N with N+1 rows (N = L − 1); the thesis counts the
window in samples ("a window of 1 sample, used on EKF estimation" has rank 1 on the battery),
so results here are indexed by L and carry N = L − 1 beside it.

Rank is numerical: J is scaled first (columns by the states' nominal values, rows by the
outputs' nominal values) so that the singular values compare like with like, then
``rank = #{σ_i > rtol · σ_max}``. The tolerance is reported with every result.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..models.base import Model


def window_map(model: Model, L: int) -> ca.Function:
    """``(x, U (nu×L)) -> (F (nz·L), J (nz·L × nx))`` for a window of L samples."""
    if L < 1:
        raise ValueError(f"L: window length must be >= 1, got {L}")
    x, _ = model.symbols
    U = ca.SX.sym("U", model.nu, L)
    rows = []
    xi = x
    for i in range(L):
        rows.append(model.H(xi, U[:, i]))
        if i + 1 < L:
            xi = model.F(xi, U[:, i])
    Fm = ca.vertcat(*rows)
    return ca.Function("window_map", [x, U], [Fm, ca.jacobian(Fm, x)], ["x", "U"], ["F", "J"])


def _output_scale(model: Model) -> np.ndarray:
    s = np.abs(np.array([v.nominal for v in model.outputs], dtype=float))
    return np.where(s > 0, s, 1.0)


def _state_scale(model: Model) -> np.ndarray:
    s = np.abs(model.x_nominal)
    return np.where(s > 0, s, 1.0)


@dataclass
class ObservabilityResult:
    """Singular values and ranks of the window Jacobian along a trajectory."""

    model: str
    state_names: list[str]
    windows: list[int]  # L, samples per window
    k: np.ndarray  # window start samples evaluated
    t: np.ndarray | None  # their times, when known
    singular_values: np.ndarray  # (len(k), len(windows), nx), descending, 0-padded
    rank: np.ndarray  # (len(k), len(windows))
    rtol: float
    scaled: bool
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def nx(self) -> int:
        return len(self.state_names)

    def full_rank_fraction(self) -> dict[int, float]:
        return {L: float(np.mean(self.rank[:, j] == self.nx)) for j, L in enumerate(self.windows)}

    def deficient_segments(self, L: int, min_len: int = 1) -> list[tuple[int, int, int]]:
        """Runs of consecutive evaluated windows of length L below full rank:
        ``(first k, last k, lowest rank)``."""
        j = self.windows.index(L)
        bad = self.rank[:, j] < self.nx
        out: list[tuple[int, int, int]] = []
        i = 0
        n = len(bad)
        while i < n:
            if bad[i]:
                s = i
                while i + 1 < n and bad[i + 1]:
                    i += 1
                if i - s + 1 >= min_len:
                    out.append((int(self.k[s]), int(self.k[i]), int(self.rank[s:i + 1, j].min())))
            i += 1
        return out

    def summary(self) -> list[dict[str, Any]]:
        """One row per window length: rank statistics and the median singular values."""
        rows = []
        for j, L in enumerate(self.windows):
            r = self.rank[:, j]
            sv = self.singular_values[:, j, :]
            counts = {int(v): int(np.count_nonzero(r == v)) for v in np.unique(r)}
            rows.append({
                "L": L, "N": L - 1,
                "rank_min": int(r.min()), "rank_median": float(np.median(r)),
                "rank_max": int(r.max()),
                "full_rank_fraction": float(np.mean(r == self.nx)),
                "rank_counts": counts,
                "median_singular_values": np.median(sv, axis=0).tolist(),
                "median_condition": float(np.median(np.divide(
                    sv[:, 0], sv[:, -1], out=np.full(len(sv), np.inf), where=sv[:, -1] > 0))),
            })
        return rows

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "state_names": self.state_names, "windows": self.windows,
                "rtol": self.rtol, "scaled": self.scaled, "samples": int(len(self.k)),
                "summary": self.summary(), **self.extra}


def window_observability(model: Model, X: np.ndarray, U: np.ndarray,
                         windows: list[int] | range | None = None, *, L_max: int = 20,
                         stride: int = 1, rtol: float = 1e-6, scaled: bool = True,
                         t: np.ndarray | None = None) -> ObservabilityResult:
    """Rank and singular values of J for every window length in ``windows`` (default
    1 … ``L_max``) at every ``stride``-th sample of the trajectory ``X`` (T×nx) with inputs
    ``U`` (T×nu). A window starting at k uses u_k … u_{k+L−1}; starts are taken where the
    longest window fits in the record."""
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    if X.ndim != 2 or X.shape[1] != model.nx:
        raise ValueError(f"X: expected (T, {model.nx}), got {X.shape}")
    if U.ndim != 2 or U.shape != (X.shape[0], model.nu):
        raise ValueError(f"U: expected ({X.shape[0]}, {model.nu}), got {U.shape}")
    if stride < 1:
        raise ValueError("stride: must be >= 1")
    if not rtol > 0:
        raise ValueError("rtol: must be positive")
    wins = sorted({int(L) for L in (windows if windows is not None else range(1, L_max + 1))})
    if not wins or wins[0] < 1:
        raise ValueError("windows: lengths must be >= 1")
    Lm = wins[-1]
    T = X.shape[0]
    if Lm > T:
        raise ValueError(f"windows: the longest window ({Lm}) is longer than the record ({T})")
    k = np.arange(0, T - Lm + 1, stride)
    fn = window_map(model, Lm).map(len(k))
    # CasADi map: each call's U is nu×Lm, the calls side by side
    Ucalls = np.concatenate([U[kk:kk + Lm].T for kk in k], axis=1)
    _, Jall = fn(X[k].T, Ucalls)
    Jall = np.asarray(Jall).reshape(model.nz * Lm, len(k), model.nx)  # calls side by side
    J = Jall.transpose(1, 0, 2)  # (K, nz·Lm, nx)
    if scaled:
        J = J * _state_scale(model)[None, None, :]
        J = J / np.tile(_output_scale(model), Lm)[None, :, None]
    nx = model.nx
    sv = np.zeros((len(k), len(wins), nx))
    rank = np.zeros((len(k), len(wins)), dtype=np.int64)
    for j, L in enumerate(wins):
        s = np.linalg.svd(J[:, : model.nz * L, :], compute_uv=False)  # (K, min(rows, nx))
        sv[:, j, : s.shape[1]] = s
        smax = s[:, :1]
        rank[:, j] = np.count_nonzero(s > rtol * np.maximum(smax, np.finfo(float).tiny), axis=1)
        rank[smax[:, 0] == 0, j] = 0
    return ObservabilityResult(model=model.name, state_names=model.state_names(), windows=wins,
                               k=k, t=None if t is None else np.asarray(t)[k],
                               singular_values=sv, rank=rank, rtol=rtol, scaled=scaled)


def plot_observability(res: ObservabilityResult, U: np.ndarray | None, path: str,
                       show_windows: list[int] | None = None,
                       input_name: str = "input") -> str:
    """Figure: rank along the record for a few window lengths (with the input beneath, where
    rank-deficient stretches are shaded) and the median singular values against L."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    show = show_windows or [L for L in (1, 2, 5, 10, 20) if L in res.windows] or res.windows[-1:]
    x = res.t if res.t is not None else res.k
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), constrained_layout=True)
    ax = axes[0]
    for L in show:
        ax.step(x, res.rank[:, res.windows.index(L)], where="post", label=f"L = {L}")
    ax.set_ylabel("rank of J")
    ax.set_ylim(-0.2, res.nx + 0.5)
    ax.legend(loc="lower right", ncol=len(show))
    ax.set_title(f"{res.model}: window observability (rtol {res.rtol:g}, "
                 f"{'scaled' if res.scaled else 'unscaled'})")
    ax = axes[1]
    if U is not None:
        ax.plot(x, np.asarray(U)[res.k, 0], lw=0.7, color="k")
        Lb = show[-1]
        for k0, k1, _ in res.deficient_segments(Lb):
            a = x[np.searchsorted(res.k, k0)]
            b = x[np.searchsorted(res.k, k1)]
            ax.axvspan(a, b if b > a else a + (x[1] - x[0] if len(x) > 1 else 1), color="r",
                       alpha=0.25, lw=0)
        ax.set_ylabel(input_name)
        ax.set_title(f"input; shaded: windows of L = {Lb} below full rank")
    ax.set_xlabel("time [s]" if res.t is not None else "sample")
    ax = axes[2]
    med = np.array([r["median_singular_values"] for r in res.summary()])
    for i in range(res.nx):
        vals = np.where(med[:, i] > 0, med[:, i], np.nan)  # structurally zero: not drawn
        ax.semilogy(res.windows, vals, marker=".", label=f"σ{i + 1}")
    ax.set_xlabel("window length L [samples] (N = L − 1)")
    ax.set_ylabel("median singular value")
    ax.legend(ncol=res.nx, fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
