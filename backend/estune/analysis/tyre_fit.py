"""Tyre test analysis: operating-point clustering, Magic Formula and lateral fits, and a
lookup-table tyre built from the measurements.

* ``setpoints``/``cluster_operating_points``: the test's discrete set-points of load, pressure,
  camber (and slip angle in drive/brake tests), found as the modes of each channel and refined
  by one-dimensional k-means (the thesis used k-means; with discrete set-points this is exact
  grouping). Samples in transitions between set-points get label −1.
* ``fit_longitudinal``: μx(λ) = A sin(B atan(C λ* − D (C λ* − atan(C λ*)))) + S_V,
  λ* = λ + S_H (SPEC §1.1), by bounded least squares from several starts, and by the thesis's
  particle-swarm optimisation for comparison.
* ``fit_lateral``: the thesis's small-angle law F_y = −(Cα* (α + S_Hy) + S_Vy) F_z. A straight
  line only identifies Cα* and the sum Cα* S_Hy + S_Vy, so S_Hy and S_Vy are taken from a
  lateral Magic Formula fitted over the whole sweep (Cα* = its slope at α* = 0); the
  straight-line fit over small angles is reported beside it.
* ``fit_trail``: a_y in M_z = a_y F_y over small slip angles.
* ``lookup_table``: pure-slip tables F_x(λ, F_z) and F_y, M_z(α, F_z) from binned medians of
  the data, assembled into ``models.tyres.LookupTableTyre`` (combined slip is not in the table).

Signs: TTC data is in SAE signs with F_z < 0; here F_z is the positive load and μ = F/|F_z|.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from estune.data.loaders.tyre_test import TyreTest

#: tolerances that separate set-points of each channel (channel units)
DEFAULT_TOL = {"FZ": 350.0, "P": 7.0, "IA": 0.6, "SA": 1.0}

MF_NAMES = ("A", "B", "C", "D", "S_H", "S_V")
MF_LOWER = np.array([0.0, 0.3, 0.0, -5.0, -0.05, -1.5])
MF_UPPER = np.array([6.0, 3.0, 60.0, 1.0, 0.05, 1.5])


# ---- clustering -----------------------------------------------------------------------------
def kmeans_1d(x: np.ndarray, centres: np.ndarray, iters: int = 50) -> np.ndarray:
    """Lloyd's k-means in one dimension from the given initial centres."""
    c = np.sort(np.asarray(centres, dtype=float))
    for _ in range(iters):
        lab = np.argmin(np.abs(x[:, None] - c[None, :]), axis=1)
        new = np.array([x[lab == j].mean() if np.any(lab == j) else c[j] for j in range(len(c))])
        if np.allclose(new, c):
            break
        c = new
    return c


def setpoints(x: np.ndarray, tol: float, min_share: float = 0.05) -> np.ndarray:
    """Set-points of a channel: histogram peaks that are the maximum within ±``tol`` and hold
    at least ``min_share`` of the samples there, refined by k-means on the samples within
    ``tol`` of a peak."""
    x = np.asarray(x, dtype=float)
    width = tol / 4
    edges = np.arange(x.min() - tol, x.max() + tol + width, width)
    h, e = np.histogram(x, bins=edges)
    mid = 0.5 * (e[1:] + e[:-1])
    w = 4  # bins per tol
    pad = np.pad(h, w)
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * w + 1)
    peak = (h == windows.max(axis=1)) & (windows.sum(axis=1) >= min_share * len(x)) & (h > 0)
    modes: list[float] = []
    for j in np.flatnonzero(peak):  # plateaus give neighbouring equal peaks: keep the first
        if not modes or mid[j] - modes[-1] > tol:
            modes.append(float(mid[j]))
    if not modes:
        return np.array([float(np.median(x))])
    near = np.min(np.abs(x[:, None] - np.array(modes)), axis=1) <= tol
    return np.sort(kmeans_1d(x[near], np.array(modes)))


def assign(x: np.ndarray, centres: np.ndarray, tol: float) -> np.ndarray:
    """Index of the nearest set-point, or −1 when farther than ``tol`` (a transition)."""
    d = np.abs(np.asarray(x)[:, None] - centres[None, :])
    lab = np.argmin(d, axis=1)
    lab[np.min(d, axis=1) > tol] = -1
    return lab


def cluster_operating_points(tt: TyreTest, channels: tuple[str, ...] | None = None,
                             tol: dict[str, float] | None = None) -> dict[str, Any]:
    """Set-points per channel, per-sample labels and the sample count of each combination."""
    tol = {**DEFAULT_TOL, **(tol or {})}
    if channels is None:
        channels = ("FZ", "P", "IA") + (("SA",) if "SL" not in tt.blanked else ())
    centres = {c: setpoints(tt[c], tol[c]) for c in channels}
    labels = {c: assign(tt[c], centres[c], tol[c]) for c in channels}
    keys = np.column_stack([labels[c] for c in channels])
    valid = np.all(keys >= 0, axis=1)
    combos, counts = np.unique(keys[valid], axis=0, return_counts=True)
    table = [{**{c: float(centres[c][k]) for c, k in zip(channels, row, strict=True)},
              "samples": int(n)} for row, n in zip(combos, counts, strict=True)]
    return {"channels": list(channels), "centres": {c: v.tolist() for c, v in centres.items()},
            "labels": labels, "valid": valid, "table": table}


def select(tt: TyreTest, clusters: dict[str, Any], **targets: float) -> np.ndarray:
    """Mask of the samples at the set-points nearest to ``targets`` (e.g. FZ=-2750, P=83)."""
    mask = clusters["valid"].copy()
    for c, v in targets.items():
        cen = np.asarray(clusters["centres"][c])
        mask &= clusters["labels"][c] == int(np.argmin(np.abs(cen - v)))
    return mask


# ---- Magic Formula --------------------------------------------------------------------------
def magic_formula(lam: np.ndarray, p: np.ndarray) -> np.ndarray:
    """μ(λ) for parameter vectors ``p`` (6,) or (n, 6) → (len(lam),) or (n, len(lam))."""
    p = np.asarray(p, dtype=float)
    A, B, C, D, SH, SV = (p[..., k, None] if p.ndim > 1 else p[k] for k in range(6))
    cl = C * (lam + SH)
    return A * np.sin(B * np.arctan(cl - D * (cl - np.arctan(cl)))) + SV


def r_squared(y: np.ndarray, yhat: np.ndarray) -> float:
    return float(1.0 - np.sum((y - yhat) ** 2) / np.sum((y - np.mean(y)) ** 2))


def _summary(name: str, p: np.ndarray, lam: np.ndarray, mu: np.ndarray,
             f: Callable[[np.ndarray, np.ndarray], np.ndarray] = magic_formula,
             names: tuple[str, ...] = MF_NAMES) -> dict[str, Any]:
    yhat = f(lam, p)
    return {"method": name, "params": dict(zip(names, map(float, p), strict=True)),
            "r2": r_squared(mu, yhat), "rmse": float(np.sqrt(np.mean((mu - yhat) ** 2))),
            "samples": int(len(lam))}


def fit_mf_lsq(lam: np.ndarray, mu: np.ndarray, starts: list[np.ndarray] | None = None,
               lower: np.ndarray = MF_LOWER, upper: np.ndarray = MF_UPPER,
               f: Callable[[np.ndarray, np.ndarray], np.ndarray] = magic_formula) -> np.ndarray:
    """Bounded least squares (trust region reflective) from several starts; best SSE wins."""
    from scipy.optimize import least_squares

    peak = float(np.max(np.abs(mu)))
    starts = starts or [np.array([peak, 1.6, 10.0, 0.0, 0.0, 0.0]),
                        np.array([2.1815, 1.7245, 11.6041, 0.4738, 0.0034, -0.2145]),
                        np.array([peak, 1.3, 20.0, -1.0, 0.0, 0.0])]
    best, best_cost = None, np.inf
    for x0 in starts:
        x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
        r = least_squares(lambda p: f(lam, p) - mu, x0, bounds=(lower, upper), method="trf")
        if r.cost < best_cost:
            best, best_cost = r.x, r.cost
    assert best is not None
    return best


def fit_mf_pso(lam: np.ndarray, mu: np.ndarray, lower: np.ndarray = MF_LOWER,
               upper: np.ndarray = MF_UPPER, particles: int = 40, iters: int = 300,
               seed: int = 0,
               f: Callable[[np.ndarray, np.ndarray], np.ndarray] = magic_formula) -> np.ndarray:
    """Global-best particle swarm (inertia 0.72, c1 = c2 = 1.49) on the sum of squares."""
    rng = np.random.default_rng(seed)
    n = len(lower)
    x = lower + rng.random((particles, n)) * (upper - lower)
    v = np.zeros_like(x)

    def cost(P: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            c = np.sum((f(lam, P) - mu[None, :]) ** 2, axis=1)
        return np.where(np.isfinite(c), c, np.inf)

    pc = cost(x)
    pbest, pcost = x.copy(), pc.copy()
    g = pbest[np.argmin(pcost)].copy()
    for _ in range(iters):
        r1, r2 = rng.random((2, particles, n))
        v = 0.72 * v + 1.49 * r1 * (pbest - x) + 1.49 * r2 * (g - x)
        x = np.clip(x + v, lower, upper)
        c = cost(x)
        better = c < pcost
        pbest[better], pcost[better] = x[better], c[better]
        g = pbest[np.argmin(pcost)].copy()
    return g


def fit_longitudinal(lam: np.ndarray, mu: np.ndarray, pso: bool = True) -> dict[str, Any]:
    """Magic Formula μx(λ) by least squares (and PSO); slip at peak force from the fit."""
    p = fit_mf_lsq(lam, mu)
    out = {"lsq": _summary("least squares", p, lam, mu)}
    out["lsq"].update(_peak(p, lam))
    if pso:
        q = fit_mf_pso(lam, mu)
        out["pso"] = _summary("particle swarm", q, lam, mu)
        out["pso"].update(_peak(q, lam))
    return out


def _peak(p: np.ndarray, lam: np.ndarray) -> dict[str, Any]:
    """Slip at the peak of the fitted traction curve, searched within the measured range
    (a peak at the edge means the test did not reach it)."""
    hi = float(np.max(lam))
    grid = np.linspace(0.0, hi, 2001)
    k = int(np.argmax(magic_formula(grid, p)))
    return {"lambda_max": float(grid[k]), "mu_max": float(magic_formula(grid[k:k + 1], p)[0]),
            "peak_inside_data": bool(k < len(grid) - 1)}


def fit_lateral(alpha: np.ndarray, mu_y: np.ndarray, small_deg: float = 2.0) -> dict[str, Any]:
    """Thesis lateral law from a lateral Magic Formula, plus the small-angle straight line.

    ``alpha`` in rad, ``mu_y = F_y / F_z`` with F_z > 0. Model: μy = −(MF(α + S_Hy) + S_Vy)
    with MF's own vertical shift fixed at 0, so Cα* = A·B·C and the shifts are the thesis's."""
    def mf_y(a: np.ndarray, p: np.ndarray) -> np.ndarray:
        q = np.concatenate([p[..., :5], np.zeros(p.shape[:-1] + (1,))], axis=-1)
        sv = p[..., 5, None] if p.ndim > 1 else p[5]
        return -(magic_formula(a, q) + sv)

    lower = np.array([0.0, 0.3, 0.0, -5.0, -0.05, -0.5])
    upper = np.array([6.0, 3.0, 60.0, 1.0, 0.05, 0.5])
    peak = float(np.max(np.abs(mu_y)))
    starts = [np.array([peak, 1.5, 10.0, 0.0, 0.0, 0.0]), np.array([peak, 1.3, 20.0, -1.0, 0, 0])]
    p = fit_mf_lsq(alpha, mu_y, starts=starts, lower=lower, upper=upper, f=mf_y)
    names = ("A_y", "B_y", "C_y", "D_y", "S_Hy", "S_Vy")
    out = _summary("lateral Magic Formula, least squares", p, alpha, mu_y, f=mf_y, names=names)
    out["C_alpha"] = float(p[0] * p[1] * p[2])
    small = np.abs(alpha) <= np.deg2rad(small_deg)
    slope, icpt = np.polyfit(alpha[small], mu_y[small], 1)
    lin = slope * alpha[small] + icpt
    out["linear"] = {"range_deg": small_deg, "C_alpha": float(-slope),
                     "offset": float(-icpt), "r2": r_squared(mu_y[small], lin),
                     "samples": int(small.sum()),
                     "note": "offset = C_alpha*S_Hy + S_Vy (the line cannot separate them)"}
    return out


def fit_trail(alpha: np.ndarray, fy: np.ndarray, mz: np.ndarray,
              small_deg: float = 2.0) -> dict[str, Any]:
    """a_y in M_z = a_y F_y, least squares through the origin over |α| ≤ ``small_deg``."""
    s = np.abs(alpha) <= np.deg2rad(small_deg)
    a = float(np.sum(fy[s] * mz[s]) / np.sum(fy[s] ** 2))
    return {"a_y": a, "r2": r_squared(mz[s], a * fy[s]), "range_deg": small_deg,
            "samples": int(s.sum())}


# ---- lookup table ---------------------------------------------------------------------------
def binned_median(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Median of ``y`` in bins centred on ``grid``; empty bins interpolated, ends held."""
    h = np.diff(grid).mean() / 2
    out = np.full(len(grid), np.nan)
    for j, g in enumerate(grid):
        s = np.abs(x - g) <= h
        if s.sum() >= 3:
            out[j] = np.median(y[s])
    ok = np.isfinite(out)
    if not ok.any():
        raise ValueError("no data in the table range")
    return np.interp(grid, grid[ok], out[ok])


def lookup_table(drivebrake: TyreTest, cornering: TyreTest, P: float = 83.0, IA: float = 0.0,
                 lam_grid: np.ndarray | None = None,
                 alpha_grid_deg: np.ndarray | None = None) -> dict[str, Any]:
    """Pure-slip tables on (λ, α, F_z) at pressure ``P`` [kPa] and camber ``IA`` [deg].

    F_x(λ, ·, F_z) comes from the drive/brake test at SA ≈ 0; F_y and M_z(·, α, F_z) from the
    cornering test. Loads are the cornering test's set-points; F_x is interpolated in load.
    Returns the grids, the arrays (shape (nλ, nα, nFz), SAE force signs, F_z > 0) and the
    ``LookupTableTyre``."""
    lam = np.linspace(-0.15, 0.15, 31) if lam_grid is None else np.asarray(lam_grid)
    a_deg = np.arange(-8.0, 8.01, 0.5) if alpha_grid_deg is None else np.asarray(alpha_grid_deg)
    cc = cluster_operating_points(cornering)
    dc = cluster_operating_points(drivebrake)
    loads = np.array(sorted(cc["centres"]["FZ"]))  # negative (SAE)
    fz = -loads[::-1]
    mu_y = np.empty((len(a_deg), len(fz)))
    mu_z = np.empty((len(a_deg), len(fz)))
    for k, L in enumerate(loads[::-1]):
        s = select(cornering, cc, FZ=L, P=P, IA=IA)
        n = np.abs(cornering["FZ"][s])
        mu_y[:, k] = binned_median(cornering["SA"][s], cornering["FY"][s] / n, a_deg)
        mu_z[:, k] = binned_median(cornering["SA"][s], cornering["MZ"][s] / n, a_deg)
    db_loads = np.array(sorted(dc["centres"]["FZ"]))[::-1]
    mu_x_db = np.empty((len(lam), len(db_loads)))
    for k, L in enumerate(db_loads):
        s = select(drivebrake, dc, FZ=L, P=P, IA=IA, SA=0.0)
        mu_x_db[:, k] = binned_median(drivebrake["SL"][s],
                                      drivebrake["FX"][s] / np.abs(drivebrake["FZ"][s]), lam)
    mu_x = np.array([np.interp(fz, -db_loads, row) for row in mu_x_db])  # (nλ, nFz)
    Fx = np.repeat((mu_x * fz[None, :])[:, None, :], len(a_deg), axis=1)
    Fy = np.repeat((mu_y * fz[None, :])[None, :, :], len(lam), axis=0)
    Mz = np.repeat((mu_z * fz[None, :])[None, :, :], len(lam), axis=0)
    from estune.models.tyres import LookupTableTyre

    tyre = LookupTableTyre(lam, np.deg2rad(a_deg), fz, Fx, Fy, Mz)
    return {"lam": lam, "alpha": np.deg2rad(a_deg), "Fz": fz, "Fx": Fx, "Fy": Fy, "Mz": Mz,
            "tyre": tyre, "P_kPa": P, "IA_deg": IA}


def fit_all_clusters(cornering: TyreTest, drivebrake: TyreTest,
                     IA: float = 0.0) -> list[dict[str, Any]]:
    """Least-squares μx (drive/brake, SA = 0) and lateral fits for every load × pressure
    cluster at camber ``IA``: how the parameters move with the operating point."""
    dc = cluster_operating_points(drivebrake)
    cc = cluster_operating_points(cornering)
    rows = []
    for P in dc["centres"]["P"]:
        for fz in dc["centres"]["FZ"]:
            s = select(drivebrake, dc, FZ=fz, P=P, IA=IA, SA=0.0)
            if s.sum() < 50:
                continue
            lam = drivebrake["SL"][s]
            lon = fit_longitudinal(lam, drivebrake["FX"][s] / np.abs(drivebrake["FZ"][s]),
                                   pso=False)["lsq"]
            rows.append({"test": "drivebrake", "P_kPa": float(P), "FZ_N": float(fz),
                         "samples": int(s.sum()), "r2": lon["r2"], "mu_max": lon["mu_max"],
                         **lon["params"]})
    for P in cc["centres"]["P"]:
        for fz in cc["centres"]["FZ"]:
            c = select(cornering, cc, FZ=fz, P=P, IA=IA)
            if c.sum() < 50:
                continue
            lat = fit_lateral(np.deg2rad(cornering["SA"][c]),
                              cornering["FY"][c] / np.abs(cornering["FZ"][c]))
            rows.append({"test": "cornering", "P_kPa": float(P), "FZ_N": float(fz),
                         "samples": int(c.sum()), "r2": lat["r2"], "C_alpha": lat["C_alpha"],
                         "S_Hy": lat["params"]["S_Hy"], "S_Vy": lat["params"]["S_Vy"]})
    return rows


# ---- report ---------------------------------------------------------------------------------
THESIS_TABLE_10_1 = {"A": 2.1815, "B": 1.7245, "C": 11.6041, "D": 0.4738, "S_H": 0.0034,
                     "S_V": -0.2145, "C_alpha": 33.7928, "S_Hy": -0.0056, "S_Vy": -0.0756,
                     "a_y": 0.0143, "lambda_max": 0.1481}


def analyse(cornering: TyreTest, drivebrake: TyreTest, P: float = 83.0, IA: float = 0.0,
            load: str = "highest", pso: bool = True) -> dict[str, Any]:
    """The thesis's fits on the cluster (P, IA, highest load; SA = 0 for μx)."""
    dc = cluster_operating_points(drivebrake)
    cc = cluster_operating_points(cornering)
    pick = (min if load == "highest" else max)
    fz_db, fz_c = pick(dc["centres"]["FZ"]), pick(cc["centres"]["FZ"])
    s = select(drivebrake, dc, FZ=fz_db, P=P, IA=IA, SA=0.0)
    lam = drivebrake["SL"][s]
    mu = drivebrake["FX"][s] / np.abs(drivebrake["FZ"][s])
    lon = fit_longitudinal(lam, mu, pso=pso)
    c = select(cornering, cc, FZ=fz_c, P=P, IA=IA)
    alpha = np.deg2rad(cornering["SA"][c])
    fz = np.abs(cornering["FZ"][c])
    lat = fit_lateral(alpha, cornering["FY"][c] / fz)
    trail = fit_trail(alpha, cornering["FY"][c], cornering["MZ"][c])
    return {"cluster": {"P_kPa": P, "IA_deg": IA, "FZ_drivebrake_N": fz_db,
                        "FZ_cornering_N": fz_c, "samples_drivebrake": int(s.sum()),
                        "samples_cornering": int(c.sum())},
            "clusters": {"drivebrake": dc["table"], "cornering": cc["table"],
                         "centres_drivebrake": dc["centres"], "centres_cornering": cc["centres"]},
            "longitudinal": lon, "lateral": lat, "trail": trail, "thesis": THESIS_TABLE_10_1,
            "_data": {"lam": lam, "mu": mu, "alpha": alpha, "mu_y": cornering["FY"][c] / fz}}


def write_report(cornering: TyreTest, drivebrake: TyreTest, out_dir: str | Path,
                 P: float = 83.0) -> dict[str, Any]:
    """Fitted parameters beside Table 10.1 (``params.json``, ``README`` table rows) and the fit
    figure (``fit.png``) for the cluster at pressure ``P``, camber 0, highest load."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = analyse(cornering, drivebrake, P=P)
    d = res.pop("_data")
    fig, axs = plt.subplots(1, 3, figsize=(14, 4))
    lam = np.linspace(d["lam"].min(), d["lam"].max(), 400)
    axs[0].plot(d["lam"], d["mu"], ".", ms=2, alpha=0.4, label="drive/brake data")
    for key, style in (("lsq", "k-"), ("pso", "r--")):
        if key in res["longitudinal"]:
            r = res["longitudinal"][key]
            pv = np.array([r["params"][n] for n in MF_NAMES])
            axs[0].plot(lam, magic_formula(lam, pv), style,
                        label=f"{r['method']} (R² {r['r2']:.4f})")
    thesis = np.array([THESIS_TABLE_10_1[n] for n in MF_NAMES])
    axs[0].plot(lam, magic_formula(lam, thesis), ":", color="grey", label="thesis Table 10.1")
    axs[0].set_xlabel("slip ratio λ [-]")
    axs[0].set_ylabel("μx = Fx/Fz [-]")
    axs[0].legend(fontsize=7)
    lat = res["lateral"]
    a = np.linspace(d["alpha"].min(), d["alpha"].max(), 400)
    ca_, sh, sv = lat["C_alpha"], lat["params"]["S_Hy"], lat["params"]["S_Vy"]
    axs[1].plot(np.rad2deg(d["alpha"]), d["mu_y"], ".", ms=2, alpha=0.4, label="cornering data")
    pl = np.array(list(lat["params"].values()))
    q = np.concatenate([pl[:5], [0.0]])
    axs[1].plot(np.rad2deg(a), -(magic_formula(a, q) + pl[5]), "k-",
                label=f"lateral MF (R² {lat['r2']:.4f})")
    small = np.abs(a) <= np.deg2rad(lat["linear"]["range_deg"])
    axs[1].plot(np.rad2deg(a[small]), -(ca_ * (a[small] + sh) + sv), "r--",
                label=f"Cα*={ca_:.2f}, S_Hy={sh:.4f}, S_Vy={sv:.4f}")
    axs[1].set_xlabel("slip angle α [deg]")
    axs[1].set_ylabel("μy = Fy/Fz [-]")
    axs[1].legend(fontsize=7)
    c = cluster_operating_points(cornering)
    s = select(cornering, c, FZ=res["cluster"]["FZ_cornering_N"], P=P, IA=0.0)
    axs[2].plot(cornering["FY"][s], cornering["MZ"][s], ".", ms=2, alpha=0.4, label="data")
    fy = np.linspace(cornering["FY"][s].min(), cornering["FY"][s].max(), 10)
    axs[2].plot(fy, res["trail"]["a_y"] * fy, "r-",
                label=f"Mz = a_y Fy, a_y = {res['trail']['a_y']:.4f} m (|α| ≤ 2°)")
    axs[2].set_xlabel("Fy [N]")
    axs[2].set_ylabel("Mz [N m]")
    axs[2].legend(fontsize=7)
    for ax in axs:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"TTC Hoosier 16x7.5-10, P = {P:g} kPa, IA = 0, highest load "
                 f"(|Fz| ≈ {-res['cluster']['FZ_drivebrake_N']:.0f} N / "
                 f"{-res['cluster']['FZ_cornering_N']:.0f} N)")
    fig.tight_layout()
    fig.savefig(out / "fit.png", dpi=110)
    plt.close(fig)
    res["all_clusters"] = fit_all_clusters(cornering, drivebrake)
    (out / "params.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv: list[str] | None = None) -> None:
    """``python -m estune.analysis.tyre_fit CORNERING DRIVEBRAKE --out DIR``."""
    import argparse

    from estune.data.loaders.tyre_test import read_tyre_test

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("cornering")
    ap.add_argument("drivebrake")
    ap.add_argument("--out", required=True)
    ap.add_argument("--pressure", type=float, default=83.0)
    a = ap.parse_args(argv)
    res = write_report(read_tyre_test(a.cornering), read_tyre_test(a.drivebrake), a.out,
                       P=a.pressure)
    lon, lat = res["longitudinal"]["lsq"], res["lateral"]
    print(f"mu_x MF (lsq) R2 {lon['r2']:.4f}, PSO R2 {res['longitudinal'].get('pso', {}).get('r2')}"
          f"; lateral MF R2 {lat['r2']:.4f}, C_alpha {lat['C_alpha']:.3f}, "
          f"a_y {res['trail']['a_y']:.4f} m")


if __name__ == "__main__":
    main()
