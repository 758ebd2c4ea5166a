"""The generic simulator: any registered model (built-in, plugin or user-declared) driven by
input profiles, with parameter trajectories, process noise and measurement noise.

Registered as ``SIMULATORS["model"]``: ``simulate("model", seed, noise, model=NAME, ...)``, or
``dataset: {simulate: model, options: {...}}`` in a job file. :func:`plan` checks every option
before anything is simulated, with errors that name the option path
(``options.inputs.F.kind: unknown profile 'x'; known: [...]``), so a job or a request fails
before it allocates. Options and profiles are documented in docs/simulate.md.

Seeds, as in the other simulators: the measurement noise comes from
``numpy.random.default_rng(seed)``, the process noise from an independent stream of the same
``seed`` (each realisation of a stochastic system has its own disturbance), and random inputs
and parameter walks from ``input_seed`` (default 0, so all realisations share their inputs).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .schema import Dataset
from .simulate import _dataset, _n_samples, _outputs, _provenance, _rollout, add_noise_std

#: most samples one simulation may produce (the job-file default limit)
MAX_SAMPLES = 2_000_000
#: samples of a simulation without ``duration``
DEFAULT_SAMPLES = 1000

#: profile kind -> (required keys, optional keys)
PROFILE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "constant": (("value",), ()),
    "steps": (("times", "values"), ("initial",)),
    "ramp": (("t0", "t1", "end"), ("start",)),
    "random_walk": (("std",), ("hold", "start", "lower", "upper")),
    "chirp": (("amplitude", "f0", "f1"), ("offset",)),
    "dataset": (("name",), ("channel", "method")),
}
PROFILE_KINDS = list(PROFILE_KEYS)
NOISE_MODES = ("relative", "absolute")


def _err(path: str, msg: str) -> ValueError:
    return ValueError(f"options.{path}: {msg}")


def _num(v: Any, path: str, *, ge: float | None = None, gt: float | None = None) -> float:
    # YAML 1.1 reads 1e-05 (no dot) as a string; accept any text that is a number
    if isinstance(v, str):
        with contextlib.suppress(ValueError):
            v = float(v)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _err(path, f"must be a finite number, got {v!r}")
    if ge is not None and v < ge:
        raise _err(path, f"must be >= {ge:g}, got {v!r}")
    if gt is not None and v <= gt:
        raise _err(path, f"must be > {gt:g}, got {v!r}")
    return float(v)


def _mapping(v: Any, path: str) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _err(path, f"must be a mapping, got {type(v).__name__}")
    return v


def _names(given: dict[str, Any], known: list[str], path: str, what: str) -> None:
    unknown = [k for k in given if k not in known]
    if unknown:
        raise _err(f"{path}.{unknown[0]}", f"the model has no {what} {unknown[0]!r}; "
                   f"{what}s: {known}")


# ---- model and grid ------------------------------------------------------------------------
def _model_class(model: Any) -> Any:
    from estune.models import Model, model_class

    if isinstance(model, type) and issubclass(model, Model):
        return model
    if not isinstance(model, str) or not model:
        raise _err("model", "give the name of a registered model")
    try:
        return model_class(model)
    except KeyError as exc:
        raise _err("model", str(exc.args[0])) from None


def _grid(cls: Any, Ts: Any, duration: Any) -> tuple[float, int]:
    """(Ts, samples) from the options over the model's defaults; no simulation."""
    ts = float(cls.default_Ts) if Ts is None else _num(Ts, "Ts", gt=0)
    if duration is None:
        return ts, DEFAULT_SAMPLES
    d = _num(duration, "duration", gt=0)
    try:
        n = _n_samples(d, ts)
    except ValueError as exc:
        raise _err("duration", str(exc).split(": ", 1)[-1]) from None
    if n > MAX_SAMPLES:
        raise _err("duration", f"{n} samples at Ts = {ts:g} s, more than the simulator's "
                   f"limit of {MAX_SAMPLES}")
    return ts, n


def expected_model_samples(options: dict[str, Any]) -> int | None:
    """Samples :func:`simulate_model` will produce for ``options`` (None if they are invalid:
    :func:`plan` then says why)."""
    try:
        return _grid(_model_class(options.get("model")), options.get("Ts"),
                     options.get("duration"))[1]
    except (ValueError, ImportError):
        return None


def parameter_states(model: Any) -> list[str]:
    """States with zero dynamics (augmented parameters), which ``parameters`` may drive."""
    x, u = model.symbols
    e = model.rhs(x, u) if model.continuous else model.step(x, u, model.Ts) - x
    return [n for i, n in enumerate(model.state_names()) if e[i].is_zero()]


def _build_model(cls: Any, params: Any, Ts: float, substeps: Any) -> Any:
    from pydantic import ValidationError

    p = _mapping(params, "params")
    sub = None if substeps is None else int(_num(substeps, "substeps", ge=1))
    if sub is not None and sub != _num(substeps, "substeps"):
        raise _err("substeps", f"must be a whole number, got {substeps!r}")
    try:
        return cls(p, Ts=Ts, substeps=sub)
    except ValidationError as exc:
        e = exc.errors()[0]
        loc = ".".join(str(x) for x in e.get("loc", ()))
        raise _err(f"params.{loc}" if loc else "params", str(e.get("msg", "invalid"))) from None


# ---- profiles ------------------------------------------------------------------------------
def _profile(spec: Any, path: str, Ts: float, n: int, initial: float) -> dict[str, Any]:
    """A validated, complete profile dict (defaults filled in). A bare number is a constant."""
    if isinstance(spec, int | float | str) and not isinstance(spec, bool):
        return {"kind": "constant", "value": _num(spec, path)}
    spec = _mapping(spec, path)
    kind = spec.get("kind")
    if kind not in PROFILE_KEYS:
        raise _err(f"{path}.kind", f"unknown profile {kind!r}; known: {PROFILE_KINDS}")
    required, optional = PROFILE_KEYS[kind]
    for k in spec:
        if k != "kind" and k not in required + optional:
            raise _err(f"{path}.{k}", f"unknown key of profile {kind!r}; known: "
                       f"{list(required + optional)}")
    for k in required:
        if k not in spec:
            raise _err(f"{path}.{k}", f"required for profile {kind!r}")
    duration = (n - 1) * Ts
    out: dict[str, Any] = {"kind": kind}
    if kind == "constant":
        out["value"] = _num(spec["value"], f"{path}.value")
    elif kind == "steps":
        times, values = spec["times"], spec["values"]
        for k, v in (("times", times), ("values", values)):
            if not isinstance(v, list) or not v:
                raise _err(f"{path}.{k}", "must be a non-empty list")
        if len(times) != len(values):
            raise _err(f"{path}.values", f"{len(values)} values for {len(times)} times")
        out["times"] = [_num(v, f"{path}.times[{i}]", ge=0) for i, v in enumerate(times)]
        if any(b <= a for a, b in zip(out["times"], out["times"][1:], strict=False)):
            raise _err(f"{path}.times", "must be strictly increasing")
        out["values"] = [_num(v, f"{path}.values[{i}]") for i, v in enumerate(values)]
        out["initial"] = _num(spec.get("initial", initial), f"{path}.initial")
    elif kind == "ramp":
        out["t0"] = _num(spec["t0"], f"{path}.t0", ge=0)
        out["t1"] = _num(spec["t1"], f"{path}.t1", gt=out["t0"])
        out["start"] = _num(spec.get("start", initial), f"{path}.start")
        out["end"] = _num(spec["end"], f"{path}.end")
    elif kind == "random_walk":
        out["std"] = _num(spec["std"], f"{path}.std", ge=0)
        out["hold"] = _num(spec.get("hold", Ts), f"{path}.hold", gt=0)
        out["start"] = _num(spec.get("start", initial), f"{path}.start")
        for k in ("lower", "upper"):
            out[k] = None if spec.get(k) is None else _num(spec[k], f"{path}.{k}")
        lo = -math.inf if out["lower"] is None else out["lower"]
        hi = math.inf if out["upper"] is None else out["upper"]
        if not lo <= out["start"] <= hi:
            raise _err(f"{path}.start", f"{out['start']:g} is outside [lower, upper] = "
                       f"[{lo:g}, {hi:g}]")
    elif kind == "chirp":
        out["amplitude"] = _num(spec["amplitude"], f"{path}.amplitude")
        nyquist = 0.5 / Ts
        for k in ("f0", "f1"):
            out[k] = _num(spec[k], f"{path}.{k}", ge=0)
            if out[k] >= nyquist:
                raise _err(f"{path}.{k}", f"{out[k]:g} Hz is at or above the Nyquist "
                           f"frequency {nyquist:g} Hz of Ts = {Ts:g} s")
        out["offset"] = _num(spec.get("offset", 0.0), f"{path}.offset")
    else:  # dataset
        out["name"] = spec["name"]
        out["channel"] = spec.get("channel", path.rsplit(".", 1)[-1])
        out["method"] = spec.get("method", "linear")
        if out["method"] not in ("linear", "mean"):
            raise _err(f"{path}.method", f"unknown method {out['method']!r}; known: "
                       "['linear', 'mean']")
        _source(out, path, duration)  # checks the name, the channel and the length now
    return out


def _source(p: dict[str, Any], path: str, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The (time from its start, values) of a ``dataset`` profile's input channel."""
    from .registry import load_dataset
    from .schema import DatasetError

    try:
        ds = load_dataset(str(p["name"]))
    except DatasetError as exc:
        raise _err(f"{path}.name", str(exc).split(": ", 1)[-1]) from None
    if p["channel"] not in ds.input_names:
        raise _err(f"{path}.channel", f"dataset {ds.name!r} has no input {p['channel']!r}; "
                   f"inputs: {ds.input_names}")
    t = ds.t - ds.t[0]
    if t[-1] < duration - 1e-9 * max(1.0, duration):
        raise _err(f"{path}.name", f"dataset {ds.name!r} lasts {t[-1]:g} s, shorter than the "
                   f"simulation ({duration:g} s); shorten options.duration")
    return t, ds.U[:, ds.input_names.index(p["channel"])]


def render(p: dict[str, Any], t: np.ndarray, rng: np.random.Generator, path: str = "") \
        -> np.ndarray:
    """The values of a validated profile on the grid ``t`` (starting at 0)."""
    kind, T = p["kind"], t.size
    Ts = float(t[1] - t[0])
    if kind == "constant":
        return np.full(T, p["value"])
    if kind == "steps":
        # a step at time τ acts from the first sample t_k >= τ (tolerant of rounding in k·Ts)
        k = np.searchsorted(np.asarray(p["times"]), t + 1e-9 * Ts, side="right")
        return np.asarray([p["initial"], *p["values"]])[k]
    if kind == "ramp":
        a = np.clip((t - p["t0"]) / (p["t1"] - p["t0"]), 0.0, 1.0)
        return p["start"] + (p["end"] - p["start"]) * a  # type: ignore[no-any-return]
    if kind == "random_walk":
        hold = max(1, int(round(p["hold"] / Ts)))
        n = -(-T // hold)
        steps = p["std"] * rng.standard_normal(n - 1)
        lo = -math.inf if p["lower"] is None else p["lower"]
        hi = math.inf if p["upper"] is None else p["upper"]
        if math.isinf(lo) and math.isinf(hi):
            v = p["start"] + np.concatenate([[0.0], np.cumsum(steps)])
        else:  # clipped at every hold step, so the walk leaves a bound at once
            v = np.empty(n)
            v[0] = p["start"]
            for j in range(1, n):
                v[j] = min(max(v[j - 1] + steps[j - 1], lo), hi)
        return np.repeat(v, hold)[:T]
    if kind == "chirp":
        D = float(t[-1] - t[0])
        phase = 2 * math.pi * (p["f0"] * t + (p["f1"] - p["f0"]) * t**2 / (2 * D))
        return p["offset"] + p["amplitude"] * np.sin(phase)  # type: ignore[no-any-return]
    from .resample import resample_linear, resample_mean

    ts, y = _source(p, path, float(t[-1]))
    fn = resample_mean if p["method"] == "mean" else resample_linear
    return fn(ts, y, t)


# ---- the plan: every option checked, nothing drawn -----------------------------------------
@dataclass
class Plan:
    model: Any
    samples: int
    x0: np.ndarray
    inputs: dict[str, dict[str, Any]]
    parameters: dict[str, dict[str, Any]]
    process_noise: dict[str, float]
    noise_mode: str
    noise_std: dict[str, float]
    input_seed: int
    clip: bool
    options: dict[str, Any] = field(default_factory=dict)


def plan(*, model: Any = None, params: dict[str, Any] | None = None, Ts: float | None = None,
         substeps: int | None = None, duration: float | None = None,
         x0: Any = None, inputs: dict[str, Any] | None = None,
         parameters: dict[str, Any] | None = None,
         process_noise: dict[str, Any] | None = None,
         measurement_noise: dict[str, Any] | None = None, input_seed: int = 0,
         clip: bool = False) -> Plan:
    """Validate the options of :func:`simulate_model` and fill in every default."""
    cls = _model_class(model)
    ts, n = _grid(cls, Ts, duration)
    m = _build_model(cls, params, ts, substeps)
    states, ins, outs = m.state_names(), m.input_names(), m.output_names()

    # x0: the nominal state clipped to the bounds, overridden by a list or {state: value}
    xs = np.clip(m.x_nominal, m.x_lower, m.x_upper)
    if isinstance(x0, dict):
        _names(x0, states, "x0", "state")
        for k, v in x0.items():
            xs[states.index(k)] = _num(v, f"x0.{k}")
    elif x0 is not None:
        if not isinstance(x0, list | tuple) or len(x0) != m.nx:
            raise _err("x0", f"give {m.nx} values {states} or a mapping state: value")
        xs = np.array([_num(v, f"x0[{i}]") for i, v in enumerate(x0)])

    given_in = _mapping(inputs, "inputs")
    _names(given_in, ins, "inputs", "input")
    prof_in = {u: _profile(given_in.get(u, 0.0), f"inputs.{u}", ts, n, 0.0) for u in ins}

    given_par = _mapping(parameters, "parameters")
    _names(given_par, states, "parameters", "state")
    allowed = parameter_states(m)
    for k in given_par:
        if k not in allowed:
            raise _err(f"parameters.{k}", f"state {k!r} has dynamics; only parameter states "
                       f"(zero dynamics) follow a profile: {allowed}")
    prof_par = {k: _profile(v, f"parameters.{k}", ts, n, float(xs[states.index(k)]))
                for k, v in given_par.items()}

    pn = _mapping(process_noise, "process_noise")
    _names(pn, states, "process_noise", "state")
    for k in pn:
        if k in prof_par:
            raise _err(f"process_noise.{k}", f"state {k!r} follows options.parameters.{k}; "
                       "give one or the other")
    pn_std = {k: _num(v, f"process_noise.{k}", ge=0) for k, v in pn.items()}

    mn = _mapping(measurement_noise, "measurement_noise")
    for k in mn:
        if k not in ("mode", "std"):
            raise _err(f"measurement_noise.{k}", "unknown key; known: ['mode', 'std']")
    mode = mn.get("mode", "relative")
    if mode not in NOISE_MODES:
        raise _err("measurement_noise.mode", f"unknown mode {mode!r}; known: {list(NOISE_MODES)}")
    std_given = _mapping(mn.get("std"), "measurement_noise.std")
    _names(std_given, outs, "measurement_noise.std", "output")
    mn_std = {k: _num(v, f"measurement_noise.std.{k}", ge=0) for k, v in std_given.items()}

    if isinstance(input_seed, bool) or not isinstance(input_seed, int) or input_seed < 0:
        raise _err("input_seed", f"must be an integer >= 0, got {input_seed!r}")
    if not isinstance(clip, bool):
        raise _err("clip", f"must be true or false, got {clip!r}")
    options = {
        "model": m.name, "params": dict(_mapping(params, "params")), "Ts": ts,
        "substeps": m.substeps, "duration": (n - 1) * ts, "x0": [float(v) for v in xs],
        "inputs": prof_in, "parameters": prof_par, "process_noise": pn_std,
        "measurement_noise": {"mode": mode, "std": mn_std}, "input_seed": input_seed,
        "clip": clip,
    }
    return Plan(m, n, xs, prof_in, prof_par, pn_std, mode, mn_std, input_seed, clip, options)


def plan_options(options: dict[str, Any]) -> Plan:
    """:func:`plan` of an options mapping; an unknown key is an error naming it."""
    import inspect

    known = [k for k in inspect.signature(plan).parameters]
    for k in options:
        if k not in known:
            raise _err(str(k), f"unknown option of simulator 'model'; known: {sorted(known)}")
    return plan(**options)


def check_model_options(options: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the option if ``options`` cannot be simulated."""
    plan_options(options)


# ---- simulation ----------------------------------------------------------------------------
def _input_rng(input_seed: int, group: int, index: int) -> np.random.Generator:
    # one stream per channel, so adding a profile for one channel leaves the others alone
    return np.random.default_rng(np.random.SeedSequence([input_seed, group, index]))


def run_plan(pl: Plan, seed: int = 0, noise: float = 0.0) -> Dataset:
    """Simulate a checked :class:`Plan` (the seeds as in the module docstring)."""
    import casadi as ca

    m, T = pl.model, pl.samples
    t = np.arange(T) * m.Ts
    states = m.state_names()
    U = np.zeros((T, m.nu))
    for j, (u, p) in enumerate(pl.inputs.items()):
        U[:, j] = render(p, t, _input_rng(pl.input_seed, 0, j), f"inputs.{u}")
        lo, hi = m.inputs[j].lower, m.inputs[j].upper
        if U[:, j].min() < lo or U[:, j].max() > hi:
            raise _err(f"inputs.{u}", f"the profile leaves the input's range [{lo:g}, {hi:g}]"
                       " (for a random walk set lower/upper)")
    over = [states.index(k) for k in pl.parameters]
    P = np.column_stack([render(p, t, _input_rng(pl.input_seed, 1, states.index(k)),
                                f"parameters.{k}") for k, p in pl.parameters.items()]) \
        if over else np.zeros((T, 0))
    noisy = [states.index(k) for k, s in pl.process_noise.items() if s > 0]
    # drawn for every state in a fixed order, so the stream does not depend on the choice
    draws = np.random.default_rng(np.random.SeedSequence([seed, 0x9E0C])) \
        .standard_normal((T, m.nx)) if noisy else np.zeros((T, m.nx))
    E = draws[:, noisy] * np.array([pl.process_noise[states[i]] for i in noisy])

    x0 = np.array(pl.x0, dtype=float)
    x0[over] = P[0] if over else x0[over]
    nu, npar = m.nu, len(over)
    lo, hi = m.x_lower, m.x_upper

    def step(x: Any, w: Any) -> Any:
        xn = m.F(x, w[:nu])
        if noisy:
            xn = xn + ca.vertcat(*[w[nu + npar + noisy.index(i)] if i in noisy else 0
                                   for i in range(m.nx)])
        if pl.clip:
            xn = ca.fmin(ca.fmax(xn, lo), hi)
        # a driven parameter takes its next-sample value, so the dynamics see it each step
        return ca.vertcat(*[w[nu + over.index(i)] if i in over else xn[i]
                            for i in range(m.nx)])

    W = np.column_stack([U, np.vstack([P[1:], P[-1:]]), E])
    X = _rollout(m, x0, W, step)
    _check_truth(m, X, t, pl.clip)
    Z_clean = _outputs(m, X, U)
    if not np.all(np.isfinite(Z_clean)):
        raise _err("model", "the outputs are not finite on this trajectory")
    outs = m.output_names()
    rms = np.sqrt(np.mean(Z_clean**2, axis=0))
    stds: dict[str, float] = {}
    for j, z in enumerate(outs):
        if z in pl.noise_std and pl.noise_mode == "absolute":
            stds[z] = pl.noise_std[z]
        else:
            stds[z] = pl.noise_std.get(z, noise) * float(rms[j])
    Z, stds = add_noise_std(Z_clean, outs, stds, np.random.default_rng(seed))
    prov = _provenance("model", seed, noise, pl.options, stds, m)
    prov["command"] = (f"estune.data.simulate.simulate('model', seed={seed}, noise={noise}, "
                       "**options)")
    prov["noise_definition"] = (
        "additive Gaussian; per channel std = measurement_noise.std[channel] in absolute "
        "mode, else factor * rms(noise-free channel) with factor = measurement_noise.std"
        "[channel] in relative mode, or noise for channels not listed")
    prov["process_noise_std"] = dict(pl.process_noise)
    return _dataset(f"model-{m.name}-s{seed}-n{noise:g}", m, t, U, X, Z, prov, {})


def _check_truth(m: Any, X: np.ndarray, t: np.ndarray, clip: bool) -> None:
    bad = ~np.isfinite(X)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise _err("substeps", f"the simulation diverged (state {m.state_names()[i]!r} is not "
                   f"finite at t = {t[k]:g} s); increase substeps or reduce Ts")
    lo, hi = m.x_lower, m.x_upper  # with a rounding tolerance; infinite bounds stay infinite
    out = np.less(X, lo - 1e-9 * np.maximum(1.0, np.abs(lo))) | \
        np.greater(X, hi + 1e-9 * np.maximum(1.0, np.abs(hi)))
    if out.any():
        k, i = np.argwhere(out)[0]
        v = m.states[i]
        raise _err("clip", f"the truth of state {v.name!r} leaves its bounds [{v.lower:g}, "
                   f"{v.upper:g}] at t = {t[k]:g} s ({X[k, i]:g}); change the inputs or x0, "
                   "or set clip: true to hold it at the bounds")


def simulate_model(seed: int = 0, noise: float = 0.0, *, model: Any = None,
                   params: dict[str, Any] | None = None, Ts: float | None = None,
                   substeps: int | None = None, duration: float | None = None,
                   x0: Any = None, inputs: dict[str, Any] | None = None,
                   parameters: dict[str, Any] | None = None,
                   process_noise: dict[str, Any] | None = None,
                   measurement_noise: dict[str, Any] | None = None, input_seed: int = 0,
                   clip: bool = False) -> Dataset:
    """Simulate any registered model (or a Model subclass) from input profiles.

    - ``model``: registry name (or a ``Model`` subclass, e.g. an unsaved declaration);
      ``params`` override its Params; ``Ts`` (default the model's ``default_Ts``) and
      ``substeps`` (default ``default_substeps``).
    - ``duration`` [s]: default ``(1000 - 1) * Ts`` (1000 samples); at most 2,000,000 samples.
    - ``x0``: a list in state order or ``{state: value}`` over the default, the model's nominal
      state clipped to its bounds (for built-in models the nominal is a scale, so give the
      start you mean).
    - ``inputs``: ``{input: PROFILE}``; an input without a profile is 0 throughout. PROFILE is
      a number (constant) or ``{"kind": constant|steps|ramp|random_walk|chirp|dataset, ...}``.
    - ``parameters``: ``{state: PROFILE}`` for parameter states (zero dynamics, e.g. battery
      ``R_s``); the truth carries the profile and the dynamics see it at each step. Their
      ``initial``/``start`` default to the state's x0.
    - ``process_noise``: ``{state: std}`` added to the state after each step.
    - ``measurement_noise``: ``{"mode": "relative" | "absolute", "std": {output: value}}``;
      relative values are fractions of the noise-free channel's rms, absolute values are stds;
      channels not listed get ``noise`` × rms (the job's noise level).
    - ``clip``: hold the truth inside the state bounds (else leaving them is an error).

    The stds used are in ``provenance["noise_std"]``, the full spec in
    ``provenance["options"]``, the params in ``meta["model_params"][model]``.
    """
    pl = plan(model=model, params=params, Ts=Ts, substeps=substeps, duration=duration, x0=x0,
              inputs=inputs, parameters=parameters, process_noise=process_noise,
              measurement_noise=measurement_noise, input_seed=input_seed, clip=clip)
    return run_plan(pl, seed, noise)


def spec_options(spec: Any) -> dict[str, Any]:
    """The options of a simulation spec: ``{model: NAME, ...options}``, or the job-file form
    ``{simulate: model, options: {...}}``."""
    if not isinstance(spec, dict):
        raise ValueError("spec: must be a mapping (model: NAME plus options)")
    if "simulate" in spec:
        if spec["simulate"] != "model" or set(spec) - {"simulate", "options"}:
            raise ValueError("spec: give the options (model: NAME, ...) or "
                             "{simulate: model, options: {...}}")
        return dict(_mapping(spec.get("options"), "options"))
    return dict(spec)


def simulate_spec_file(path: Any, seed: int = 0, noise: float = 0.0) -> Dataset:
    """Simulate the spec in a YAML or JSON file (``estune datasets simulate``)."""
    from pathlib import Path

    from estune.yamlio import YamlError, load

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ValueError(f"spec: cannot read {p}: {exc.strerror}") from None
    try:
        data = load(text, f"spec: {p.name}")  # JSON is YAML too
    except YamlError as exc:
        raise ValueError(str(exc)) from None
    from .simulate import simulate

    return simulate("model", seed=seed, noise=noise, **spec_options(data))


# hooks read by estune.data.simulate.expected_samples / check_options
simulate_model.expected_samples = expected_model_samples  # type: ignore[attr-defined]
simulate_model.check_options = check_model_options  # type: ignore[attr-defined]
