"""A declared model (the issue's mass_spring file) behaves like a built-in one: EKF, UKF and
MHE recover its unknown stiffness from a simulated record, the EKF agrees with filterpy, the
C export reproduces Python, and editing the file under the same name never reuses stale
compiled code."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import export_helpers as eh
import numpy as np
import pytest
from estune import estimators
from estune.data.registry import save_dataset
from estune.data.schema import Dataset
from estune.estimators import reference
from estune.estimators.compiled import compiler
from estune.models import get_model, model_names, user_models

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "models" / "mass_spring.yaml"
K_TRUE = 100.0
X0_TRUE = np.array([0.05, 0.0, K_TRUE])
X0_GUESS = [0.0, 0.0, 60.0]
NOISE = 1e-3
needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler")

EKF = {"estimator": "ekf", "x0": X0_GUESS, "P0": [1e-2, 1e-1, 1e3], "Q": [1e-10, 1e-8, 1e-6],
       "R": [NOISE**2]}


def _record(model: Any, T: int = 1500, seed: int = 3, name: str = "mass-spring-sim") -> Dataset:
    """Truth simulated by the declared model under a random step force, noisy position."""
    rng = np.random.default_rng(seed)
    F = np.repeat(rng.uniform(-10, 10, T // 50 + 1), 50)[:T, None]
    X = model.simulate(X0_TRUE, F)
    Z = X[:, :1] + NOISE * rng.standard_normal((T, 1))
    return Dataset(name, np.arange(T) * model.Ts, F, Z, model.input_names(),
                   model.output_names(), X=X, state_names=model.state_names())


@pytest.fixture
def mass_spring() -> Any:
    user_models.add_model(EXAMPLE.read_text())
    assert "mass_spring" in model_names()
    return get_model("mass_spring")


MHE_GN = {"estimator": "mhe", "solver": "gn", "N": 20, "x0": X0_GUESS, "P": [1e2, 1e1, 1e-1],
          "Q": [1.0 / NOISE**2]}


# k over the last 2 s: the filters settle within 2 N/m; a 0.2 s MHE window is noisier per
# sample (measured max 6.1) but unbiased (mean off by 0.17)
@pytest.mark.parametrize(("config", "k_max_err", "k_mean_err"), [
    (EKF, 2.0, 0.5),
    ({**EKF, "estimator": "ukf", "sigma_points": "merwe", "alpha": 0.5}, 2.0, 0.5),
    (MHE_GN, 10.0, 1.0),
], ids=["ekf", "ukf", "mhe-gn"])
def test_estimators_recover_the_stiffness(mass_spring: Any, config: dict[str, Any],
                                          k_max_err: float, k_mean_err: float) -> None:
    ds = _record(mass_spring)
    trace = estimators.run(mass_spring, ds, estimators.parse_config(config))
    k_end = trace.x_hat[-200:, 2]
    assert trace.x_hat[0, 2] == pytest.approx(60.0, abs=5.0)  # it starts far off
    assert np.abs(k_end - K_TRUE).max() < k_max_err, f"k ends at {k_end[-1]:.3f}"
    assert abs(k_end.mean() - K_TRUE) < k_mean_err
    assert not np.any(trace.status)
    pos_err = np.sqrt(np.mean((trace.x_hat[-500:, 0] - ds.X[-500:, 0]) ** 2))
    assert pos_err < NOISE, f"position RMSE {pos_err:.3g}"


def test_ekf_on_a_declared_model_agrees_with_filterpy(mass_spring: Any) -> None:
    ds = _record(mass_spring, T=600)
    cfg = estimators.parse_config({**EKF, "jit": False})
    ours, ref = estimators.run(mass_spring, ds, cfg), reference.filterpy_ekf(mass_spring, ds, cfg)
    for field in ("x_hat", "x_std", "innovations"):
        d = reference.relative_difference(getattr(ours, field), getattr(ref, field))
        assert d < 1e-8, f"{field} differs from filterpy by {d:.3g} (relative)"
    assert np.abs(ours.x_hat[-1, 2] - ours.x_hat[0, 2]) > 10  # the filter really moved


@needs_cc
def test_c_export_of_a_declared_model_matches_python(mass_spring: Any, tmp_path: Path) -> None:
    from estune.export import resolve
    from estune.export.c_export import GEN, PREFIX, export_c, prepare

    save_dataset(_record(mass_spring, T=800))
    src = tmp_path / "tuning.json"
    src.write_text(json.dumps({"model": {"name": "mass_spring"}, "dataset": "mass-spring-sim",
                               "config": EKF}))
    export_c(resolve(str(src)), tmp_path / "export", measure=False)
    eh.build_example(tmp_path / "export", PREFIX, GEN)
    out = eh.run_example(tmp_path / "export")
    p = prepare(resolve(str(src)))
    trace = estimators.run(p.model, p.dataset, p.config)
    eh.assert_matches(out, trace, 1e-9)
    assert np.abs(trace.x_hat[-1, 2] - trace.x_hat[0, 2]) > 10


@pytest.mark.parametrize("config", [EKF, MHE_GN], ids=["ekf", "mhe-gn"])
def test_editing_a_user_model_never_reuses_stale_compiled_code(
        mass_spring: Any, config: dict[str, Any], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Same name, same params, same Ts: only an expression changes (the output is scaled),
    which neither the in-process nor the disk cache key sees without the declaration's hash."""
    monkeypatch.setenv("ESTUNE_CACHE_DIR", str(tmp_path / "cache"))
    ds = _record(mass_spring, T=400)
    cfg = estimators.parse_config(config)
    before = estimators.run(mass_spring, ds, cfg)
    edited = EXAMPLE.read_text().replace("x_meas: x", "x_meas: 2*x")
    user_models.add_model(edited, overwrite=True)
    model2 = get_model("mass_spring")
    assert type(model2).digest != type(mass_spring).digest
    after = estimators.run(model2, ds, cfg)
    fresh = estimators.run(model2, ds, estimators.parse_config({**config, "jit": False}))
    assert not np.allclose(after.x_hat, before.x_hat)
    np.testing.assert_allclose(after.x_hat, fresh.x_hat, rtol=1e-9, atol=1e-12)
    # and back: the first declaration's code (memory or disk) is found again, not rebuilt wrong
    user_models.add_model(EXAMPLE.read_text(), overwrite=True)
    again = estimators.run(get_model("mass_spring"), ds, cfg)
    np.testing.assert_allclose(again.x_hat, before.x_hat, rtol=1e-12, atol=1e-15)
