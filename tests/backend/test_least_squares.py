"""Batch and recursive least squares: toy problems, configs, and the landing-gear drop test."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from estune.data.simulate_landing_gear import drop_test
from estune.estimators import Status, config_class, parse_config, run
from estune.estimators.least_squares import CONFIGS, LSConfig, RLSConfig
from estune.models.landing_gear import LandingGear
from pydantic import ValidationError


# ---- a linear toy problem --------------------------------------------------------------------
@dataclass
class _ToyData:
    Phi: np.ndarray
    F: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def T(self) -> int:
        return self.Phi.shape[0] // 2


class _ToyModel:
    """y = Φ θ with two equations per sample."""

    name = "toy"
    parameter_names = ("a", "b", "c")
    regressor_rows_per_sample = 2

    def regressor(self, dataset: _ToyData) -> tuple[np.ndarray, np.ndarray]:
        return dataset.Phi, dataset.F


def _toy(T: int = 200, noise: float = 0.1, seed: int = 0) -> _ToyData:
    rng = np.random.default_rng(seed)
    theta = np.array([2.0, -1.0, 0.5])
    Phi = rng.normal(size=(2 * T, 3)) * [1.0, 10.0, 0.1]
    F = Phi @ theta + noise * rng.normal(size=2 * T)
    return _ToyData(Phi, F, meta={"true_params": dict(zip("abc", theta, strict=True))})


def test_configs_are_registered() -> None:
    assert CONFIGS == {"ls": LSConfig, "rls": RLSConfig}
    assert config_class("ls") is LSConfig and config_class("rls") is RLSConfig
    assert RLSConfig().P0 == 1e3 and RLSConfig().R1 == 0.0 and RLSConfig().theta0 is None


def test_ls_equals_the_normal_equations_solution() -> None:
    d = _toy()
    tr = run(_ToyModel(), d, parse_config({"estimator": "ls"}))
    ref = np.linalg.solve(d.Phi.T @ d.Phi, d.Phi.T @ d.F)
    np.testing.assert_allclose(tr.x_hat[-1], ref, rtol=1e-10)
    assert tr.x_hat.shape == (d.T, 3) and np.all(tr.x_hat == tr.x_hat[-1])
    assert tr.state_names == ["a", "b", "c"]
    assert set(tr.extra["error_pct"]) == {"a", "b", "c"}
    assert abs(tr.extra["error_pct"]["a"]) < 1.0


def test_rls_equals_batch_ls_when_p0_is_huge() -> None:
    d = _toy()
    ls = run(_ToyModel(), d, parse_config({"estimator": "ls"}))
    rls = run(_ToyModel(), d, parse_config({"estimator": "rls", "P0": 1e10}))
    np.testing.assert_allclose(rls.x_hat[-1], ls.x_hat[-1], rtol=1e-7)
    # the running estimate starts from Θ0 = 0 and converges
    assert np.linalg.norm(rls.x_hat[0] - ls.x_hat[-1]) < np.linalg.norm(ls.x_hat[-1])
    assert np.all(rls.status == 0)


def test_rls_with_finite_p0_is_the_ridge_solution() -> None:
    """RLS from Θ0 with P0 is exactly least squares with the prior ‖Θ − Θ0‖²/P0."""
    d = _toy(T=20)
    P0 = 0.5
    rls = run(_ToyModel(), d, parse_config({"estimator": "rls", "P0": P0}))
    ridge = np.linalg.solve(d.Phi.T @ d.Phi + np.eye(3) / P0, d.Phi.T @ d.F)
    np.testing.assert_allclose(rls.x_hat[-1], ridge, rtol=1e-10)


def test_rls_random_walk_tracks_a_parameter_step() -> None:
    d = _toy(T=400, noise=0.01)
    half = d.Phi.shape[0] // 2
    d.F[half:] += d.Phi[half:, 0] * 1.0  # a jumps from 2 to 3 half way
    fixed = run(_ToyModel(), d, parse_config({"estimator": "rls"}))
    tracking = run(_ToyModel(), d, parse_config({"estimator": "rls", "R1": [1e-2, 1e-4, 1e-4]}))
    assert abs(tracking.x_hat[-1, 0] - 3.0) < 0.05 < abs(fixed.x_hat[-1, 0] - 3.0)


def test_nonfinite_rows_are_skipped_and_flagged() -> None:
    d = _toy()
    d.Phi[10, 1] = np.nan  # sample 5
    d.F[41] = np.inf  # sample 20
    for name in ("ls", "rls"):
        tr = run(_ToyModel(), d, parse_config({"estimator": name}))
        assert tr.status[5] & Status.NONFINITE and tr.status[20] & Status.NONFINITE
        assert np.count_nonzero(tr.status) == 2
        assert np.all(np.isfinite(tr.x_hat))
        assert tr.extra["samples_nonfinite"] == 2


@pytest.mark.parametrize("bad, field_name", [
    ({"P0": 0.0}, "P0"), ({"P0": -1.0}, "P0"), ({"P0": [1.0, 0.0, 1.0]}, "P0"),
    ({"P0": [[1.0, 2.0], [2.0, 1.0]]}, "P0"), ({"R1": -1e-3}, "R1"),
    ({"theta0": [0.0, float("nan")]}, "theta0"),
])
def test_bad_rls_config_names_the_field(bad: dict[str, Any], field_name: str) -> None:
    with pytest.raises(ValidationError, match=field_name):
        parse_config({"estimator": "rls", **bad})
    assert issubclass(ValidationError, ValueError)


def test_wrong_sizes_and_models_are_clear_errors() -> None:
    d = _toy()
    with pytest.raises(ValueError, match="theta0"):
        run(_ToyModel(), d, parse_config({"estimator": "rls", "theta0": [1.0, 2.0]}))
    with pytest.raises(ValueError, match="P0"):
        run(_ToyModel(), d, parse_config({"estimator": "rls", "P0": [1.0, 1.0]}))
    with pytest.raises(ValueError, match="regressor"):
        run(object(), d, parse_config({"estimator": "ls"}))
    with pytest.raises(ValidationError, match="acceleration"):
        parse_config({"estimator": "ls", "regressor": {"acceleration": "psychic"}})
    with pytest.raises(ValueError, match="exclude_force_steps_s"):
        run(_ToyModel(), d, parse_config({"estimator": "ls",
                                          "regressor": {"exclude_force_steps_s": 0.01}}))


def _eiv_toy(T: int = 4000, noise: float = 0.5, seed: int = 0) -> _ToyData:
    """Smooth true regressors observed with white noise (errors in variables)."""
    rng = np.random.default_rng(seed)
    t = np.arange(2 * T) * 0.01
    theta = np.array([2.0, -1.0, 0.5])
    clean = np.column_stack([np.sin(t), np.cos(0.7 * t), np.sin(0.3 * t + 1)])
    F = clean @ theta + 0.05 * rng.normal(size=2 * T)
    Phi = clean + noise * rng.normal(size=clean.shape)
    return _ToyData(Phi, F, meta={"true_params": dict(zip("abc", theta, strict=True))})


def test_lagged_instruments_remove_the_errors_in_variables_bias() -> None:
    d = _eiv_toy()
    ls = run(_ToyModel(), d, parse_config({"estimator": "ls"})).extra["error_pct"]
    iv_tr = run(_ToyModel(), d, parse_config({"estimator": "ls", "instrument": "lagged_regressor"}))
    iv = iv_tr.extra["error_pct"]
    # least squares shrinks every coefficient (noise variance 0.25 against signal 0.5)
    assert all(ls[n] < -20 for n in "abc"), ls
    assert all(abs(iv[n]) < 5 for n in "abc"), iv
    assert iv_tr.extra["estimator_kind"] == "instrumental variables"
    assert iv_tr.extra["instrument_lag"] == 3  # 2h + 1 with the central-difference stencil h = 1
    assert all(np.isfinite(v) and v > 0 for v in iv_tr.extra["std_error"].values())


def test_instrument_options_are_checked() -> None:
    d = _eiv_toy(T=100)
    with pytest.raises(ValueError, match="instrument_lag"):
        run(_ToyModel(), d, parse_config({"estimator": "ls", "instrument": "lagged_regressor",
                                          "instrument_lag": 2}))
    with pytest.raises(ValidationError, match="instrument"):
        parse_config({"estimator": "ls", "instrument": "magic"})
    with pytest.raises(ValidationError, match="instrument"):  # IV is batch LS only
        parse_config({"estimator": "rls", "instrument": "lagged_regressor"})
    with pytest.raises(ValidationError, match="differentiator"):
        parse_config({"estimator": "ls", "regressor": {"differentiator": "psychic"}})
    with pytest.raises(ValidationError, match="savgol_window_s"):
        parse_config({"estimator": "ls", "regressor": {"savgol_window_s": 0.0}})


# ---- the landing-gear drop test (SPEC T6) ----------------------------------------------------
CLEAN = {"acceleration": "accelerometer", "exclude_force_steps_s": 0.01}


def _errors(noise: float, estimator: str, regressor: dict[str, Any] | None = None,
            seed: int = 0, dataset: dict[str, Any] | None = None, **cfg: Any
            ) -> dict[str, float]:
    d = drop_test(seed=seed, noise=noise, **(dataset or {}))
    model = LandingGear(d.meta["model_params"]["landing_gear"], Ts=d.dt)
    config = parse_config({"estimator": estimator, "regressor": regressor or {}, **cfg})
    tr = run(model, d, config)
    assert tr.x_hat.shape == (d.T, 5) and tr.state_names == ["M1", "M2", "M3", "k", "b"]
    return tr.extra["error_pct"]  # type: ignore[no-any-return]


def test_landing_gear_noise_free_recovers_theta() -> None:
    """Noise-free: every sample (the thesis's regressor) gives M1, k, b to 0.2 % but M2 is
    spoiled by the central differences across the spin-down force step; leaving those samples
    out recovers everything to 0.1 %."""
    plain = _errors(0.0, "ls")
    for name in ("M1", "k", "b"):
        assert abs(plain[name]) < 0.2, (name, plain)
    clean = _errors(0.0, "ls", CLEAN)
    for name, err in clean.items():
        assert abs(err) < 0.1, (name, clean)
    assert abs(plain["M2"]) > 10 * abs(clean["M2"])  # the step really is what spoils M2


def test_landing_gear_ls_and_rls_agree() -> None:
    ls = _errors(0.001, "ls", CLEAN)
    rls = _errors(0.001, "rls", CLEAN, P0=1e9)
    for name in ls:
        assert abs(ls[name] - rls[name]) < 0.01, (name, ls, rls)
    rls_thesis = _errors(0.001, "rls", CLEAN)  # P0 = 1e3 acts as a weak prior Θ ≈ 0
    for name in ("M1", "M2", "k", "b"):
        assert abs(ls[name] - rls_thesis[name]) < 0.2, (name, ls, rls_thesis)


#: the configuration that meets the issue-2 targets at 1 % noise (docs/results/landing-gear-id)
SG = {**CLEAN, "differentiator": "savitzky_golay", "savgol_window_s": 0.01}
FAST = {"dt": 5e-5, "noise_model": "relative_sample"}


def test_savitzky_golay_and_instruments_are_exact_without_noise() -> None:
    err = _errors(0.0, "ls", SG, instrument="lagged_regressor")
    for name, e in err.items():
        assert abs(e) < 0.01, (name, err)


def test_landing_gear_one_percent_noise_meets_the_targets_at_20_khz() -> None:
    """Issue-2 targets at 1 % noise (of each sample), mean over three realisations:
    |error| < 2 % for M1, M2, k, b and < 5 % for M3. Met by instrumental variables on a
    Savitzky–Golay regressor sampled at 20 kHz; the same data by least squares is not."""
    iv = np.mean([list(_errors(0.01, "ls", SG, seed=s, dataset=FAST,
                               instrument="lagged_regressor").values()) for s in (1, 2, 3)], 0)
    ls = np.mean([list(_errors(0.01, "ls", SG, seed=s, dataset=FAST).values())
                  for s in (1, 2, 3)], 0)
    limits = np.array([2.0, 2.0, 5.0, 2.0, 2.0])
    assert np.all(np.abs(iv) < limits), dict(zip(("M1", "M2", "M3", "k", "b"), iv, strict=True))
    assert abs(ls[2]) > 10  # errors in variables: least squares misses M3 on the same data


def test_landing_gear_one_percent_noise_at_500_hz() -> None:
    """At the default 500 Hz, M1, k and b stay within 2 % at 1 % noise; M2 does not (the
    differentiated θ̇ noise; see docs/results/landing-gear-id)."""
    err = _errors(0.01, "ls", CLEAN, seed=1, dataset={"noise_model": "relative_sample"})
    for name in ("M1", "k", "b"):
        assert abs(err[name]) < 2.0, (name, err)
    assert abs(err["M2"]) > 2.0, err


def test_identification_job_reports_error_pct(tmp_path) -> None:
    import json
    from pathlib import Path

    from estune.experiments.runner import run_job

    job = Path(__file__).resolve().parents[2] / "jobs" / "landing-gear-id.yaml"
    results = run_job(job, tmp_path, quick=True)
    assert results and all(r.status == "ok" for r in results)
    doc = json.loads((tmp_path / "results.json").read_text())
    rows = [r for r in doc["summary"] if r["metric"] == "error_pct"]
    assert {r["variable"] for r in rows} == {"M1", "M2", "M3", "k", "b"}
    ls = {r["variable"]: r for r in rows if r["label"] == "LS-acc-excl" and r["noise"] == 0.0}
    assert abs(ls["k"]["mean"]) < 0.1 and ls["k"]["published"] == -0.7981
    sweep = [r for r in doc["sweep"] if r["label"] == "LS-acc-excl" and r["variable"] == "k"
             and r["option"] == "dt"]
    assert {r["value"] for r in sweep} == {0.00005, 0.0001, 0.0005, 0.001, 0.002, 0.005}
    models = {(r["value"], r["fixed"].get("dt")) for r in doc["sweep"]
              if r["option"] == "noise_model"}
    assert models == {("relative_rms", None), ("relative_rms", 5e-5), ("relative_sample", 5e-5)}
    channels = [r for r in doc["sweep"] if r["option"] == "noise_channels"]
    assert {json.dumps(r["value"]) for r in channels} == {
        '["theta"]', '["thetadot"]', '["zddot"]', '["Fz"]', '["Fb"]'}
    report = (tmp_path / "report.md").read_text()
    assert "## Noise 1 % of each sample (multiplicative)" in report
    assert "## How ours differs from the thesis, and why" in report
    assert "## Sweep of the dataset option `noise_model`" in report
    assert "rls_convergence.png" in report
