"""Fit the default OCV(SOC) curve of ``battery.BatteryThevenin`` from the NASA RW26 cell.

Data: every "pulsed load" test of RW26 (14 over the cell's life). Each starts fully charged
and rested, then alternates 10 min at 1 A with 20 min rests until the 3.2 V cut-off, followed
by a 2 h rest (aged cells take fewer pulses). The voltage at the end of each rest (flat to the
1 mV resolution after 20 min) is taken as the OCV. SOC is Coulomb-counted from the start of
the test and normalised by the charge delivered in that test (SOC = 1 fully charged, SOC = 0
at the 1 A cut-off), so the tests of an ageing cell fall on one curve. The fit is a monotone
least-squares power series in s = 2 SOC − 1 (``battery.fit_ocv_polynomial``).

Run:  .venv/bin/python -m estune.models.fit_default_ocv [DATASET_DIR] [--order N]
It prints the points' count, the residual RMSE and the coefficients to paste into
``battery.DEFAULT_OCV_COEFFS``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from .battery import fit_ocv_polynomial, ocv_poly

# the shared datasets folder beside the checkout (as in tests/backend/conftest.py)
DEFAULT_DIR = Path(os.environ.get(
    "ESTUNE_SHARED_DATASETS",
    Path(__file__).resolve().parents[3].parent / "shared" / "datasets")) / \
    "nasa_randomized_battery_rw26"


def pulsed_load_rest_points(dataset_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(SOC, rest-end voltage) of every rest in every pulsed-load test of RW26."""
    import pandas as pd

    steps = pd.read_csv(dataset_dir / "RW26_steps.csv")
    samples = pd.read_csv(dataset_dir / "RW26_samples.csv.gz")
    by_step = {k: g for k, g in samples.groupby("step_index")}
    comments = steps["comment"].tolist()
    socs: list[float] = []
    volts: list[float] = []
    for end in np.flatnonzero(steps["comment"] == "rest post pulsed load"):
        start = end
        while start > 0 and comments[start - 1].startswith("pulsed load"):
            start -= 1
        charge = 0.0  # Ah delivered since the start of the test
        points = []
        for k in range(start, end + 1):
            g = by_step[k]
            t, i = g["time_s"].to_numpy(), g["current_A"].to_numpy()
            charge += float(np.trapezoid(i, t)) / 3600.0
            if steps["type"].iloc[k] == "R":
                points.append((charge, float(g["voltage_V"].iloc[-1])))
        q = np.array(points)
        q_total = q[-1, 0]
        socs.extend(1.0 - q[:, 0] / q_total)
        volts.extend(q[:, 1])
    return np.array(socs), np.array(volts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset_dir", nargs="?", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--order", type=int, default=9)
    args = ap.parse_args()
    soc, v = pulsed_load_rest_points(args.dataset_dir)
    coeffs = fit_ocv_polynomial(soc, v, args.order)
    rmse = float(np.sqrt(np.mean((ocv_poly(soc, coeffs) - v) ** 2)))
    grid = np.linspace(0, 1, 1001)
    slope_min = float(np.min(np.diff(ocv_poly(grid, coeffs))))
    print(f"points: {soc.size}, order: {args.order}, RMSE: {rmse * 1e3:.2f} mV, "
          f"OCV(0) = {ocv_poly(0.0, coeffs):.4f} V, OCV(1) = {ocv_poly(1.0, coeffs):.4f} V, "
          f"min step on a 1001-point grid: {slope_min:.2e} V")
    print("DEFAULT_OCV_COEFFS = (")
    for c in coeffs:
        print(f"    {c:.10g},")
    print(")")


if __name__ == "__main__":
    main()
