"""The particle filter (estimators/pf.py) against a plain reference SIR on the quarter car and
the EV: same model, data, settings and seed. The reference is written the obvious way (NumPy,
the model's F and H through CasADi's VM with DM conversions every sample, no compilation) and
draws its random numbers in the same order, so its estimates must agree with ours to round-off:
the column "max rel. diff." checks that, the time columns say what the compiled maps buy."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

TITLE = "Particle filter vs a plain NumPy reference SIR (quarter car, EV; same seeds)"

CASES: list[dict[str, Any]] = [
    {"name": "quarter car", "model": "quarter_car", "sim": "quarter-car-slip",
     "options": {"duration": 10.0, "Ts": 0.01, "substeps": 50, "v_ref": 20.0, "k_p": 80.0},
     "noise": 0.01, "config": {"P0": [0.01, 0.01], "Q": [1e-8, 1e-2], "R": [1e-2]}},
    {"name": "EV friction", "model": "ev_longitudinal", "sim": "ev-friction",
     "options": {"duration": 4.0}, "noise": 0.01,
     "config": {"P0": [0.5] * 6, "Q": [1e-5] * 5 + [1e-6], "R": [1e-4] * 5}},
]


def reference_sir(model: Any, U: np.ndarray, Z: np.ndarray, x0: np.ndarray, cfg: Any,
                  seed: int) -> np.ndarray:
    """Bootstrap SIR, systematic resampling when ESS < threshold·N, roughening of the
    zero-dynamics states: the textbook loop, one VM call of F and H per sample."""
    from estune.estimators.pf import augmented_states

    rng = np.random.default_rng(seed)
    nx, n = model.nx, cfg.particles
    P0, Q, R = (np.diag(np.asarray(v, float)) for v in (cfg.P0, cfg.Q, cfg.R))
    rough = augmented_states(model, np.random.default_rng(0))
    Fm, Hm = model.F.map(n), model.H.map(n)
    lo, hi = model.x_lower[:, None], model.x_upper[:, None]
    X = x0[:, None] + np.linalg.cholesky(P0) @ rng.standard_normal((nx, n))
    logw = np.full(n, -np.log(n))
    out = np.empty((len(Z), nx))
    Rinv = np.linalg.inv(R)
    for k in range(len(Z)):
        if k:
            X = np.array(Fm(X, U[k - 1])) + np.linalg.cholesky(Q) @ rng.standard_normal((nx, n))
        X = np.clip(X, lo, hi)
        e = Z[k][:, None] - np.array(Hm(X, U[k]))
        logw = logw - 0.5 * np.einsum("in,ij,jn->n", e, Rinv, e)
        w = np.exp(logw - logw.max())
        w /= w.sum()
        logw = np.log(np.maximum(w, 1e-300))
        out[k] = np.clip(X @ w, model.x_lower, model.x_upper)
        if 1.0 / np.sum(w * w) < cfg.ess_threshold * n:
            c = np.cumsum(w)
            c[-1] = 1.0
            X = X[:, np.searchsorted(c, (rng.random() + np.arange(n)) / n)]
            logw = np.full(n, -np.log(n))
            if rough and cfg.roughening > 0:
                spread = X[rough].max(axis=1) - X[rough].min(axis=1)
                std = cfg.roughening * spread * n ** (-1.0 / nx)
                X[rough] += std[:, None] * rng.standard_normal((len(rough), n))
    return out


def _rmse(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean((a - b) ** 2, axis=0))  # type: ignore[no-any-return]


def run(quick: bool = False) -> str:
    from estune import estimators
    from estune.data.binding import bind
    from estune.data.simulate import simulate
    from estune.models import get_model

    particles = 200 if quick else 500
    lines = [f"## {TITLE}", "",
             (f"{particles} particles, systematic resampling at ESS < N/2, roughening K = 0.2 of "
             "the zero-dynamics states (EV: μp), seed 0, x0 = the truth at t0. Ours: "
             "`estimators.run(..., seed=0)` (F and H mapped over the particles, compiled, "
             "called through CasADi's buffer interface); reference: `pf_bench.reference_sir` "
             "(the same loop with VM calls). Time per sample: wall clock of the run, setup "
             "excluded (ours) / the whole loop (reference). RMSE against the noise-free truth "
             "over the record."), "",
             ("| case | samples | ours µs/sample | reference µs/sample | speed-up | RMSE ours "
              "| RMSE reference | max rel. diff. |"),
             "|---|---|---|---|---|---|---|---|"]
    for case in CASES:
        opts = dict(case["options"])
        if quick:
            opts["duration"] = min(opts["duration"], 1.0)
        model = get_model(case["model"], **({"Ts": opts["Ts"], "substeps": opts["substeps"]}
                                            if "Ts" in opts else {}))
        ds = simulate(case["sim"], seed=0, noise=case["noise"], **opts)
        cfg = estimators.parse_config({"estimator": "pf", "particles": particles,
                                       **case["config"]})
        b = bind(model, ds)
        assert b.X is not None
        x0 = np.array(b.X[0])
        estimators.run(model, ds, cfg, x0=x0, seed=0)  # warm: compile/load the maps
        tr = estimators.run(model, ds, cfg, x0=x0, seed=0)
        t0 = time.perf_counter()
        ref = reference_sir(model, np.asarray(b.U), np.asarray(b.Z), x0, cfg, seed=0)
        t_ref = (time.perf_counter() - t0) / ds.T
        diff = float(np.max(np.abs(tr.x_hat - ref).max(axis=0) /
                            np.maximum(np.abs(ref).max(axis=0), 1e-300)))
        names = model.state_names()

        def fmt(r: np.ndarray, names: list[str] = names) -> str:
            return ", ".join(f"{n} {v:.3g}" for n, v in zip(names, r, strict=True))
        lines.append(f"| {case['name']} | {ds.T} | {tr.time_per_sample_s * 1e6:.0f} | "
                     f"{t_ref * 1e6:.0f} | {t_ref / tr.time_per_sample_s:.1f}× | "
                     f"{fmt(_rmse(tr.x_hat, b.X))} | {fmt(_rmse(ref, b.X))} | {diff:.1e} |")
    return "\n".join(lines) + "\n"
