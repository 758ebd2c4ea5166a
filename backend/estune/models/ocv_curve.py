"""OCV(SOC) curves of the battery model, for numpy and CasADi alike.

Three forms, chosen by the battery parameters:

- a power series in ``s = 2 SOC − 1`` (``ocv_basis: centered``, the default, well conditioned
  for fits of high order);
- a power series in SOC itself (``ocv_basis: soc``, what most datasheets and fits give);
- a (SOC, V) table (``ocv_table``), interpolated ``pchip`` (monotone piecewise cubic, default)
  or ``linear``.

Derivatives (the EKF's ∂h/∂SOC): the pchip curve is C¹, so its slope is continuous at the knots
and equals the knot slope there. The linear curve's slope jumps at a knot; exactly at a knot
the slope of the segment to the right is used (the comparison is ``SOC >= knot``). Beyond the
table both continue as straight lines with the end slopes, so h stays defined for states (UKF
sigma points, Jacobians) a little outside [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

#: a fall of OCV with SOC smaller than this [V] is rounding, not a fold of the curve
MONOTONE_TOL_V = 1e-6


def _where(cond: Any, a: Any, b: Any) -> Any:
    if isinstance(cond, ca.SX | ca.MX | ca.DM):
        return ca.if_else(cond, a, b)
    return np.where(cond, a, b)


def horner(x: Any, coeffs: Sequence[float]) -> Any:
    """Σ c_k x^k for ascending ``coeffs`` (numpy arrays, floats or CasADi expressions)."""
    out: Any = 0.0
    for c in reversed(list(coeffs)):
        out = out * x + c
    return out


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Knot slopes of a monotone piecewise cubic (Fritsch–Carlson with Fritsch–Butland
    weights): zero at a local extremum of the data, a weighted harmonic mean of the two secants
    elsewhere, the end secants at the ends. Monotone data give a monotone curve."""
    h = np.diff(x)
    delta = np.diff(y) / h
    d = np.empty_like(y)
    d[0], d[-1] = delta[0], delta[-1]
    for k in range(1, len(x) - 1):
        a, b = delta[k - 1], delta[k]
        if a * b <= 0:
            d[k] = 0.0
        else:
            w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
            d[k] = (w1 + w2) / (w1 / a + w2 / b)
    return d


def table_curve(soc: Any, table: Sequence[Sequence[float]], method: str = "pchip") -> Any:
    """OCV at ``soc`` from (SOC, V) pairs with increasing SOC (see the module docstring)."""
    x = np.array([p[0] for p in table], dtype=float)
    y = np.array([p[1] for p in table], dtype=float)
    delta = np.diff(y) / np.diff(x)
    d = pchip_slopes(x, y) if method == "pchip" else None
    # left of the table: the first knot's line; then each segment from its left knot on
    out: Any = y[0] + (delta[0] if d is None else d[0]) * (soc - x[0])
    for j in range(len(x) - 1):
        if d is None:
            seg = y[j] + delta[j] * (soc - x[j])
        else:
            hj = x[j + 1] - x[j]
            t = (soc - x[j]) / hj
            t2, t3 = t * t, t * t * t
            seg = ((2 * t3 - 3 * t2 + 1) * y[j] + (t3 - 2 * t2 + t) * hj * d[j]
                   + (-2 * t3 + 3 * t2) * y[j + 1] + (t3 - t2) * hj * d[j + 1])
        out = _where(soc >= x[j], seg, out)
    end_slope = delta[-1] if d is None else d[-1]
    return _where(soc > x[-1], y[-1] + end_slope * (soc - x[-1]), out)


def ocv(soc: Any, p: Any) -> Any:
    """OCV [V] at ``soc`` for battery parameters ``p`` (``ocv_table``, else ``ocv_coeffs`` in
    ``ocv_basis``)."""
    if p.ocv_table is not None:
        return table_curve(soc, p.ocv_table, p.ocv_interpolation)
    x = soc if p.ocv_basis == "soc" else 2 * soc - 1
    return horner(x, p.ocv_coeffs)


def largest_fall(v: np.ndarray) -> tuple[float, int, int]:
    """(fall, i, j): the largest drop v[i] − v[j] with i < j, and where it happens."""
    peak = np.maximum.accumulate(v)
    j = int(np.argmax(peak - v))
    i = int(np.argmax(v[:j + 1])) if j > 0 else 0
    return float(v[i] - v[j]), i, j


def monotonicity_problem(p: Any, n: int = 401) -> str | None:
    """A one-line warning when the OCV falls with SOC somewhere on [0, 1], else None.

    A folded OCV gives two SOCs for one voltage, and an EKF/UKF can settle on the wrong one.
    The classic cause is a polynomial in SOC powers read as one in s = 2 SOC − 1, so the
    message says when the other basis would be monotone."""
    grid = np.linspace(0.0, 1.0, n)
    if p.ocv_table is not None:
        knots = [q[0] for q in p.ocv_table if 0.0 <= q[0] <= 1.0]
        grid = np.union1d(grid, knots)
    v = np.asarray(ocv(grid, p), dtype=float)
    fall, i, j = largest_fall(v)
    if fall <= MONOTONE_TOL_V:
        return None
    field = "ocv_table" if p.ocv_table is not None else "ocv_coeffs"
    msg = (f"model.params.{field}: the OCV is not monotonic on SOC [0, 1]: it falls by "
           f"{fall * 1e3:.3g} mV from SOC {grid[i]:.3g} to {grid[j]:.3g}, so one voltage "
           "matches several SOCs and the estimate can settle on the wrong one")
    if p.ocv_table is None:
        other = "centered" if p.ocv_basis == "soc" else "soc"
        x = grid if other == "soc" else 2 * grid - 1
        if largest_fall(np.asarray(horner(x, p.ocv_coeffs), dtype=float))[0] <= MONOTONE_TOL_V:
            meaning = "SOC" if other == "soc" else "s = 2 SOC - 1"
            msg += (f" (ocv_basis is {p.ocv_basis!r}; read as powers of {meaning} these "
                    f"coefficients are monotonic: set ocv_basis: {other}?)")
    return msg
