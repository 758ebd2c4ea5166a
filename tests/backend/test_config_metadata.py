"""Config field metadata (estimators/fields.py): every setting of every registered estimator is
documented in the schema, and job validation sizes vectors/matrices from ``x-dim`` alone."""

from __future__ import annotations

import copy
import sys
import types
from typing import Any, Literal

import _runner_fakes as fakes
import pytest
from estune import estimators
from estune.estimators.base import EstimatorConfig, MatrixSpec, Trace
from estune.estimators.fields import field_meta, setting, sized_fields, undocumented
from estune.estimators.nnmhe import TrainConfig
from estune.experiments import runner
from estune.experiments.spec import JobError
from pydantic import ValidationError


def test_every_registered_config_field_is_documented() -> None:
    # the registry is read now, so an estimator registered by a plugin or a later module is
    # covered without editing this test
    missing = {name: undocumented(estimators.config_class(name))
               for name in estimators.estimator_names()}
    missing["nnmhe TrainConfig"] = undocumented(TrainConfig)
    assert {k: v for k, v in missing.items() if v} == {}


class _Bare(EstimatorConfig):
    estimator: Literal["bare"] = "bare"
    gain: float = 1.0  # no description, no kind


class _Nested(EstimatorConfig):
    estimator: Literal["nested"] = "nested"
    inner: fakes.KFConfig | None = setting(None, kind="options", description="nested")


def test_a_config_without_descriptions_is_reported() -> None:
    assert undocumented(_Bare) == ["gain: no description", "gain: no x-kind"]
    # nested option models are walked too (KFConfig's own fields lack the metadata)
    assert any(m.startswith("inner.") for m in undocumented(_Nested))


def test_a_late_registered_undocumented_estimator_fails_the_check(
        monkeypatch: pytest.MonkeyPatch) -> None:
    mod = types.ModuleType("_bare_estimator")
    mod.Config = _Bare  # type: ignore[attr-defined]
    mod.run = lambda *a, **k: None  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "_bare_estimator", mod)
    estimators.register_estimator("bare", "_bare_estimator")
    try:
        assert undocumented(estimators.config_class("bare")) != []
    finally:
        estimators.unregister_estimator("bare")


def test_schema_carries_dims_and_kinds() -> None:
    ekf = field_meta(estimators.config_class("ekf"))
    assert (ekf["Q"]["dim"], ekf["R"]["dim"], ekf["P0"]["dim"]) == ("states", "outputs",
                                                                     "states")
    assert ekf["Q"]["kind"] == "covariance" and ekf["jit"]["kind"] == "flag"
    assert ekf["jit"].get("advanced") is True and "advanced" not in ekf["R"]
    mhe = field_meta(estimators.config_class("mhe"))
    assert mhe["Q"] == {**mhe["Q"], "dim": "outputs", "kind": "weight"}
    assert mhe["N"]["kind"] == "count" and mhe["N"]["range"] == [1, 100]
    assert sized_fields(estimators.config_class("rls"))["P0"] == ("covariance", "parameters")


@pytest.mark.parametrize("kwargs, match", [
    ({"kind": "nope"}, "x-kind"),
    ({"kind": "covariance"}, "needs x-dim"),
    ({"kind": "scalar", "dim": "states"}, "takes no x-dim"),
    ({"kind": "vector", "dim": "slots"}, "x-dim"),
    ({"kind": "scalar", "range": (2, 1)}, "x-range"),
    ({"kind": "scalar", "scale": "cubic"}, "x-scale"),
    ({"kind": "covariance", "dim": "states"}, "needs x-definite"),
    ({"kind": "vector", "dim": "states", "definite": "positive"}, "takes no x-definite"),
    ({"kind": "weight", "dim": "states", "definite": "mostly"}, "x-definite"),
])
def test_setting_refuses_unknown_vocabulary(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        setting(1.0, description="d", **kwargs)


# ---- job validation reads x-dim --------------------------------------------------------------
class _InputGain(EstimatorConfig):
    """A test estimator with a setting per model input: no runner table names it."""

    estimator: Literal["ingain"] = "ingain"
    gains: list[float] = setting(kind="vector", dim="inputs", description="one per input")
    W: MatrixSpec = setting([1.0], kind="weight", dim="outputs", definite="positive",
                            description="per output")
    V: float | MatrixSpec = setting(0.0, kind="covariance", dim="states",
                                     definite="semidefinite", description="may be zero")


def _run(model: Any, dataset: Any, config: Any, x0: Any = None) -> Trace:
    raise NotImplementedError


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    fakes.install(monkeypatch)
    mod = types.ModuleType("_ingain")
    mod.Config = _InputGain  # type: ignore[attr-defined]
    mod.run = _run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "_ingain", mod)
    monkeypatch.setitem(estimators._REGISTRY, "ingain", "_ingain")


def _job(config: dict[str, Any], estimator: str = "ingain") -> dict[str, Any]:
    job = copy.deepcopy(fakes.job_dict())
    job["estimators"] = [{"label": "e", "estimator": estimator, "config": config}]
    job["published"] = []
    return job


def test_job_validation_sizes_a_new_estimators_fields_from_x_dim(fake: None) -> None:
    runner.load_job(_job({"gains": [0.5]}))  # the decay model has 1 input, 1 output
    with pytest.raises(JobError, match=r"estimators\[0\]\.config\.gains: expected 1 values "
                                       r"\(inputs\), got 2"):
        runner.load_job(_job({"gains": [0.5, 0.5]}))
    with pytest.raises(JobError, match=r"estimators\[0\]\.config\.W: diagonal has 3 entries"):
        runner.load_job(_job({"gains": [0.5], "W": [1.0, 1.0, 1.0]}))


def test_mhe_q_is_sized_by_outputs_from_its_schema() -> None:
    # battery: 5 states, 1 output; MHE's Q weights the measurements
    job = {"job": "m", "model": {"name": "battery"},
           "dataset": {"simulate": "model", "options": {"duration": 10.0}},
           "x0": {"truth": True},
           "estimators": [{"label": "m", "estimator": "mhe", "config": {"Q": [1.0]}}]}
    runner.load_job(job)
    job["estimators"][0]["config"] = {"Q": [1.0] * 5}
    with pytest.raises(JobError, match=r"config\.Q: diagonal has 5 entries, expected 1"):
        runner.load_job(job)


def test_definiteness_is_checked_from_the_declaration_alone() -> None:
    # _InputGain writes no validator: W (positive) and V (semidefinite) are checked as declared
    assert _InputGain(gains=[1.0], W=[2.0], V=0).V == 0.0
    for bad, match in [({"W": [1.0, 0.0]}, r"W: diagonal entries must be finite and positive"),
                       ({"V": -1e-9}, r"V: must be finite and >= 0"),
                       ({"V": [[1.0, 2.0], [2.0, 1.0]]}, r"V: matrix must be positive definite"),
                       ({"W": [[1.0, 0.5], [0.4, 1.0]]}, r"W: matrix must be symmetric")]:
        with pytest.raises(ValidationError, match=match):
            _InputGain(gains=[1.0], **bad)


def test_every_covariance_and_weight_declares_its_definiteness() -> None:
    seen = 0
    for name in estimators.estimator_names():
        for field, meta in field_meta(estimators.config_class(name)).items():
            if meta.get("kind") in ("covariance", "weight"):
                assert meta.get("definite") in ("positive", "semidefinite"), (name, field)
                seen += 1
    assert seen >= 15  # Kalman P0/Q/R, MHE weights, RLS, PF
