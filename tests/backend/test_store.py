"""The store: migrations produce exactly the declared tables, SQLite runs in WAL mode,
artifacts are written atomically and never outside their root. With
ESTUNE_TEST_POSTGRES_URL set, the database tests also run against PostgreSQL."""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any

import pytest
from estune.store import ArtifactError, ArtifactStore, Database
from sqlalchemy import text

PG = os.environ.get("ESTUNE_TEST_POSTGRES_URL")



@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db(request: Any, tmp_path: Path) -> Any:
    if request.param == "sqlite":
        d = Database(f"sqlite:///{tmp_path / 'store.db'}")
        yield d
        d.dispose()
        return
    if not PG:
        pytest.skip("ESTUNE_TEST_POSTGRES_URL not set (.ci/run starts a PostgreSQL server)")
    schema = "t_" + uuid.uuid4().hex[:10]
    from sqlalchemy import create_engine

    admin = create_engine(PG)
    with admin.begin() as c:
        c.execute(text(f"CREATE SCHEMA {schema}"))
    sep = "&" if "?" in PG else "?"
    d = Database(f"{PG}{sep}options=-csearch_path%3D{schema}")
    yield d
    d.dispose()
    with admin.begin() as c:
        c.execute(text(f"DROP SCHEMA {schema} CASCADE"))
    admin.dispose()


def test_migrations_match_the_declared_tables(db: Any) -> None:
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from estune.store.tables import Base

    with db.engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == []


def test_migrate_twice_is_a_no_op(db: Any) -> None:
    from estune.store.db import migrate

    migrate(db.engine)
    with db.engine.connect() as c:
        assert c.execute(text("select version_num from alembic_version")).scalar() == "0001"


def test_schema_head_constant_is_the_newest_migration(db: Any) -> None:
    from alembic.config import Config
    from alembic.script import ScriptDirectory
    from estune.store.db import MIGRATIONS, SCHEMA_HEAD, schema_version

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    assert ScriptDirectory.from_config(cfg).get_current_head() == SCHEMA_HEAD
    assert schema_version(db.engine) == SCHEMA_HEAD


def test_sqlite_uses_wal(tmp_path: Path) -> None:
    d = Database(f"sqlite:///{tmp_path / 'x' / 'wal.db'}")
    with d.engine.connect() as c:
        assert c.execute(text("pragma journal_mode")).scalar() == "wal"
    d.dispose()


def test_job_and_runs_round_trip_and_unique_run_ids(db: Any) -> None:
    from estune.store.tables import Job, Run
    from sqlalchemy.exc import IntegrityError

    with db.session() as s:
        s.add(Job(id="j1", name="demo", spec={"job": "demo", "noise": [0.0, 0.01]},
                  time_limit_s=60.0, software_version="0.1.0"))
        s.add(Run(id="j1:r1", job_id="j1", run_id="r1", config={"Q": [1e-8, 2e-8]}))
    with db.session() as s:
        job = s.get(Job, "j1")
        assert job is not None and job.spec["noise"] == [0.0, 0.01]
        assert job.created_at is not None and job.status == "queued"
        assert s.get(Run, "j1:r1").config == {"Q": [1e-8, 2e-8]}
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Run(id="j1:r1-again", job_id="j1", run_id="r1"))
    with db.session() as s:  # the failed transaction left nothing behind
        assert s.get(Run, "j1:r1-again") is None


def test_artifacts_are_atomic_and_confined(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path / "art")
    rel = store.write_bytes("runs/abc/trace.bin", b"123")
    assert store.path(rel).read_bytes() == b"123"

    def failing(tmp: Path) -> None:
        tmp.write_bytes(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        store.write_with("runs/abc/other.bin", failing)
    folder = store.path("runs/abc")
    assert sorted(p.name for p in folder.iterdir()) == ["trace.bin"]  # no temp file left
    for bad in ("../x", "/etc/passwd", "runs/../../x", "", "runs/.hidden"):
        with pytest.raises(ArtifactError):
            store.path(bad)
