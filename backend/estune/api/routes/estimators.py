"""GET /api/estimators: the registered estimators, each with the JSON schema of its config
(the dashboard builds its tuning forms from it)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from ..errors import not_found

router = APIRouter(prefix="/estimators", tags=["estimators"])


@router.get("")
def list_estimators() -> list[dict[str, Any]]:
    """Name, whether it answers quick runs, its doc string and its config schema."""
    from estune.estimators import describe, estimator_names

    return [describe(n) for n in estimator_names()]


@router.get("/{name}")
def get_estimator(name: str = Path(pattern=r"^[a-z0-9_]{1,40}$")) -> dict[str, Any]:
    from estune.estimators import describe, estimator_names

    if name not in estimator_names():
        raise not_found("estimator", name)
    return describe(name)
