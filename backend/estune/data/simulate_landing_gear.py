"""Drop-test simulator of the landing gear (SPEC §1.6, thesis §6.2).

The gear is held at rest in the rig with the wheel spun backwards (the tread then slides
forwards over the ground at touchdown, as in a spin-up drop test, so the tyre drag loads the
strut), and released from a height with vertical motion only. The model's equations are
integrated with CVODES (BDF, tight tolerances): in contact the regularised tyre friction is
stiff, far beyond what explicit RK4 at the sampling rate could follow.

Measurement noise, ``noise_model``:

* ``relative_rms`` (default, the project's definition in :mod:`estune.data.simulate`):
  additive Gaussian noise of std ``noise · rms(z_j)`` on every output channel j.
* ``relative_sample``: each sample scaled by ``1 + noise · ε_k`` (ε standard normal), i.e. a
  std of ``noise`` relative to that sample. This is the most literal reading of the thesis's
  "normal distribution with a standard deviation of 0.1 % / 1 %" (§6.3). The record-average
  std is the same ``noise · rms(z_j)`` (stored in ``provenance["noise_std"]``), but the noise
  vanishes where a signal does (a strut at rest, no ground force in flight).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from estune.data.schema import Dataset
from estune.models.landing_gear import LandingGear

NOISE_MODELS: dict[str, str] = {
    "relative_rms": "additive Gaussian, std = noise * rms(noise-free channel)",
    "relative_sample": "multiplicative Gaussian, z_k * (1 + noise * e_k): std = noise * |z_k| "
                       "per sample",
}


def held_equilibrium_angle(model: LandingGear) -> float:
    """Strut angle at rest while the rig holds the sprung mass (z̈ = 0, no ground contact):
    the spring balances the strut's own weight, ``k (θ − θ0) + (M3/2) g sin θ = 0``."""
    p = model.p
    M3 = p.combined()["M3"]
    th = p.theta0
    for _ in range(50):  # Newton; the spring dominates, so this converges in a few steps
        f = p.k * (th - p.theta0) + 0.5 * M3 * p.g * np.sin(th)
        fp = p.k + 0.5 * M3 * p.g * np.cos(th)
        step = f / fp
        th -= step
        if abs(step) < 1e-15:
            break
    return float(th)


def drop_test(seed: int = 0, noise: float = 0.0, *, height: float = 0.3,
              spin: float = -60.0, duration: float = 1.5, dt: float = 2e-3,
              brake_torque: float = 0.0, params: dict[str, Any] | None = None,
              noise_model: str = "relative_rms", noise_channels: list[str] | None = None,
              rtol: float = 1e-10, atol: float = 1e-10) -> Dataset:
    """Simulate one drop test and return it as a Dataset with ground truth.

    Args:
        seed: seed of the measurement noise.
        noise: noise standard deviation as a fraction of each output's RMS (0.01 = 1 %).
        height: tyre bottom above the ground at release [m] (0.3 m → about 2.4 m/s at touchdown).
        spin: initial wheel spin rate [rad/s] (−60 → 24 m/s at the tread); negative spins the
            tread forwards at the contact: a drag on the strut at touchdown, as in a spin-up
            drop test.
        duration: length of the record [s].
        dt: sampling interval of the record [s] (500 Hz default; see docs/results).
        brake_torque: constant braking torque T [N m].
        params: overrides of ``LandingGearParams``.
        noise_model: ``"relative_rms"`` or ``"relative_sample"`` (module docstring).
        noise_channels: outputs that get noise (None = all), e.g. to see which signal's noise
            spoils which parameter.
        rtol, atol: CVODES tolerances.
    """
    for name, val in (("height", height), ("duration", duration), ("dt", dt)):
        if not np.isfinite(val) or val <= 0:
            raise ValueError(f"{name}: must be a positive number, got {val!r}")
    if not np.isfinite(noise) or noise < 0:
        raise ValueError(f"noise: must be a non-negative number, got {noise!r}")
    if noise_model not in NOISE_MODELS:
        raise ValueError(f"noise_model: must be one of {list(NOISE_MODELS)}, "
                         f"got {noise_model!r}")
    if not np.isfinite(spin):
        raise ValueError(f"spin: must be finite, got {spin!r}")
    T = int(round(duration / dt)) + 1
    if T < 3:
        raise ValueError("duration: gives fewer than 3 samples at this dt")
    model = LandingGear(params or {}, Ts=dt)
    p = model.p
    th_init = held_equilibrium_angle(model)
    x0 = np.array([height + p.R + p.L * np.cos(th_init), th_init, 0.0, 0.0, 0.0, spin])
    t = np.arange(T) * dt

    x, u = model.symbols
    integ = ca.integrator("drop_test", "cvodes", {"x": x, "p": u, "ode": model.rhs(x, u)},
                          0.0, t[1:].tolist(),
                          {"reltol": rtol, "abstol": atol, "max_num_steps": 1_000_000})
    sol = integ(x0=x0, p=[brake_torque])
    X = np.vstack([x0, np.asarray(sol["xf"]).T])
    U = np.full((T, 1), float(brake_torque))
    Z_clean = np.asarray(model.H.map(T)(X.T, U.T)).T
    if not np.all(np.isfinite(Z_clean)):
        raise RuntimeError("drop_test: the integration produced non-finite values")

    from estune.data.simulate import _provenance, add_noise

    names_out = model.output_names()
    Z, stds = add_noise(Z_clean, names_out, noise, np.random.default_rng(seed),
                        channels=noise_channels)
    if noise_model == "relative_sample":
        # the same draws as relative_rms (one stream, fixed order), scaled per sample: the
        # two models differ only in how the noise is shaped
        draws = np.divide(Z - Z_clean, [stds[n] or 1.0 for n in names_out])
        Z = Z_clean * (1.0 + noise * draws)
    units = {v.name: v.unit for v in model.states + model.inputs + model.outputs}
    options = {"height": height, "spin": spin, "duration": duration, "dt": dt,
               "brake_torque": brake_torque, "params": params or {}, "noise_model": noise_model}
    if noise_channels is not None:
        options["noise_channels"] = list(noise_channels)
    provenance = _provenance("landing-gear-drop", seed, noise, options, stds, model)
    provenance["noise_model"] = noise_model
    provenance["noise_definition"] = NOISE_MODELS[noise_model]
    provenance["integrator"] = f"cvodes (BDF) rtol={rtol:g} atol={atol:g}"
    return Dataset(
        name=f"landing-gear-drop-s{seed}-n{noise:g}",
        t=t, U=U, Z=Z, X=X,
        input_names=model.input_names(), output_names=names_out,
        state_names=model.state_names(), units=units, provenance=provenance,
        meta={"true_params": model.true_parameters,
              "model_params": {model.name: p.model_dump()}},
    )
