"""Issue 13's acceptance on the command line: a system the package has never seen (two tanks,
declared in a 26-line model file) and a CSV with its own column names, order, time unit and a
carried parameter go to EKF, UKF and MHE estimates and an auto-tuned UKF through the
`estune` console script alone, with the files of docs/own-system.md.

The record is made by docs/examples/own-system/make_tanks_csv.py with NumPy only (ten RK4
steps per sample, not estune's model), so the test also checks the declared equations.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "docs" / "examples" / "own-system"
ESTUNE = Path(sys.executable).with_name("estune")
NOISE_STD = 0.002  # the level sensors' noise in make_tanks_csv.py
A2_END = 1.5e-4  # outlet area of tank 2 after the clog


def _make_csv_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("make_tanks_csv", EXAMPLE / "make_tanks_csv.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _estune(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    res = subprocess.run([str(ESTUNE), *args], env=env, cwd=EXAMPLE, capture_output=True,
                         text=True, timeout=600, check=False)
    assert res.returncode == 0, f"estune {' '.join(args)}: {res.stdout[-2000:]}{res.stderr[-2000:]}"
    return res


@pytest.fixture()
def env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "ESTUNE_DATA_DIR": str(tmp_path / "data")}


def test_shipped_csv_is_what_its_script_writes(tmp_path: Path) -> None:
    out = tmp_path / "tanks.csv"
    _make_csv_module().write(str(out))
    assert out.read_bytes() == (EXAMPLE / "tanks.csv").read_bytes()


def _armse(doc: dict, label: str, var: str) -> float:
    rows = [r for r in doc["summary"]
            if r["label"] == label and r["variable"] == var and r["metric"] == "armse"]
    assert len(rows) == 1, (label, var)
    return float(rows[0]["mean"])


def test_model_file_and_csv_to_estimates_and_tuning(env: dict[str, str], tmp_path: Path) -> None:
    assert len((EXAMPLE / "two_tank.yaml").read_text().splitlines()) <= 40
    _estune(env, "models", "add", "two_tank.yaml")
    _estune(env, "datasets", "import", "tanks.csv", "--name", "tanks", "--format", "csv",
            "--mapping", "tanks-mapping.json")
    info = _estune(env, "datasets", "info", "tanks").stdout
    assert "A1 = 0.04" in info and "q [m^3/s]" in info

    out = tmp_path / "estimate"
    _estune(env, "run", "tanks-estimate.yaml", "--out", str(out))
    doc = json.loads((out / "results.json").read_text())
    assert doc["schema_version"] == 2
    assert all(r["status"] == "ok" for r in doc["runs"])
    for label in ("EKF", "UKF", "MHE"):
        # the clogged outlet is found to 2 % from a start 33 % off, levels well inside the noise
        assert _armse(doc, label, "a2") < 0.02 * A2_END, label
        assert _armse(doc, label, "h2") < 0.25 * NOISE_STD, label
        assert _armse(doc, label, "h1") < 0.25 * NOISE_STD, label

    tuned = tmp_path / "tune"
    _estune(env, "tune", "tanks-tune.yaml", "--trials", "12", "--out", str(tuned))
    tdoc = json.loads((tuned / "results.json").read_text())
    assert len([t for t in tdoc["trials"] if t.get("state") == "COMPLETE"]) == 12
    by = {(c["label"], c["set"]): c for c in tdoc["comparison"]}
    hand, auto = by[("UKF hand", "tuning")], by[("UKF auto-tuned", "tuning")]
    assert hand["error"] is None and auto["error"] is None
    # trial 0 is the hand tuning, so the best of the study is at least as good
    assert auto["score"] <= hand["score"]
    assert set(auto["config"]) >= {"P0", "Q", "R"}


def test_carried_parameter_matters(env: dict[str, str], tmp_path: Path) -> None:
    """Without the CSV's A1 the same job estimates the outlet worse: the carried value is used."""
    mapping = json.loads((EXAMPLE / "tanks-mapping.json").read_text())
    del mapping["model_params"]
    (tmp_path / "plain.json").write_text(json.dumps(mapping))
    job = (EXAMPLE / "tanks-estimate.yaml").read_text().replace("{name: tanks}",
                                                                "{name: tanks-plain}")
    (tmp_path / "plain.yaml").write_text(job)
    _estune(env, "models", "add", "two_tank.yaml")
    _estune(env, "datasets", "import", "tanks.csv", "--name", "tanks", "--format", "csv",
            "--mapping", "tanks-mapping.json")
    _estune(env, "datasets", "import", "tanks.csv", "--name", "tanks-plain", "--format", "csv",
            "--mapping", str(tmp_path / "plain.json"))
    _estune(env, "run", "tanks-estimate.yaml", "--out", str(tmp_path / "carried"))
    _estune(env, "run", str(tmp_path / "plain.yaml"), "--out", str(tmp_path / "plain"))
    carried = json.loads((tmp_path / "carried" / "results.json").read_text())
    plain = json.loads((tmp_path / "plain" / "results.json").read_text())
    assert _armse(plain, "EKF", "a2") > 2 * _armse(carried, "EKF", "a2")
