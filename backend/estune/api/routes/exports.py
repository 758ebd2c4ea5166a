"""/api/exports: a tuned estimator (stored tuning, stored run, stored NNMHE job or inline
tuning) as a zip of portable C99 code or of an ONNX network (``estune.export``)."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Depends, Response
from pydantic import BaseModel, ConfigDict, Field

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..schemas import ApiModel, errors

router = APIRouter(prefix="/exports", tags=["exports"])


class InlineTuning(BaseModel):
    model_config = ConfigDict(extra="forbid")

    #: a model name or {name, params, Ts, substeps}
    model: str | dict[str, Any]
    dataset: str | None = Field(default=None, pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$")
    #: estimator config; its ``estimator`` field selects the class
    config: dict[str, Any]
    model_params: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None


class ExportIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    #: id or name of a stored tuning, a stored run id or a stored nnmhe job id (give this or
    #: ``tuning``)
    source: str | None = Field(default=None, max_length=200)
    #: the network of a stored nnmhe job (``n10``, ``NNMHE 10 neurons``)
    label: str | None = Field(default=None, max_length=200)
    tuning: InlineTuning | None = None
    #: the tuning dataset, overriding the source's
    dataset: str | None = Field(default=None, pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$")
    #: ``c``: EKF, UKF, NNMHE, MHE with solver gn; ``onnx``: NNMHE (the network)
    target: Literal["c", "onnx"] = "c"
    #: build once on the server to put code size, stack use and step time in the README
    measure: bool = False


@router.post("", dependencies=[Depends(require_token)], response_class=Response,
             responses={200: {"content": {"application/zip": {}},
                              "description": "the export as a zip archive"},
                        **errors(400, 401, 404, 422)})
def create_export(body: ExportIn, svc: Service = Depends(service)) -> Response:
    """Export a tuned estimator in a zip: ``target: c`` writes C99 (header, wrapper,
    CasADi-generated step, Makefile, example, manifest, README) for EKF, UKF, NNMHE (weights,
    normalisation and information-vector ring buffer included) and MHE with ``solver: gn``;
    ``target: onnx`` writes the NNMHE network as ONNX (normalisation folded in) with its
    manifest. Anything else (MHE with ipopt/sqp or process_weight, LS/RLS, ONNX of a Kalman
    filter) is 422 with the field and the reason; ``estune.export.check_exportable`` is the
    rule."""
    from estune.api.export_sources import from_store
    from estune.export.source import (
        ExportError,
        NotExportableError,
        SourceNotFoundError,
        from_dict,
    )
    from estune.export.targets import archive_name, export_zip

    if (body.source is None) == (body.tuning is None):
        raise ApiError(422, "source: give exactly one of source (stored tuning or run) and "
                       "tuning (inline)", field="source")
    try:
        if body.tuning is not None:
            req = from_dict(body.tuning.model_dump(exclude_none=True), "request")
        else:
            assert body.source is not None
            req = from_store(body.source, db=svc.db, label=body.label,
                             artifacts_dir=svc.settings.artifacts_dir)
        if body.dataset is not None:
            req.dataset = body.dataset
        data, manifest = export_zip(req, measure=body.measure, target=body.target)
    except SourceNotFoundError as exc:
        raise ApiError(404, str(exc), field="source") from None
    except NotExportableError as exc:
        msg = str(exc)
        raise ApiError(422, msg, field=msg.split(":", 1)[0]) from None
    except ExportError as exc:
        msg = str(exc)
        raise ApiError(400, msg, field=msg.split(":", 1)[0]) from None
    name = f"{archive_name(manifest)}.zip"
    return Response(data, media_type="application/zip",
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})


class ExportCheckIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    #: the estimator config (its ``estimator`` field selects the class)
    config: dict[str, Any]
    target: Literal["c", "onnx"] = "c"


class ExportCheck(ApiModel):
    exportable: bool
    target: str
    #: the field that blocks the export (``config.estimator``, ``config.solver``, ...)
    field: str | None = None
    #: one line saying why not
    reason: str | None = None
    #: estimators each target has an export path for (MHE: only ``solver: gn``)
    targets: dict[str, list[str]]


@router.post("/check", response_model=ExportCheck, responses=errors(422))
def check_export(body: ExportCheckIn) -> ExportCheck:
    """Whether ``POST /api/exports`` would export this config to ``target`` (the rule of
    ``estune.export.check_exportable``; the dashboard's export buttons ask it), without
    building anything. Source and dataset problems are only found by the export itself."""
    from estune.export.source import NotExportableError, check_exportable
    from estune.export.source import targets as declared_targets

    targets = declared_targets()
    try:
        check_exportable(str(body.config.get("estimator", "")), body.config, body.target)
    except NotExportableError as exc:
        msg = str(exc)
        return ExportCheck(exportable=False, target=body.target, field=msg.split(":", 1)[0],
                           reason=msg, targets=targets)
    return ExportCheck(exportable=True, target=body.target, targets=targets)
