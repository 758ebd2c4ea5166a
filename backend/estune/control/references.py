"""Reference signals: the stepped speed of the quarter-car comparison (thesis Fig. 10.5) and
the ISO 3888-1 double lane change path with its derived heading, yaw-rate and body-velocity
references (thesis §10.3.2)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def stepped(t: np.ndarray, steps: Sequence[tuple[float, float]]) -> np.ndarray:
    """Piecewise-constant signal: ``steps`` = [(t_0, value_0), (t_1, value_1), ...] with
    increasing times; the first value also holds before t_0."""
    if not steps:
        raise ValueError("steps: give at least one (time, value) pair")
    times = np.array([s[0] for s in steps], dtype=float)
    if np.any(np.diff(times) <= 0):
        raise ValueError("steps: times must increase")
    vals = np.array([s[1] for s in steps], dtype=float)
    idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
    return vals[np.clip(idx, 0, len(vals) - 1)]


# ---- ISO 3888-1 double lane change -----------------------------------------------------------
#: section lengths [m]: entry lane, lane change, offset lane, lane change back, exit lane
ISO3888_1_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0)
#: lateral offset of the offset lane's right-hand cone line from the entry lane's [m]
ISO3888_1_OFFSET = 3.5


def iso3888_1_lanes(vehicle_width: float) -> list[dict[str, float]]:
    """The three cone lanes of ISO 3888-1 for a vehicle of width w: widths 1.1 w + 0.25,
    1.2 w + 0.25 and 1.3 w + 0.25 m; entry and exit lanes share their right-hand cone line,
    the offset lane's right-hand line is ``ISO3888_1_OFFSET`` to the left of it."""
    if vehicle_width <= 0:
        raise ValueError("vehicle_width: must be positive")
    s = np.cumsum((0.0,) + ISO3888_1_SECTIONS)
    w1, w3, w5 = (k * vehicle_width + 0.25 for k in (1.1, 1.2, 1.3))
    right1 = -w1 / 2
    lanes = []
    for (x0, x1), width, right in (((s[0], s[1]), w1, right1),
                                   ((s[2], s[3]), w3, right1 + ISO3888_1_OFFSET),
                                   ((s[4], s[5]), w5, right1)):
        lanes.append({"x0": float(x0), "x1": float(x1), "right": float(right),
                      "left": float(right + width), "centre": float(right + width / 2)})
    return lanes


def _blend(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic smoothstep 10s³ − 15s⁴ + 6s⁵ on [0, 1] and its first two derivatives."""
    s = np.clip(s, 0.0, 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


def dlc_centreline(x: np.ndarray, vehicle_width: float) -> tuple[np.ndarray, ...]:
    """Reference centreline y(x), y'(x), y''(x): the lane centres joined by quintic blends
    over the two lane-change sections (zero slope and curvature at both ends)."""
    lanes = iso3888_1_lanes(vehicle_width)
    x = np.asarray(x, dtype=float)
    y, dy, ddy = np.full_like(x, lanes[0]["centre"]), np.zeros_like(x), np.zeros_like(x)
    for a, b in ((lanes[0], lanes[1]), (lanes[1], lanes[2])):
        L = b["x0"] - a["x1"]
        h = b["centre"] - a["centre"]
        f, df, ddf = _blend((x - a["x1"]) / L)
        on = x >= a["x1"]
        y = np.where(on, y + h * f, y)
        inside = (x > a["x1"]) & (x < b["x0"])
        dy = np.where(inside, h * df / L, dy)
        ddy = np.where(inside, h * ddf / L**2, ddy)
    return y, dy, ddy


class DoubleLaneChange:
    """Time-parameterised DLC reference at constant forward speed ``X(t) = speed · t``.

    ``__call__(t)`` gives the references of the chassis outputs ``[vx, vy, omega_z, X, Y, psi]``
    (thesis §10.3.2: ψ, ωz and the body velocities derived from the (X, Y, t) path):
    ψ = atan(y'), ωz = dψ/dt = speed · y'' / (1 + y'²), vx = speed · sqrt(1 + y'²) (the
    path speed, no sideslip), vy = 0."""

    def __init__(self, vehicle_width: float = 1.8, duration: float = 10.0) -> None:
        if duration <= 0:
            raise ValueError("duration: must be positive")
        self.vehicle_width = vehicle_width
        self.length = float(sum(ISO3888_1_SECTIONS))
        self.speed = self.length / duration
        self.duration = duration
        self.lanes = iso3888_1_lanes(vehicle_width)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        X = self.speed * t
        y, dy, ddy = dlc_centreline(X, self.vehicle_width)
        psi = np.arctan(dy)
        wz = self.speed * ddy / (1 + dy**2)
        vx = self.speed * np.sqrt(1 + dy**2)
        return np.column_stack([vx, np.zeros_like(t), wz, X, y, psi])

    def footprint_margin(self, X: np.ndarray, Y: np.ndarray, psi: np.ndarray,
                         length: float) -> dict[str, float]:
        """Smallest distance [m] of the vehicle's rectangular footprint (width × length, centred
        on the CG) inside the cone lines, over the samples when a corner lies in a lane's
        x-range; negative = a cone line is crossed."""
        w, l2 = self.vehicle_width / 2, length / 2
        corners = [(l2, w), (l2, -w), (-l2, w), (-l2, -w)]
        worst = np.inf
        per_lane = []
        for lane in self.lanes:
            m = np.inf
            for cx, cy in corners:
                px = X + cx * np.cos(psi) - cy * np.sin(psi)
                py = Y + cx * np.sin(psi) + cy * np.cos(psi)
                inside = (px >= lane["x0"]) & (px <= lane["x1"])
                if inside.any():
                    d = np.minimum(py[inside] - lane["right"], lane["left"] - py[inside])
                    m = min(m, float(d.min()))
            per_lane.append(m)
            worst = min(worst, m)
        return {"min_margin_m": float(worst), "entry_lane_m": per_lane[0],
                "offset_lane_m": per_lane[1], "exit_lane_m": per_lane[2]}
