"""/api/examples/jobs: the repository's job files (``jobs/*.yaml``), read-only. The dashboard's
Jobs page offers them for submission and the Tune page turns each estimator entry into a preset
(the thesis's published tunings live in these files, nowhere else)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter

from estune.serialize import jsonable

from ..schemas import ExampleJob

router = APIRouter(prefix="/examples", tags=["examples"])

#: job files are small; anything larger is not one of ours
MAX_JOB_FILE_BYTES = 256 * 1024


def jobs_dir() -> Path:
    from estune.data.registry import repo_root

    return repo_root() / "jobs"


def _estimators(raw: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for e in raw.get("estimators") or []:
        if isinstance(e, dict) and isinstance(e.get("estimator"), str):
            out.append({"estimator": e["estimator"], "label": e.get("label") or e["estimator"],
                        "config": e.get("config") or {}})
    return out


def example_job(path: Path) -> dict[str, Any]:
    """One job file: its text and the fields the dashboard shows (parse errors are reported in
    ``error``, never raised: one broken file must not hide the others)."""
    from estune.yamlio import load

    row: dict[str, Any] = {"name": path.stem, "file": f"jobs/{path.name}"}
    try:
        if path.stat().st_size > MAX_JOB_FILE_BYTES:
            raise ValueError(f"over {MAX_JOB_FILE_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
        raw = load(text, path.name)
        if not isinstance(raw, dict):
            raise ValueError("not a mapping")
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # YamlError is a ValueError
        row["error"] = f"file: cannot read {path.name}: {exc}"
        return row
    model = raw.get("model")
    row.update({"job": raw.get("job"), "title": raw.get("title") or "",
                "reproduces": raw.get("reproduces") or [],
                "model": model.get("name") if isinstance(model, dict) else model,
                "estimators": _estimators(raw), "realisations": raw.get("realisations"),
                "text": text, "spec": jsonable(raw)})
    return row


@router.get("/jobs", response_model=list[ExampleJob], response_model_exclude_unset=True)
def list_example_jobs() -> list[dict[str, Any]]:
    """Every ``jobs/*.yaml`` of the checkout, sorted by name, with its YAML text."""
    d = jobs_dir()
    paths = sorted(d.glob("*.yaml"), key=lambda p: p.stem) if d.is_dir() else []
    return [example_job(p) for p in paths]
