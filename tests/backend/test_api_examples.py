"""GET /api/examples/jobs: the repository's job files for the dashboard."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from service_fixtures import *


def test_lists_the_repository_job_files_with_their_tunings(client: Any) -> None:
    from estune.data.registry import repo_root

    files = sorted(p.stem for p in (repo_root() / "jobs").glob("*.yaml"))
    if not files:
        pytest.skip("no job files in jobs/")
    rows = client.get("/api/examples/jobs").json()
    assert [r["name"] for r in rows] == files
    for r in rows:
        assert "error" not in r, r.get("error")
        assert r["text"] == (repo_root() / r["file"]).read_text()
    battery = next((r for r in rows if r["name"] == "battery-soc-sim"), None)
    if battery is not None:
        ekf = next(e for e in battery["estimators"] if e["estimator"] == "ekf")
        assert ekf["config"]["R"] == [1.0e-3]
        assert battery["model"] == "battery"
        # the parsed file too, so the dashboard can submit a variant of it as a job
        assert battery["spec"]["job"] == "battery-soc-sim"


def test_a_broken_file_is_reported_not_raised(client: Any, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "jobs").mkdir()
    (tmp_path / "jobs" / "good.yaml").write_text(
        "job: good\nmodel: {name: battery}\nestimators:\n  - estimator: ekf\n    config: {R: [1]}\n")
    (tmp_path / "jobs" / "bad.yaml").write_text("job: [unclosed\n")
    monkeypatch.setenv("ESTUNE_REPO_ROOT", str(tmp_path))
    rows = client.get("/api/examples/jobs").json()
    assert [r["name"] for r in rows] == ["bad", "good"]
    assert rows[0]["error"].startswith("file: cannot read bad.yaml")
    assert rows[1]["estimators"] == [{"estimator": "ekf", "label": "ekf", "config": {"R": [1]}}]
    assert rows[1]["model"] == "battery"
