"""PID step responses: steady state, derivative on measurement, anti-windup."""

from __future__ import annotations

import numpy as np
import pytest
from estune.control.pid import PID, PIDConfig
from pydantic import ValidationError

TS = 0.01


def _run(cfg: PIDConfig, r: float = 1.0, T: float = 10.0, tau: float = 0.5,
         gain: float = 1.0, disturbance: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """First-order plant τ ẏ = −y + gain (u + d), exact ZOH step."""
    pid = PID(cfg, TS)
    a = np.exp(-TS / tau)
    y, ys, us = 0.0, [], []
    for _ in range(int(T / TS)):
        u = pid.step(r, y)
        y = a * y + (1 - a) * gain * (u + disturbance)
        ys.append(y)
        us.append(u)
    return np.array(ys), np.array(us)


def test_pi_removes_steady_state_error_p_alone_does_not() -> None:
    y_p, _ = _run(PIDConfig(kp=2.0))
    y_pi, _ = _run(PIDConfig(kp=2.0, ki=4.0))
    assert y_p[-1] == pytest.approx(2.0 / 3.0, abs=1e-3)  # kp/(1+kp)
    assert y_pi[-1] == pytest.approx(1.0, abs=1e-4)


def test_integral_rejects_constant_disturbance() -> None:
    y, u = _run(PIDConfig(kp=1.0, ki=5.0), disturbance=-0.4, T=15.0)
    assert y[-1] == pytest.approx(1.0, abs=1e-4)
    assert u[-1] == pytest.approx(1.4, abs=1e-3)


def test_output_limits_hold() -> None:
    _, u = _run(PIDConfig(kp=50.0, ki=10.0, u_min=-2.0, u_max=2.0))
    assert u.max() <= 2.0 and u.min() >= -2.0
    assert u[0] == 2.0


@pytest.mark.parametrize("mode", ["back_calculation", "clamping"])
def test_anti_windup_cuts_overshoot_after_saturation(mode: str) -> None:
    base = {"kp": 1.0, "ki": 10.0, "u_min": -1.2, "u_max": 1.2}
    y_wind, _ = _run(PIDConfig(**base, anti_windup="none"), T=20.0)  # type: ignore[arg-type]
    y_aw, _ = _run(PIDConfig(**base, anti_windup=mode), T=20.0)  # type: ignore[arg-type]
    over_wind = y_wind.max() - 1.0
    over_aw = y_aw.max() - 1.0
    assert over_wind > 0.15
    assert over_aw < 0.5 * over_wind
    assert y_aw[-1] == pytest.approx(1.0, abs=1e-3)


def test_derivative_acts_on_measurement_no_kick() -> None:
    pid = PID(PIDConfig(kp=0.0, kd=1.0, tau_d=0.0), TS)
    assert pid.step(0.0, 0.0) == 0.0
    assert pid.step(5.0, 0.0) == 0.0  # reference step: no derivative kick
    assert pid.step(5.0, 0.01) == pytest.approx(-1.0)  # dy/dt = 1 → D = −kd


def test_bad_config_names_field() -> None:
    with pytest.raises(ValidationError, match="u_min"):
        PIDConfig(u_min=1.0, u_max=0.0)
    with pytest.raises(ValueError, match="Ts"):
        PID(PIDConfig(), 0.0)
