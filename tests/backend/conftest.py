"""Shared fixtures. Real data lives in ../shared/datasets beside the checkout; tests that need
it skip with a clear reason when it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED_DATASETS = Path(os.environ.get("ESTUNE_SHARED_DATASETS", REPO.parent / "shared" / "datasets"))


@pytest.fixture(autouse=True)
def _isolated_data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test gets its own ESTUNE_DATA_DIR, so no test touches the user's data."""
    monkeypatch.setenv("ESTUNE_DATA_DIR", str(tmp_path / "estune-data"))


@pytest.fixture
def shared_datasets() -> Path:
    if not SHARED_DATASETS.is_dir():
        pytest.skip(f"real datasets not present at {SHARED_DATASETS}")
    return SHARED_DATASETS
