"""Simulators of the SPEC §5 experiments: seeded, with ground truth, documented noise.

Every simulator is ``fn(seed: int, noise: float, **options) -> Dataset`` and is registered in
:data:`SIMULATORS` as ``"module:function"`` (imported lazily). Call them through
:func:`simulate`.

Measurement noise ("as a fraction of the signal"): channel ``j`` of the noise-free output gets
additive white Gaussian noise with standard deviation ``noise * rms(z_j)``, where ``rms`` is the
root mean square of that noise-free channel over the whole record. So ``noise = 0.01`` is "1 %
of the signal". The standard deviation used for each channel is stored in
``provenance["noise_std"]`` (what a noise-matched filter sets its R from). The noise comes from
``numpy.random.default_rng(seed)``; inputs that a simulator draws at random use a separate
stream (``input_seed``) so that, as in the thesis, all realisations of a study share one input
and truth and differ only in their noise.

The dataset's ``meta["model_params"][model]`` holds the model parameters used for the truth, so
an estimator built by the runner uses the same model (its parameter states aside).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..entries import resolve
from .schema import Dataset

#: simulator name -> "module:function"
SIMULATORS: dict[str, str] = {
    "quarter-car-slip": "estune.data.simulate:quarter_car_slip",
    "ev-friction": "estune.data.simulate:ev_friction",
    "battery-soc": "estune.data.simulate:battery_soc",
    "landing-gear-drop": "estune.data.simulate_landing_gear:drop_test",
    "tyre-sweep": "estune.data.tyre_sweep:tyre_sweep",
    "model": "estune.data.simulate_model:simulate_model",
}


def simulator(name: str) -> Callable[..., Dataset]:
    if name not in SIMULATORS:
        raise KeyError(f"unknown simulator {name!r}; known: {sorted(SIMULATORS)}")
    return resolve(SIMULATORS[name], f"simulator {name!r}")  # type: ignore[no-any-return]


def simulate(name: str, seed: int = 0, noise: float = 0.0, **options: Any) -> Dataset:
    """Run simulator ``name``; unknown options are an error naming the option."""
    fn = simulator(name)
    _check_known(name, fn, options)
    if not (isinstance(noise, int | float) and noise >= 0 and math.isfinite(noise)):
        raise ValueError("noise: must be a finite number >= 0")
    return fn(seed=int(seed), noise=float(noise), **options)


def _check_known(name: str, fn: Callable[..., Dataset], options: dict[str, Any]) -> None:
    import inspect

    params = inspect.signature(fn).parameters
    if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        unknown = sorted(set(options) - set(params) - {"seed", "noise"})
        if unknown:
            known = sorted(k for k in params if k not in ("seed", "noise"))
            raise ValueError(f"options.{unknown[0]}: unknown option of simulator {name!r}; "
                             f"known: {known}")


def check_options(name: str, options: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the option when ``options`` cannot work, without simulating:
    unknown options, plus the simulator's own ``check_options`` hook where it has one."""
    fn = simulator(name)
    _check_known(name, fn, options)
    hook = getattr(fn, "check_options", None)
    if hook is not None:
        hook(options)


def expected_samples(name: str, options: dict[str, Any]) -> int | None:
    """Samples a simulator will produce, from its ``duration`` and ``Ts`` (options over the
    defaults of its signature); None when it has no such parameters. Cheap: no simulation."""
    import inspect

    fn = simulator(name)
    hook = getattr(fn, "expected_samples", None)  # a simulator whose defaults depend on options
    if hook is not None:
        return hook(options)  # type: ignore[no-any-return]
    params = inspect.signature(fn).parameters

    def value(key: str) -> Any:
        if key in options:
            return options[key]
        p = params.get(key)
        return None if p is None or p.default is inspect.Parameter.empty else p.default

    duration, Ts = value("duration"), value("Ts")
    try:
        return int(round(float(duration) / float(Ts))) + 1
    except (TypeError, ValueError, ZeroDivisionError):
        return None


# ---- shared pieces ------------------------------------------------------------------------------
def add_noise(Z: np.ndarray, names: Sequence[str], noise: float, rng: np.random.Generator,
              channels: Sequence[str] | None = None) -> tuple[np.ndarray, dict[str, float]]:
    """Add white noise of std ``noise * rms(channel)`` to the chosen channels (all by default).

    Returns the noisy copy and the std used per channel (0 for untouched channels)."""
    if noise < 0:
        raise ValueError("noise: must be >= 0")
    chosen = list(names) if channels is None else list(channels)
    unknown = [c for c in chosen if c not in names]
    if unknown:
        raise ValueError(f"noise_channels: unknown output(s) {unknown}; outputs: {list(names)}")
    Z = np.asarray(Z, dtype=float)
    stds = {n: noise * float(np.sqrt(np.mean(Z[:, j] ** 2))) if n in chosen else 0.0
            for j, n in enumerate(names)}
    return add_noise_std(Z, names, stds, rng)


def add_noise_std(Z: np.ndarray, names: Sequence[str], stds: dict[str, float],
                  rng: np.random.Generator) -> tuple[np.ndarray, dict[str, float]]:
    """Add white noise of std ``stds[channel]`` (absent = 0) to a copy of ``Z``; returns it and
    the std used per channel."""
    Zn = np.array(Z, dtype=float, copy=True)
    used: dict[str, float] = {}
    # draw for every channel in a fixed order so the stream does not depend on the choice
    draws = rng.standard_normal(Zn.shape)
    for j, n in enumerate(names):
        s = float(stds.get(n, 0.0))
        if s > 0:
            Zn[:, j] += s * draws[:, j]
        used[n] = s if s > 0 else 0.0
    return Zn, used


def _provenance(generator: str, seed: int, noise: float, options: dict[str, Any],
                stds: dict[str, float], model: Any) -> dict[str, Any]:
    import estune

    return {
        "source": "simulated",
        "generator": generator,
        "command": f"estune.data.simulate.simulate({generator!r}, seed={seed}, noise={noise}, "
                   f"**options)",
        "options": options,
        "seed": int(seed),
        "noise": float(noise),
        "noise_definition": "additive Gaussian, std = noise * rms(noise-free channel)",
        "noise_std": stds,
        "model": model.name,
        "Ts": model.Ts,
        "substeps": model.substeps,
        "software": f"estune {estune.__version__}",
        "licence": "generated by estune, CC0",
    }


def _dataset(name: str, model: Any, t: np.ndarray, U: np.ndarray, X: np.ndarray,
             Z: np.ndarray, provenance: dict[str, Any], extra_meta: dict[str, Any]) -> Dataset:
    units = {v.name: v.unit for v in (*model.states, *model.inputs, *model.outputs)}
    meta = {"model_params": {model.name: model.p.model_dump(mode="json")}, **extra_meta}
    return Dataset(name=name, t=t, U=U, Z=Z, X=X, input_names=model.input_names(),
                   output_names=model.output_names(), state_names=model.state_names(),
                   units=units, provenance=provenance, meta=meta)


def _outputs(model: Any, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    return np.asarray(model.H.map(X.shape[0])(X.T, U.T)).T


def _rollout(model: Any, x0: np.ndarray, W: np.ndarray,
             step: Callable[[Any, Any], Any]) -> np.ndarray:
    """X[0] = x0, X[k+1] = step(X[k], W[k]) for a CasADi-expressible ``step``, in one compiled
    ``mapaccum`` call (a Python loop over the sample rate would dominate the run time)."""
    import casadi as ca

    T = W.shape[0]
    x = ca.SX.sym("x", model.nx)
    w = ca.SX.sym("w", W.shape[1])
    f = ca.Function("closed_loop", [x, w], [step(x, w)])
    X = np.empty((T, model.nx))
    X[0] = x0
    if T > 1:
        X[1:] = np.asarray(f.mapaccum("sim", T - 1)(x0, W[:-1].T)).T
    return X


def _n_samples(duration: float, Ts: float) -> int:
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError("duration: must be a positive number of seconds")
    n = int(round(duration / Ts)) + 1
    if n < 2:
        raise ValueError("duration: shorter than one sample")
    return n


# ---- quarter car, closed-loop P speed controller (SPEC §1.2, thesis §7.2) -------------------
def quarter_car_slip(seed: int = 0, noise: float = 0.0, *, duration: float = 10.0,
                     Ts: float = 0.01, substeps: int = 50, v_ref: float = 20.0,
                     k_p: float = 80.0, x0: Sequence[float] | None = None,
                     params: dict[str, Any] | None = None,
                     noise_scale: str = "rms") -> Dataset:
    """Quarter car driven by ``T = k_p (v_ref - v)`` from the true speed; output ω only.

    ``noise_scale``: the std of the ω noise is ``noise`` × rms(ω) (``"rms"``, as every
    simulator), ``noise`` rad/s (``"absolute"``: the thesis's "standard deviation of 1 %" read
    as 0.01 rad/s).

    Default start: v = 1 m/s with the wheel rolling freely (ω = v / r). The first torque
    (k_p · 19 m/s = 1520 N m) is above the ≈ 1300 N m the tyre can transmit, so the wheel spins up
    (slip ≫ 1) until the speed error shrinks, then slip falls to a few percent, as in the
    thesis's Figure 7.1. Torque is clipped to the model's input bounds."""
    from estune.models import get_model

    model = get_model("quarter_car", params or {}, Ts=Ts, substeps=substeps)
    if noise_scale not in ("rms", "absolute"):
        raise ValueError(f"noise_scale: 'rms' or 'absolute', got {noise_scale!r}")
    options = {"duration": duration, "Ts": Ts, "substeps": model.substeps, "v_ref": v_ref,
               "k_p": k_p, "x0": None if x0 is None else list(x0), "params": params or {},
               **({"noise_scale": noise_scale} if noise_scale != "rms" else {})}
    T = _n_samples(duration, Ts)
    r = float(model.p.r)  # type: ignore[attr-defined]
    xs = np.asarray(x0 if x0 is not None else [1.0, 1.0 / r], dtype=float)
    if xs.shape != (model.nx,):
        raise ValueError(f"x0: expected {model.nx} values {model.state_names()}")
    u_lo, u_hi = model.inputs[0].lower, model.inputs[0].upper
    lo, hi = model.x_lower, model.x_upper

    def torque(x: Any) -> Any:
        import casadi as ca

        return ca.fmin(ca.fmax(k_p * (v_ref - x[0]), u_lo), u_hi)

    def step(x: Any, w: Any) -> Any:
        import casadi as ca

        xn = model.F(x, torque(x))
        return ca.fmin(ca.fmax(xn, lo), hi)

    X = _rollout(model, xs, np.zeros((T, 1)), step)
    U = np.clip(k_p * (v_ref - X[:, :1]), u_lo, u_hi)
    t = np.arange(T) * Ts
    Z_clean = _outputs(model, X, U)
    rng = np.random.default_rng(seed)
    if noise_scale == "absolute":
        Z, stds = add_noise_std(Z_clean, model.output_names(),
                                {n: noise for n in model.output_names()}, rng)
    else:
        Z, stds = add_noise(Z_clean, model.output_names(), noise, rng)
    prov = _provenance("quarter-car-slip", seed, noise, options, stds, model)
    return _dataset(f"quarter-car-slip-s{seed}-n{noise:g}", model, t, U, X, Z, prov,
                    {"controller": {"type": "P", "k_p": k_p, "v_ref": v_ref}})


# ---- four-wheel EV with time-varying friction (SPEC §1.3, T8.2–T8.4) --------------------------
def mu_profile(t: np.ndarray, kind: str, mu_dry: float, mu_wet: float, t_change: float,
               ramp_time: float) -> np.ndarray:
    """True road friction level over time: constant, a step or a linear ramp dry → wet."""
    if kind == "constant":
        return np.full_like(t, mu_dry)
    if kind == "step":
        return np.where(t < t_change, mu_dry, mu_wet)
    if kind == "ramp":
        if ramp_time <= 0:
            raise ValueError("ramp_time: must be > 0 for a ramp")
        a = np.clip((t - t_change) / ramp_time, 0.0, 1.0)
        return mu_dry + (mu_wet - mu_dry) * a
    raise ValueError(f"mu_profile: unknown profile {kind!r}; use constant, step or ramp")


def ev_currents(t: np.ndarray, rng: np.random.Generator, mean: float = 4.0,
                swing: float = 1.5, jitter: float = 0.4, left_right: float = 0.05) -> np.ndarray:
    """Rear motor currents resembling a gentle straight-line run of the Bucknell EV: a slow
    swing around ``mean`` A plus low-pass filtered jitter, the two rear motors a few percent
    apart; front wheels unpowered. Always above 0.5 A so the tyres keep some slip (μp is not
    observable at zero slip)."""
    T = t.size
    dt = float(t[1] - t[0]) if T > 1 else 1.0
    base = mean + swing * np.sin(2 * np.pi * t / 6.0) + 0.5 * swing * np.sin(2 * np.pi * t / 2.3)
    # first-order low-pass (time constant 0.3 s) of white noise, per rear motor
    alpha = dt / (0.3 + dt)
    out = np.zeros((T, 4))
    from scipy.signal import lfilter

    for j, side in ((2, -1.0), (3, 1.0)):
        # scaled so the filtered jitter has standard deviation ``jitter``
        w = rng.standard_normal(T) * jitter / math.sqrt(alpha / (2 - alpha))
        f = lfilter([alpha], [1.0, alpha - 1.0], w)
        out[:, j] = np.maximum(base * (1 + side * left_right / 2) + f, 0.5)
    return out


def ev_friction(seed: int = 0, noise: float = 0.0, *, duration: float = 10.0,
                Ts: float = 0.002, substeps: int = 10, v0: float = 1.0,
                mu_profile_kind: str = "ramp", mu_dry: float = 1.0, mu_wet: float = 0.5,
                t_change: float | None = None, ramp_time: float = 1.0,
                noise_channels: Sequence[str] | None = ("v",), input_seed: int = 0,
                current_mean: float = 4.0, params: dict[str, Any] | None = None) -> Dataset:
    """Four-wheel EV on a road whose friction level μp changes from dry to wet.

    Inputs: rear currents from :func:`ev_currents` (seeded by ``input_seed``, shared by all
    realisations). Start: ``v0`` m/s, wheels rolling freely. The true μp follows
    :func:`mu_profile` (default: a 1 s ramp from 1.0 to 0.5 at 40 % of the run) and is written
    into the state after each RK4 step (``substeps`` sub-steps per 0.002 s sample; the
    wheel-slip dynamics are stiff at low speed). Noise goes on ``noise_channels`` only (the
    vehicle speed by default, as in the thesis; ``None`` = every output)."""
    from estune.models import get_model

    model = get_model("ev_longitudinal", params or {}, Ts=Ts, substeps=substeps)
    T = _n_samples(duration, Ts)
    t = np.arange(T) * Ts
    tc = 0.4 * duration if t_change is None else float(t_change)
    options = {"duration": duration, "Ts": Ts, "substeps": substeps, "v0": v0,
               "mu_profile_kind": mu_profile_kind, "mu_dry": mu_dry, "mu_wet": mu_wet,
               "t_change": tc, "ramp_time": ramp_time,
               "noise_channels": None if noise_channels is None else list(noise_channels),
               "input_seed": input_seed, "current_mean": current_mean, "params": params or {}}
    if v0 <= 0:
        raise ValueError("v0: must be > 0 (the slip is undefined at standstill)")
    mu = mu_profile(t, mu_profile_kind, mu_dry, mu_wet, tc, ramp_time)
    U = ev_currents(t, np.random.default_rng(input_seed), mean=current_mean)
    r = float(model.p.r)  # type: ignore[attr-defined]
    x_start = np.array([v0, *(4 * [v0 / r]), mu[0]])

    def step(x: Any, w: Any) -> Any:
        import casadi as ca

        xn = model.F(x, w[:4])
        return ca.vertcat(xn[:5], w[4])  # the true friction of the next sample

    W = np.column_stack([U, np.append(mu[1:], mu[-1])])
    X = _rollout(model, x_start, W, step)
    if not np.all(np.isfinite(X)):
        raise ValueError("substeps: the simulation diverged; increase substeps")
    Z_clean = _outputs(model, X, U)
    rng = np.random.default_rng(seed)
    Z, stds = add_noise(Z_clean, model.output_names(), noise, rng,
                        None if noise_channels is None else list(noise_channels))
    prov = _provenance("ev-friction", seed, noise, options, stds, model)
    return _dataset(f"ev-friction-s{seed}-n{noise:g}", model, t, U, X, Z, prov,
                    {"mu_profile": {"kind": mu_profile_kind, "mu_dry": mu_dry,
                                    "mu_wet": mu_wet, "t_change": tc, "ramp_time": ramp_time}})


# ---- battery cell, random-walk current, drifting parameters (SPEC §1.5, T9.2/T9.3) ---------
def random_walk_current(T: int, rng: np.random.Generator, Ts: float, C_n: float,
                        soc0: float, hold_s: float = 60.0,
                        soc_band: tuple[float, float] = (0.3, 0.9),
                        period_s: float = 4 * 3600.0) -> np.ndarray:
    """A NASA-random-walk-like load: a new setpoint every ``hold_s`` seconds, either discharge
    (0.5–4 A), rest, or charge (−0.5 to −2 A). The chance of charging follows a slowly moving
    SOC target (a cosine between the ends of ``soc_band`` with period ``period_s``), so the
    cell sweeps through a wide SOC range, where the OCV slope makes SOC observable, without
    leaving it."""
    hold = max(1, int(round(hold_s / Ts)))
    lo, hi = soc_band
    i = np.zeros(T)
    soc = soc0
    for k0 in range(0, T, hold):
        target = lo + (hi - lo) * 0.5 * (1 + math.cos(2 * math.pi * k0 * Ts / period_s))
        p_charge = min(0.95, max(0.05, 0.35 + 2.0 * (target - soc)))
        u = rng.uniform()
        if u < p_charge:
            level = -rng.uniform(0.5, 2.0)
        elif u < p_charge + 0.1:
            level = 0.0
        else:
            level = rng.uniform(0.5, 4.0)
        k1 = min(T, k0 + hold)
        i[k0:k1] = level
        soc -= level * Ts * (k1 - k0) / (3600.0 * C_n)
    return i


def battery_soc(seed: int = 0, noise: float = 0.0003, *, duration: float = 9 * 3600.0,
                Ts: float = 10.0, soc0: float = 0.9, R_s: Sequence[float] = (0.055, 0.060),
                R_p: Sequence[float] = (0.045, 0.040), C_p: Sequence[float] = (1500.0, 1700.0),
                input_seed: int = 0, hold_s: float = 60.0, current_scale: float = 1.0,
                params: dict[str, Any] | None = None) -> Dataset:
    """Thevenin cell under a random-walk current at ``Ts`` = 10 s with drifting parameters.

    ``current_scale`` multiplies the random-walk current (e.g. the low-current record the
    thesis's Table 9.2 RMSE/R² pairs imply, jobs/battery-soc-sim-thesis-truth.yaml).

    ``R_s``, ``R_p`` and ``C_p`` are (start, end) values; the truth moves linearly between
    them over the record (the thesis makes the lumped parameters time-varying to test change
    detection). Truth starts at U_p = 0, SOC = ``soc0``. The default noise 0.0003 of a ≈ 3.7 V
    signal is about 1.1 mV (millivolt-level, as the SPEC notes)."""
    from estune.models import get_model

    model = get_model("battery", params or {}, Ts=Ts)
    T = _n_samples(duration, Ts)
    t = np.arange(T) * Ts
    for name, pair in (("R_s", R_s), ("R_p", R_p), ("C_p", C_p)):
        if len(pair) != 2 or min(pair) <= 0:
            raise ValueError(f"{name}: give (start, end), both positive")
    options = {"duration": duration, "Ts": Ts, "soc0": soc0, "R_s": list(R_s),
               "R_p": list(R_p), "C_p": list(C_p), "input_seed": input_seed,
               "hold_s": hold_s, "params": params or {}}
    if current_scale != 1.0:
        options["current_scale"] = current_scale
    frac = t / t[-1]
    drift = np.column_stack([a + (b - a) * frac for a, b in (R_s, R_p, C_p)])
    i = random_walk_current(T, np.random.default_rng(input_seed), Ts, model.p.C_n, soc0,  # type: ignore[attr-defined]
                            hold_s=hold_s) * float(current_scale)
    U = i[:, None]
    x_start = np.array([0.0, soc0, *drift[0]])

    def step(x: Any, w: Any) -> Any:
        import casadi as ca

        xn = model.F(x, w[:1])
        return ca.vertcat(xn[:2], w[1:4])  # the drifting parameters of the next sample

    W = np.column_stack([U, np.vstack([drift[1:], drift[-1:]])])
    X = _rollout(model, x_start, W, step)
    if np.any(X[:, 1] < 0) or np.any(X[:, 1] > 1):
        raise ValueError("duration: the current profile drove SOC out of [0, 1]; shorten the "
                         "run or change input_seed")
    Z_clean = _outputs(model, X, U)
    rng = np.random.default_rng(seed)
    Z, stds = add_noise(Z_clean, model.output_names(), noise, rng)
    prov = _provenance("battery-soc", seed, noise, options, stds, model)
    return _dataset(f"battery-soc-s{seed}-n{noise:g}", model, t, U, X, Z, prov, {})
