"""Acceptance check of issue 13 for batteries: an independent cell with its own OCV polynomial
in SOC powers and its own capacity, imported with its parameters, reproduces a filterpy EKF
with the same settings to 1e-8 relative, with no manual conversion anywhere.

The record is made here with plain numpy (not estune's simulator), and the filterpy filter is
the user's own: f, h and their Jacobians written out by hand with the OCV polynomial in SOC
powers (``numpy.polynomial.polynomial.polyval(soc, coeffs)``). The estune side only sees the
CSV and the import mapping.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from estune.data.importer import import_file
from estune.data.registry import load_dataset
from estune.estimators.reference import relative_difference

P = np.polynomial.polynomial

# an LFP-like cell (not the bundled NASA fit): a long flat plateau between steep ends
_S = np.linspace(0, 1, 61)
_V = (3.0 + 0.30 * (1 - np.exp(-_S / 0.06)) + 0.12 * _S + 0.12 * np.exp((_S - 1) / 0.05))
OCV_SOC = P.polyfit(_S, _V, 8).tolist()  # ascending powers of SOC
CELL = {"C_n": 1.1, "R_s": 0.025, "R_p": 0.015, "C_p": 3000.0}
TS = 5.0
BOUNDS = (np.array([-1.0, 0.0, 1e-4, 1e-4, 1.0]), np.array([1.0, 1.0, 1.0, 1.0, 1e5]))
CONFIG = {"estimator": "ekf", "P0": [1e-4, 4e-3, 1e-4, 1e-4, 1e6],
          "Q": [1e-9, 1e-10, 1e-10, 1e-10, 1.0], "R": [1e-6],
          "x0": [0.0, 0.9, 0.03, 0.02, 2000.0]}


def make_record(seed: int = 7, hours: float = 1.3) -> dict[str, np.ndarray]:
    """Truth and a noisy voltage of the cell under a pulsed current (discharge > 0)."""
    rng = np.random.default_rng(seed)
    T = int(hours * 3600 / TS)
    levels = rng.choice([1.5, 1.0, 0.5, 0.0, -0.5], size=T // 24 + 1,
                        p=[0.25, 0.25, 0.2, 0.15, 0.15])
    i = np.repeat(levels, 24)[:T]  # a new setpoint every 2 minutes
    soc, up = np.empty(T), np.empty(T)
    soc[0], up[0] = 0.95, 0.0
    a = np.exp(-TS / (CELL["R_p"] * CELL["C_p"]))
    for k in range(T - 1):
        up[k + 1] = up[k] * a + i[k] * CELL["R_p"] * (1 - a)
        soc[k + 1] = soc[k] - i[k] * TS / (3600 * CELL["C_n"])
    assert 0.05 < soc.min() and soc.max() < 1.0
    v = P.polyval(soc, OCV_SOC) - up - i * CELL["R_s"] + rng.normal(0, 1e-3, T)
    return {"t": np.arange(T) * TS, "i": i, "v": v, "soc": soc}


def write_csv(path: Path, rec: dict[str, np.ndarray]) -> Path:
    # the user's own names and order: voltage first, time last
    cols = {"Voltage [V]": rec["v"], "SOC_ref": rec["soc"], "Current [A]": rec["i"],
            "Time [s]": rec["t"]}
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(cols))
        for row in zip(*cols.values(), strict=True):
            w.writerow([repr(float(x)) for x in row])
    return path


MAPPING = {"time": "Time [s]", "model": "battery",
           "inputs": {"i": "Current [A]"}, "outputs": {"U_t": "Voltage [V]"},
           "truth": {"SOC": "SOC_ref"}, "units": {"i": "A", "U_t": "V"},
           "model_params": {"battery": {"ocv_coeffs": OCV_SOC, "ocv_basis": "soc",
                                        "C_n": CELL["C_n"]}}}


# ---- the user's own EKF in filterpy --------------------------------------------------------
def user_filterpy_ekf(t: np.ndarray, i: np.ndarray, v: np.ndarray, ocv: list[float], C_n: float,
                      Ts: float, cfg: dict[str, Any]) -> np.ndarray:
    """Thevenin cell with augmented R_s, R_p, C_p, hand-written f, h and Jacobians; estimates
    clipped to the bounds after predict and update; x[0] is x0 updated with z[0]."""
    from filterpy.kalman import ExtendedKalmanFilter

    d_ocv = P.polyder(ocv)
    lb, ub = BOUNDS

    def f(x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        up, soc, rs, rp, cp = x
        a = np.exp(-Ts / (rp * cp))
        da_drp, da_dcp = a * Ts / (rp ** 2 * cp), a * Ts / (rp * cp ** 2)
        xn = np.array([up * a + u * rp * (1 - a), soc - u * Ts / (3600 * C_n), rs, rp, cp])
        A = np.eye(5)
        A[0, 0] = a
        A[0, 3] = up * da_drp + u * (1 - a) - u * rp * da_drp
        A[0, 4] = (up - u * rp) * da_dcp
        return xn, A

    def h(x: np.ndarray, u: float) -> np.ndarray:
        return np.array([P.polyval(x[1], ocv) - x[0] - u * x[2]])

    def H(x: np.ndarray, u: float) -> np.ndarray:
        return np.array([[-1.0, P.polyval(x[1], d_ocv), -u, 0.0, 0.0]])

    class EKF(ExtendedKalmanFilter):  # type: ignore[misc]
        def predict_x(self, u: float = 0) -> None:
            self.x = f(self.x, u)[0]

    kf = EKF(dim_x=5, dim_z=1)
    kf.x = np.array(cfg["x0"], dtype=float)
    kf.P = np.diag(cfg["P0"]).astype(float)
    kf.Q = np.diag(cfg["Q"]).astype(float)
    kf.R = np.diag(cfg["R"]).astype(float)
    out = np.empty((len(t), 5))
    for k in range(len(t)):
        if k > 0:
            kf.F = f(kf.x, i[k - 1])[1]
            kf.predict(u=i[k - 1])
            kf.x = np.clip(kf.x, lb, ub)
        kf.update(np.array([v[k]]), HJacobian=H, Hx=h, args=(i[k],), hx_args=(i[k],))
        kf.x = np.clip(kf.x, lb, ub)
        out[k] = kf.x
    return out


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "data"))
    return tmp_path


def _job_estimate(name: str, cfg: dict[str, Any]) -> tuple[Any, np.ndarray]:
    """The EKF through the job runner, as ``estune run`` would do it (no params in the job:
    the dataset carries them)."""
    from estune.experiments.runner import _prepare, expand, load_job

    job = {"job": "own-cell", "model": {"name": "battery"}, "dataset": {"name": name},
           "metrics": {"variables": ["SOC"]},
           "estimators": [{"estimator": "ekf", "label": "EKF", "config":
                           {k: v for k, v in cfg.items() if k != "estimator"}}]}
    from estune import estimators

    prep = _prepare(expand(load_job(job))[0])
    trace = estimators.run(prep.model, prep.dataset, prep.config, x0=prep.x0)
    return prep.model, trace.x_hat


def test_own_cell_reproduces_the_users_filterpy_ekf(data_dir: Path) -> None:
    pytest.importorskip("filterpy")
    rec = make_record()
    ds = import_file(write_csv(data_dir / "cell.csv", rec), "lfp-cell", mapping=MAPPING)
    assert ds.dt == TS and ds.state_names == ["SOC"]
    model, x_hat = _job_estimate("lfp-cell", CONFIG)
    # the carried parameters, as given: no conversion happened anywhere
    assert model.p.ocv_basis == "soc" and model.p.ocv_coeffs == OCV_SOC
    assert model.p.C_n == CELL["C_n"] and model.Ts == TS

    ref = user_filterpy_ekf(rec["t"], rec["i"], rec["v"], OCV_SOC, CELL["C_n"], TS, CONFIG)
    assert relative_difference(x_hat, ref) < 1e-8

    # and the estimate is right: SOC within 1 % after the first 10 minutes (the filter starts
    # 0.05 off), R_s close to the cell's
    soc_err = np.abs(x_hat[:, 1] - rec["soc"])
    assert abs(CONFIG["x0"][1] - rec["soc"][0]) > 0.04
    assert soc_err[120:].max() < 0.01
    assert abs(x_hat[-1, 2] - CELL["R_s"]) < 0.1 * CELL["R_s"]

    # estune's own filterpy runner (same model object) agrees too
    from estune import estimators
    from estune.estimators.reference import filterpy_ekf

    cfg = estimators.parse_config(CONFIG)
    assert relative_difference(filterpy_ekf(model, load_dataset("lfp-cell"), cfg).x_hat,
                               ref) < 1e-8


RW26 = Path("/work/shared/datasets/nasa_randomized_battery_rw26/RW26_sample_first_rw_cycle.csv")


@pytest.mark.skipif(not RW26.is_file(), reason="NASA RW26 sample CSV not available")
def test_real_rw26_slice_with_an_ocv_in_soc_powers(data_dir: Path) -> None:
    """A real cell: charge, a random-walk discharge and a rest (NASA RW26, 4.3 h, sampled at
    1 s and 60 s, resampled to 10 s), with the RW26 OCV written in SOC powers."""
    pytest.importorskip("filterpy")
    import pandas as pd
    from estune.data.ocv import centered_to_soc
    from estune.models.battery import DEFAULT_OCV_COEFFS

    ocv_soc = centered_to_soc(DEFAULT_OCV_COEFFS).tolist()  # what a user's own fit looks like
    C_n = 2.147  # the cell's first reference discharge (SOURCE.md)
    mapping = {"time": "time_s", "model": "battery", "dt": 10.0,
               "inputs": {"i": "current_A"}, "outputs": {"U_t": "voltage_V"},
               "resample": {"i": "mean"},
               "model_params": {"battery": {"ocv_coeffs": ocv_soc, "ocv_basis": "soc",
                                            "C_n": C_n}}}
    ds = import_file(RW26, "rw26-slice", mapping=mapping)
    cfg = {"estimator": "ekf", "P0": [1e-4, 0.04, 1e-4, 1e-4, 1e6],
           "Q": [1e-8, 1e-10, 1e-10, 1e-10, 1.0], "R": [1e-4],
           "x0": [0.0, 0.2, 0.06, 0.04, 1500.0]}
    model, x_hat = _job_estimate("rw26-slice", cfg)
    assert model.p.ocv_basis == "soc" and model.p.C_n == C_n
    i, v = ds.U[:, 0], ds.Z[:, 0]
    ref = user_filterpy_ekf(ds.t, i, v, ocv_soc, C_n, ds.dt, cfg)
    assert relative_difference(x_hat, ref) < 1e-8

    # SOC against Coulomb counting from the end of the charge (4.2 V: SOC = 1)
    raw = pd.read_csv(RW26)
    t_full = float(raw.loc[raw["comment"].str.startswith("charge"), "time_s"].max()) - ds.t[0]
    k0 = int(np.searchsorted(ds.t - ds.t[0], t_full))
    soc_cc = 1 - np.concatenate([[0.0], np.cumsum(i[k0:-1]) * ds.dt / 3600 / C_n])
    err = np.abs(x_hat[k0:, 1] - soc_cc)
    # measured: 2.4e-3 at most from the end of the charge on
    assert err.max() < 0.02
