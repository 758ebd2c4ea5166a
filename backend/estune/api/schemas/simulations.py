"""Answer of POST /api/simulations: the dataset detail of GET /api/datasets/{name}."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .catalog import DatasetDetail


class SimulationOut(DatasetDetail):
    """A simulated dataset with its preview; ``source`` is ``imported`` once stored
    (``save_as``), ``simulated`` for a preview that was not stored."""

    source: Literal["bundled", "imported", "simulated"]  # type: ignore[assignment]
    saved_as: str | None = Field(default=None, description="the dataset name it is stored as")
