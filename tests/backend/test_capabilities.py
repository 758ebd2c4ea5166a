"""Declared capabilities (estimators/capabilities.py): every consumer reads the estimator's
``CAPABILITIES``, so a new estimator's declaration is enough (no name list anywhere)."""

from __future__ import annotations

import sys
import types
from types import SimpleNamespace
from typing import Any, Literal

import numpy as np
import pytest
from estune import estimators
from estune.api.schemas.catalog import EstimatorCapabilities
from estune.estimators.base import EstimatorConfig, Trace
from estune.estimators.capabilities import Capabilities, model_features
from estune.estimators.fields import setting
from estune.estimators.live import streams
from estune.execution.manager import JobManager, JobRejectedError
from estune.export.source import NotExportableError, check_exportable, targets
from estune.models import model_class
from service_fixtures import *


class _Cfg(EstimatorConfig):
    estimator: Literal["capfake"] = "capfake"
    depth: int = setting(3, kind="count", description="a bounded size")


def _export_check(config: Any, target: str) -> None:
    if config.get("depth", 3) > 5:
        raise ValueError("config.depth: too deep to export")


SEEN: dict[str, Any] = {}


def _run(model: Any, dataset: Any, config: Any, x0: Any = None, **kw: Any) -> Trace:
    SEEN["kw"] = kw
    return Trace(estimator="capfake", state_names=["x"], x_hat=np.zeros((1, 1)))


@pytest.fixture
def capfake(monkeypatch: pytest.MonkeyPatch) -> Any:
    def install(**caps: Any) -> None:
        mod = types.ModuleType("_capfake")
        mod.Config = _Cfg  # type: ignore[attr-defined]
        mod.run = _run  # type: ignore[attr-defined]
        mod.CAPABILITIES = Capabilities(**caps)  # type: ignore[attr-defined]
        monkeypatch.setitem(sys.modules, "_capfake", mod)
        monkeypatch.setitem(estimators._REGISTRY, "capfake", "_capfake")
    return install


def test_every_registered_estimator_declares_valid_capabilities() -> None:
    for name in estimators.estimator_names():
        caps = estimators.capabilities_of(name)
        assert isinstance(caps, Capabilities)
        EstimatorCapabilities.model_validate(caps.to_dict())  # the API's documented shape


def test_declarations_of_the_builtins() -> None:
    quick = {n for n in estimators.estimator_names() if estimators.capabilities_of(n).quick}
    assert {"ekf", "ukf", "ls", "rls"} <= quick and "mhe" not in quick
    assert streams("mhe", {"solver": "ipopt"}) and not streams("mhe", {"solver": "gn"})
    assert not streams("ekf", {})
    assert targets()["onnx"] == ["nnmhe"]
    with pytest.raises(NotExportableError, match=r"^config\.solver: MHE with solver 'ipopt'"):
        check_exportable("mhe", {"solver": "ipopt"})
    check_exportable("mhe", {"solver": "gn"})


def test_a_new_estimators_declaration_reaches_every_consumer(capfake: Any) -> None:
    capfake(quick=True, streams_live=True, export_targets=("c",), export_check=_export_check,
            uses_seed=True, bounded_fields={"depth": "max_horizon"})
    assert estimators.describe("capfake")["quick"] is True
    assert streams("capfake", {})
    check_exportable("capfake", {"depth": 4})
    with pytest.raises(NotExportableError, match=r"^config\.depth: too deep"):
        check_exportable("capfake", {"depth": 6})
    with pytest.raises(NotExportableError, match=r"^config\.estimator: capfake has no onnx"):
        check_exportable("capfake", {}, "onnx")
    assert "capfake" in targets()["c"]
    # the seed reaches an estimator that declares uses_seed, through run and run_batch
    cfg = estimators.parse_config({"estimator": "capfake"})
    estimators.run(None, None, cfg, seed=7)
    assert SEEN["kw"] == {"seed": 7}
    estimators.run_batch(None, [None], cfg, [None], seeds=[9])
    assert SEEN["kw"] == {"seed": 9}
    # the manager's limits come from bounded_fields
    mgr = SimpleNamespace(settings=SimpleNamespace(max_horizon=5))
    job = SimpleNamespace(estimators=[SimpleNamespace(estimator="capfake",
                                                      config={"depth": 6})])
    with pytest.raises(JobRejectedError, match=r"estimators\[0\]\.config\.depth: 6 is over"):
        JobManager._check_limits(mgr, job)  # type: ignore[arg-type]
    job.estimators[0].config = {"depth": 5}
    JobManager._check_limits(mgr, job)  # type: ignore[arg-type]


def test_no_seed_for_an_estimator_that_does_not_declare_it(capfake: Any) -> None:
    capfake()
    estimators.run(None, None, estimators.parse_config({"estimator": "capfake"}), seed=7)
    assert SEEN["kw"] == {}
    assert not streams("capfake", {})
    with pytest.raises(NotExportableError, match=r"^config\.estimator: capfake has no c "):
        check_exportable("capfake", {})


def test_requires_matches_model_features() -> None:
    assert model_features(model_class("landing_gear")) == ["regressor"]
    assert model_features(model_class("battery")) == []
    assert {"ls", "rls"} <= set(estimators.estimators_for(model_class("landing_gear")))
    assert not {"ls", "rls"} & set(estimators.estimators_for(model_class("battery")))
    with pytest.raises(ValueError, match="requires: unknown model feature"):
        Capabilities(requires=("telepathy",))


def test_api_models_say_which_estimators_they_support(client: Any) -> None:
    rows = {m["name"]: m for m in client.get("/api/models").json()}
    assert "ls" in rows["landing_gear"]["estimators"]
    assert "ls" not in rows["battery"]["estimators"] and "ekf" in rows["battery"]["estimators"]
    one = client.get("/api/models/quarter_car").json()
    assert one["estimators"] == rows["quarter_car"]["estimators"]
    ests = {e["name"]: e for e in client.get("/api/estimators").json()}
    assert ests["ls"]["capabilities"]["requires"] == ["regressor"]
    assert ests["mhe"]["capabilities"]["bounded_fields"] == {"N": "max_horizon"}
