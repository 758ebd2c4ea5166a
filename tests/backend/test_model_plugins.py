"""Registries: plugins through an entry point and ESTUNE_MODEL_PATH, loud failures, user model
files that survive a restart, register_model/register_estimator rules."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from estune import estimators, models
from estune.models import (
    get_model,
    load_plugins,
    model_class,
    model_names,
    model_source,
    plugin_errors,
    register_model,
    unregister_model,
    user_models,
)

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "models" / "mass_spring.yaml"

PLUGIN = '''
import casadi as ca
from estune.models.base import Model, ModelParams, Var


class DecayParams(ModelParams):
    rate: float = 0.5


class {cls}(Model):
    name = "{name}"
    title = "first-order decay"
    states = (Var("s", "1"),)
    inputs = ()
    outputs = (Var("y", "1"),)
    Params = DecayParams

    def rhs(self, x, u):
        return -self.p.rate * x

    def output(self, x, u):
        return x
'''


@pytest.fixture
def cleanup() -> Iterator[list[str]]:
    """Names to unregister after the test (the registry is per process)."""
    names: list[str] = []
    yield names
    for n in names:
        if n in models._REGISTRY:
            unregister_model(n)


def _dist(root: Path, pkg: str, entries: str) -> None:
    """A minimal installed distribution: a module and its .dist-info with entry points."""
    (root / f"{pkg}.py").write_text(PLUGIN.format(cls="Decay", name=f"{pkg}_decay"))
    info = root / f"{pkg}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {pkg}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[estune.models]\n{entries}\n")


def test_entry_point_plugin_is_found_and_a_broken_one_is_reported(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cleanup: list[str]) -> None:
    _dist(tmp_path, "estplug_ok", "decay = estplug_ok:Decay\nwhole = estplug_ok\n"
                                  "broken = estplug_missing_module:Nope")
    monkeypatch.syspath_prepend(str(tmp_path))
    cleanup.append("estplug_ok_decay")
    errs = load_plugins()
    assert "estplug_ok_decay" in model_names()
    assert model_source("estplug_ok_decay") == "plugin"
    m = get_model("estplug_ok_decay", {"rate": 2.0}, Ts=0.1)
    a = 2.0 * 0.1  # one RK4 step of ds/dt = -rate s: the Taylor polynomial of exp(-a)
    np.testing.assert_allclose(m.simulate(np.array([1.0]), np.zeros((2, 0)))[1, 0],
                               1 - a + a**2 / 2 - a**3 / 6 + a**4 / 24, rtol=1e-14)
    assert m.describe()["source"] == "plugin"
    broken = [e for e in errs if "broken" in e]
    assert len(broken) == 1 and "estplug_missing_module" in broken[0]
    assert "ModuleNotFoundError" in broken[0] and "\n" not in broken[0]
    # the module entry registers the same class again: refused, reported, not hidden
    assert any("whole" in e and "already registered" in e for e in errs)
    assert broken[0] in plugin_errors()
    assert load_plugins() == errs  # idempotent: nothing loaded twice


def test_model_path_files_and_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                      cleanup: list[str]) -> None:
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "alpha.py").write_text(PLUGIN.format(cls="Alpha", name="path_alpha"))
    (folder / "syntax.py").write_text("def oops(:\n")
    (folder / "nothing.py").write_text("X = 1\n")
    single = tmp_path / "beta.py"
    single.write_text(PLUGIN.format(cls="Beta", name="path_beta"))
    monkeypatch.setenv("ESTUNE_MODEL_PATH", os.pathsep.join(
        [str(folder), str(single), str(tmp_path / "absent")]))
    cleanup += ["path_alpha", "path_beta"]
    errs = load_plugins()
    assert {"path_alpha", "path_beta"} <= set(model_names())
    assert get_model("path_beta").p.rate == 0.5
    assert any("syntax.py" in e and "SyntaxError" in e for e in errs)
    assert any("nothing.py" in e and "no Model subclass" in e for e in errs)
    assert any("absent" in e and "not a .py file or a folder" in e for e in errs)
    # the class pickles by reference to its module (workers load the same file)
    import pickle

    m = get_model("path_alpha")
    assert type(pickle.loads(pickle.dumps(m))) is type(m)


def test_cli_prints_plugin_errors_once_at_start_up(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("raise RuntimeError('plugin exploded')\n")
    env = {**os.environ, "ESTUNE_MODEL_PATH": str(bad), "ESTUNE_DATA_DIR": str(tmp_path / "d")}
    proc = subprocess.run([sys.executable, "-m", "estune.cli", "models", "list"], env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "plugin exploded" in ln]
    assert len(lines) == 1 and "bad.py" in lines[0] and "RuntimeError" in lines[0]
    assert "battery" in proc.stdout


def test_register_model_rules(cleanup: list[str]) -> None:
    from estune.models.battery import BatteryThevenin
    from estune.models.declarative import declare

    with pytest.raises(ValueError, match="'battery' is a built-in"):
        register_model(type("B2", (BatteryThevenin,), {}))
    with pytest.raises(TypeError, match="not a Model subclass"):
        register_model(int)  # type: ignore[arg-type]
    with pytest.raises(ImportError, match="nowhere_module"):
        register_model("nowhere_module:Thing")
    bad = type("Bad", (BatteryThevenin,), {"name": "Bad-Name"})
    with pytest.raises(ValueError, match="must match"):
        register_model(bad)
    cls = declare(EXAMPLE.read_text().replace("mass_spring", "reg_spring"))
    cleanup.append("reg_spring")
    assert register_model(cls) == "reg_spring"
    with pytest.raises(ValueError, match="already registered"):
        register_model(cls)
    assert register_model(cls, replace=True) == "reg_spring"
    with pytest.raises(ValueError, match="built-in"):
        unregister_model("battery")
    with pytest.raises(KeyError):
        model_class("no_such_model")


def test_a_broken_builtin_entry_raises_instead_of_disappearing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(models._REGISTRY, "typo_model", "estune.models.batery:BatteryThevenin")
    assert "typo_model" in model_names()  # listed, never hidden
    with pytest.raises(ImportError, match="estune.models.batery"):
        model_class("typo_model")
    monkeypatch.setitem(models._REGISTRY, "typo_class", "estune.models.battery:Batery")
    with pytest.raises(ImportError, match="Batery"):
        get_model("typo_class")


def test_register_estimator_and_a_broken_entry(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    from estune.estimators import ekf

    monkeypatch.setitem(estimators._REGISTRY, "typo_est", "estune.estimators.ekff")
    assert "typo_est" in estimators.estimator_names()
    with pytest.raises(ImportError, match="estune.estimators.ekff"):
        estimators.config_class("typo_est")
    with pytest.raises(ValueError, match="built-in"):
        estimators.register_estimator("ekf", ekf)
    with pytest.raises(TypeError, match="no Config"):
        estimators.register_estimator("plain", "estune.estimators.compiled")
    with pytest.raises(ImportError, match="no_such_estimator_module"):
        estimators.register_estimator("gone", "no_such_estimator_module")
    # a module with the contract: its Config's estimator literal is the name
    (tmp_path / "my_est_plugin.py").write_text(textwrap.dedent('''
        from typing import Literal
        from estune.estimators.base import KalmanConfig
        from estune.estimators import ekf

        class Config(KalmanConfig):
            estimator: Literal["my_ekf"] = "my_ekf"

        def run(model, dataset, config, x0=None):
            cfg = ekf.Config(**{**config.model_dump(), "estimator": "ekf"})
            return ekf.run(model, dataset, cfg, x0=x0)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        assert estimators.register_estimator("my_ekf", "my_est_plugin") == "my_ekf"
        cfg = estimators.parse_config({"estimator": "my_ekf", "P0": [1.0], "Q": [1.0],
                                       "R": [1.0]})
        assert type(cfg) is importlib.import_module("my_est_plugin").Config
        assert "my_ekf" in estimators.estimator_names()
    finally:
        estimators.unregister_estimator("my_ekf")
    assert "my_ekf" not in estimators.estimator_names()


def test_user_models_survive_a_restart_and_follow_the_files(tmp_path: Path) -> None:
    name = user_models.add_model(EXAMPLE.read_text())
    path = Path(os.environ["ESTUNE_DATA_DIR"]) / "models" / "mass_spring.yaml"
    assert name == "mass_spring" and path.read_text() == EXAMPLE.read_text()
    code = ("from estune.models import get_model, model_source; m = get_model('mass_spring');"
            f"print(model_source('mass_spring'), m.describe()['text'] == open({str(EXAMPLE)!r})"
            ".read())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=dict(os.environ), check=True).stdout.split()
    assert out == ["user", "True"]
    # another process removing the file is seen here without a restart
    subprocess.run([sys.executable, "-m", "estune.cli", "models", "remove", "mass_spring"],
                   capture_output=True, text=True, timeout=120, env=dict(os.environ),
                   check=True)
    assert "mass_spring" not in model_names()


def test_user_model_files_that_are_bad_or_collide_are_reported(tmp_path: Path) -> None:
    folder = user_models.models_dir()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "battery.yaml").write_text(EXAMPLE.read_text().replace("mass_spring", "battery"))
    (folder / "broken.yaml").write_text("name: broken\ntitle: [\n")
    (folder / "other.yaml").write_text(EXAMPLE.read_text())  # declares mass_spring
    assert "mass_spring" not in model_names() and model_source("battery") == "builtin"
    errs = plugin_errors()
    assert any("battery.yaml" in e and "taken by a built-in" in e for e in errs)
    assert any("broken.yaml" in e and "line" in e for e in errs)
    assert any("other.yaml" in e and "must be mass_spring.yaml" in e for e in errs)


def test_add_model_refuses_and_stores_nothing(tmp_path: Path) -> None:
    from estune.models.declarative import ModelFileError

    with pytest.raises(ValueError, match="'battery' is a built-in model"):
        user_models.add_model(EXAMPLE.read_text().replace("mass_spring", "battery"))
    with pytest.raises(ModelFileError, match="line 17: rhs.v"):
        user_models.add_model(EXAMPLE.read_text().replace("c*v", "c*w"))
    folder = user_models.models_dir()
    assert not folder.exists() or not any(folder.iterdir())  # nothing stored
    user_models.add_model(EXAMPLE.read_text())
    with pytest.raises(user_models.ModelExistsError):
        user_models.add_model(EXAMPLE.read_text())
    cls, errs = user_models.validate_model_text(EXAMPLE.read_text().replace("mass_spring",
                                                                            "battery"))
    assert cls is None and errs[0].field == "name" and errs[0].line == 1
    user_models.remove_model("mass_spring")
    with pytest.raises(KeyError):
        user_models.remove_model("mass_spring")
    with pytest.raises(ValueError, match="built-in"):
        user_models.remove_model("battery")
