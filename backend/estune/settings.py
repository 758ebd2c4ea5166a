"""Service settings, read from the environment (prefix ``ESTUNE_``).

Only the service (api, store, execution) reads these; the library never does.
"""

from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from estune.data.registry import default_data_dir


def _repo_frontend_dist() -> Path:
    # make run exports ESTUNE_REPO_ROOT; an editable install also finds the checkout from here
    root = os.environ.get("ESTUNE_REPO_ROOT")
    base = Path(root) if root else Path(__file__).resolve().parents[2]
    return base / "frontend" / "dist"


class Settings(BaseSettings):
    """Everything the service can be told from outside. Limits keep one request from
    occupying the machine; each is named after what it bounds."""

    model_config = SettingsConfigDict(env_prefix="ESTUNE_", extra="ignore")

    data_dir: Path = Field(default_factory=default_data_dir)
    #: SQLAlchemy URL; None = SQLite (WAL) at DATA_DIR/estune.db
    database_url: str | None = None
    #: tcp://host:port of a Dask scheduler; None = the local process pool
    dask_address: str | None = None
    #: bearer token required by write endpoints when set (and to bind a non-loopback host)
    api_token: SecretStr | None = None
    #: what the token protects: ``writes`` (default on a loopback bind) or ``all`` (reads and
    #: the job WebSocket too; ``estune serve`` defaults to it on any other bind). None = writes
    #: here, chosen by the bind address in ``estune serve`` (docs/security.md)
    auth: Literal["writes", "all"] | None = None
    #: comma-separated origins allowed by CORS; empty = closed
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)
    frontend_dist: Path = Field(default_factory=_repo_frontend_dist)
    #: Host header values accepted (DNS-rebinding protection); empty = any. ``estune serve``
    #: on a loopback address fills in the loopback names when this is empty.
    allowed_hosts: Annotated[list[str], NoDecode] = Field(default_factory=list)

    # ---- limits ------------------------------------------------------------------------------
    max_upload_bytes: int = Field(default=50 * 1024 * 1024, gt=0)
    #: bytes an upload may expand to (compressed files, MAT variables) and the float64 size a
    #: dataset may have; checked before the data are parsed (data/limits.py)
    max_expanded_bytes: int = Field(default=128 * 1024 * 1024, gt=0)
    #: samples (rows of the uniform grid) an imported dataset may have, checked from the time
    #: span and step before the grid is allocated
    max_dataset_samples: int = Field(default=5_000_000, gt=1)
    max_job_bytes: int = Field(default=1024 * 1024, gt=0)
    max_runs_per_job: int = Field(default=5000, gt=0)
    max_monte_carlo: int = Field(default=1000, gt=0)
    #: samples one run of a job may process (a job's ``limits.max_samples`` cannot go higher)
    max_job_samples: int = Field(default=2_000_000, gt=1)
    max_horizon: int = Field(default=500, gt=0)
    #: samples a quick (synchronous) run may process
    max_quick_samples: int = Field(default=200_000, gt=0)
    max_trace_width: int = Field(default=10_000, gt=0)

    # ---- execution ---------------------------------------------------------------------------
    #: local worker processes; 0 = one per CPU minus one (at least one)
    workers: int = Field(default=0, ge=0)
    #: attempts per run after a worker is lost (killed, crashed) before it is marked failed
    run_attempts: int = Field(default=3, ge=1)
    #: wall-clock limit of a job unless the job file sets a smaller one [s]
    job_time_limit_s: float = Field(default=6 * 3600.0, gt=0)

    @field_validator("cors_origins", "allowed_hosts", mode="before")
    @classmethod
    def _split_origins(cls, v: Any) -> Any:
        if isinstance(v, str):
            return [o.strip() for o in v.split(",") if o.strip()]
        return v

    @field_validator("database_url")
    @classmethod
    def _empty_is_none(cls, v: str | None) -> str | None:
        return v or None

    @cached_property
    def db_url(self) -> str:
        """The effective database URL."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'estune.db').as_posix()}"

    @property
    def artifacts_dir(self) -> Path:
        return self.data_dir / "artifacts"

    @property
    def worker_count(self) -> int:
        return self.workers or max(1, (os.cpu_count() or 2) - 1)

    def token(self) -> str | None:
        return self.api_token.get_secret_value() if self.api_token else None


def get_settings() -> Settings:
    """Fresh settings from the current environment."""
    return Settings()
