"""Fixtures shared by the service tests (api, store, jobs): an isolated app per test and a
small simulated battery dataset stored in the test's data directory."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]

EKF_BATTERY = {"estimator": "ekf", "P0": [1e-4, 1e-2, 1e-4, 1e-4, 100.0],
               "Q": [1e-10] * 5, "R": [1e-6], "jit": False}


def make_settings(tmp_path: Path, **over: Any) -> Any:
    from estune.settings import Settings

    data = tmp_path / "estune-data"
    os.environ["ESTUNE_DATA_DIR"] = str(data)  # the datasets registry reads it directly
    return Settings(data_dir=data, frontend_dist=tmp_path / "no-frontend", **over)


def battery_dataset(name: str = "battery-test", samples: int = 600) -> Any:
    """A short simulated Thevenin-cell record saved in the registry."""
    from estune.data.registry import save_dataset
    from estune.data.simulate import simulate

    ds = simulate("battery-soc", seed=1, duration=(samples - 1) * 10.0)
    ds.name = name
    save_dataset(ds, overwrite=True)
    return ds


def wait_final(client: Any, job_id: str, limit_s: float = 240) -> dict[str, Any]:
    """Poll GET /api/jobs/{job_id} until the job is succeeded, failed or cancelled; its JSON."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job  # type: ignore[no-any-return]
        time.sleep(0.3)
    raise AssertionError(f"job {job_id} did not finish within {limit_s} s")


@pytest.fixture
def settings(tmp_path: Path) -> Any:
    return make_settings(tmp_path)


@pytest.fixture
def client(settings: Any) -> Iterator[Any]:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def store_url(request: Any) -> Iterator[str | None]:
    """None (SQLite in the data dir) or a fresh schema on ESTUNE_TEST_POSTGRES_URL."""
    if request.param == "sqlite":
        yield None
        return
    pg = os.environ.get("ESTUNE_TEST_POSTGRES_URL")
    if not pg:
        pytest.skip("ESTUNE_TEST_POSTGRES_URL not set (.ci/run starts a PostgreSQL server)")
    import uuid

    from sqlalchemy import create_engine, text

    schema = "t_" + uuid.uuid4().hex[:10]
    admin = create_engine(pg)
    with admin.begin() as c:
        c.execute(text(f"CREATE SCHEMA {schema}"))
    sep = "&" if "?" in pg else "?"
    yield f"{pg}{sep}options=-csearch_path%3D{schema}"
    with admin.begin() as c:
        c.execute(text(f"DROP SCHEMA {schema} CASCADE"))
    admin.dispose()
