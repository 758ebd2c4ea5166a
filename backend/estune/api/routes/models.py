"""GET /api/models: the registered models with states, inputs, outputs and parameters."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from ..errors import not_found
from ..schemas import ModelInfo, errors

router = APIRouter(prefix="/models", tags=["models"])

NAME = Path(pattern=r"^[A-Za-z0-9_.-]{1,80}$", max_length=80)


def _describe(name: str) -> dict[str, Any]:
    from estune.models import get_model

    info = get_model(name).describe()
    return info  # type: ignore[no-any-return]


@router.get("", response_model=list[ModelInfo])
def list_models() -> list[dict[str, Any]]:
    """Every registered model (those whose module imports)."""
    from estune.models import model_names

    return [_describe(n) for n in model_names()]


@router.get("/{name}", response_model=ModelInfo, responses=errors(404, 422))
def get_model_info(name: str = NAME) -> dict[str, Any]:
    from estune.models import model_names

    if name not in model_names():
        raise not_found("model", name)
    return _describe(name)
