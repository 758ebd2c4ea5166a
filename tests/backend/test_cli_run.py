"""``estune run``: a tiny job end to end, and a bad job file exits 2 with one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import _runner_fakes as fakes
import pytest
import yaml
from estune.experiments.cli import app
from typer.testing import CliRunner

REPO = Path(__file__).resolve().parents[2]


def test_run_tiny_job_end_to_end(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fakes.install(monkeypatch)
    job = tmp_path / "tiny.yaml"
    job.write_text(yaml.safe_dump(fakes.job_dict()))
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(job), "--out", str(out), "--quick"])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "results.json").read_text())
    assert {"job", "runs", "summary"} <= set(doc)
    assert len(doc["runs"]) == 2 * 2 * 2  # quick: 2 realisations
    assert all(r["status"] == "ok" for r in doc["runs"])
    assert (out / "report.md").is_file()
    assert "armse" in res.output  # the results table


def test_failed_runs_exit_1(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fakes.install(monkeypatch)
    d = fakes.job_dict(published=[])
    d["estimators"] = [{"estimator": "kf", "config": {"P0": [1.0], "Q": [0.0], "R": [1.0],
                                                       "explode": True}}]
    job = tmp_path / "boom.yaml"
    job.write_text(yaml.safe_dump(d))
    res = CliRunner().invoke(app, ["run", str(job), "--out", str(tmp_path / "o"), "--quick"])
    assert res.exit_code == 1
    assert "boom" in res.output


@pytest.mark.parametrize("text, fragment", [
    ("job: x\nmodel: {name: nomodel}\ndataset: {simulate: ev-friction}\n",
     "model.name: unknown model 'nomodel'"),
    ("job: x\nmodel: [unclosed\n", "invalid YAML"),
])
def test_bad_job_file_exits_2_with_one_line(tmp_path: Path, text: str, fragment: str) -> None:
    job = tmp_path / "bad.yaml"
    job.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "estune.cli", "run", str(job), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, cwd=REPO,
                          timeout=120, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert fragment in lines[0] and "Traceback" not in proc.stderr


def test_real_battery_job_quick(tmp_path: Path) -> None:
    """The committed battery job with the real compiled EKF, reduced by its quick: section."""
    out = tmp_path / "bat"
    res = CliRunner().invoke(app, ["run", str(REPO / "jobs" / "battery-soc-sim.yaml"),
                                   "--out", str(out), "--quick"])
    if res.exit_code == 2 and "is not available" in res.output:
        pytest.skip(res.output)
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "results.json").read_text())
    from estune.experiments.runner import expand, load_job

    expected = len(expand(load_job(REPO / "jobs" / "battery-soc-sim.yaml").quick_version()))
    assert [r["status"] for r in doc["runs"]] == ["ok"] * expected
    soc = {r["label"]: r for r in doc["summary"] if r["variable"] == "SOC"
           and r["metric"] == "r2" and r["estimator"] == "ekf"}
    # both EKF tunings track the state of charge; the published value sits beside ours
    assert len(soc) == 2 and all(r["mean"] > 0.99 for r in soc.values())
    assert soc["EKF thesis"]["published"] == 0.9993
    assert "Table 9.2" in (out / "report.md").read_text()


def test_reproduce_writes_results_and_index(monkeypatch: pytest.MonkeyPatch,
                                            tmp_path: Path) -> None:
    from estune.experiments import reproduce

    fakes.install(monkeypatch)
    job = tmp_path / "tiny.yaml"
    job.write_text(yaml.safe_dump(fakes.job_dict()))
    out = tmp_path / "results"
    (out / "some-analysis").mkdir(parents=True)
    (out / "some-analysis" / "README.md").write_text("# notes\n")
    assert reproduce.main([str(job), "--out", str(out), "--quick"]) == 0
    doc = json.loads((out / "tiny" / "results.json").read_text())
    assert doc["wall_s"] > 0 and len(doc["runs"]) == 8
    index = (out / "README.md").read_text()
    assert "| tiny | T0 | 8 | 0 |" in index
    assert "[tiny/report.md](tiny/report.md)" in index
    assert "- [some-analysis](some-analysis/README.md)" in index
    assert "--quick" in (out / "tiny" / "report.md").read_text()


def test_reproduce_goes_on_after_a_job_that_cannot_run(monkeypatch: pytest.MonkeyPatch,
                                                       tmp_path: Path) -> None:
    """A reproduction whose real data is absent is reported (exit 2), the others still run."""
    from estune.experiments import reproduce

    fakes.install(monkeypatch)
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("ESTUNE_SHARED_DATASETS", str(tmp_path / "no-shared-data"))
    job = tmp_path / "tiny.yaml"
    job.write_text(yaml.safe_dump(fakes.job_dict()))
    real = reproduce.repo_root() / "jobs" / "battery-nnmhe-rw.yaml"
    out = tmp_path / "results"
    assert reproduce.main([str(real), str(job), "--out", str(out), "--quick"]) == 2
    assert (out / "tiny" / "results.json").is_file()
    assert not (out / "battery-nnmhe-rw" / "results.json").exists()
