"""GET /api/estimators: the registered estimators, each with the JSON schema of its config
(the dashboard builds its tuning forms from it) and whether it has a C export path."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from ..errors import not_found
from ..schemas import EstimatorInfo, errors

router = APIRouter(prefix="/estimators", tags=["estimators"])


def _entry(name: str) -> dict[str, Any]:
    """describe() plus ``exportable`` (``POST /api/exports`` has a C export path for this
    estimator, for some config) and ``export_reason`` (why not, or why not with the default
    config, e.g. an MHE solver without one), so the dashboard can disable its button up front."""
    from estune.estimators import describe
    from estune.export.source import NotExportableError, check_exportable

    row = describe(name)
    try:
        check_exportable(name)
        row.update(exportable=True, export_reason=None)
    except NotExportableError as exc:
        field, _, reason = str(exc).partition(": ")
        # only a complaint about the estimator itself means no config of it exports
        row.update(exportable=field != "config.estimator", export_reason=reason or str(exc))
    return row


@router.get("", response_model=list[EstimatorInfo])
def list_estimators() -> list[dict[str, Any]]:
    """Name, whether it answers quick runs, its doc string, its config schema and whether
    ``POST /api/exports`` can export it (``exportable``, ``export_reason``)."""
    from estune.estimators import estimator_names

    return [_entry(n) for n in estimator_names()]


@router.get("/{name}", response_model=EstimatorInfo, responses=errors(404, 422))
def get_estimator(name: str = Path(pattern=r"^[a-z0-9_]{1,40}$")) -> dict[str, Any]:
    from estune.estimators import estimator_names

    if name not in estimator_names():
        raise not_found("estimator", name)
    return _entry(name)
