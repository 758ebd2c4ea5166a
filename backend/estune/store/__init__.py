"""Durable store: SQLAlchemy tables with Alembic migrations, and the artifact folder."""

from .artifacts import ArtifactError, ArtifactStore
from .db import Database, make_engine, migrate

__all__ = ["ArtifactError", "ArtifactStore", "Database", "make_engine", "migrate"]
