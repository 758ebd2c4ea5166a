"""/api/models: the registered models (built-in, plugin, user) and user model files.

GET lists and describes; POST stores a declaration as a user model, POST /validate checks one
without storing it (the Models page calls it as you type), DELETE removes a user model. A bad
file is a 422 naming the line and field, and nothing is stored.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, Path, Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool

from ..deps import require_token
from ..errors import ApiError, not_found
from ..schemas import ModelInfo, ModelValidation, errors

router = APIRouter(prefix="/models", tags=["models"])

NAME = Path(pattern=r"^[A-Za-z0-9_.-]{1,80}$", max_length=80)
#: a model file is capped at 64 KiB by the parser; the body a little above (JSON escapes)
MAX_TEXT = 70_000


class ModelFileIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    text: str = Field(max_length=MAX_TEXT, description="the model file (YAML or JSON)")
    #: replace a user model of the same name
    overwrite: StrictBool = False


class ModelTextIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    text: str = Field(max_length=MAX_TEXT, description="the model file (YAML or JSON)")


def _describe(name: str) -> dict[str, Any]:
    from estune.models import get_model

    return _info(get_model(name))


def _info(model: Any) -> dict[str, Any]:
    """describe() plus what the Tune page offers for the model: estimators, objectives."""
    from estune.estimators import estimators_for
    from estune.tuning.catalogue import objectives_for

    info: dict[str, Any] = model.describe()
    info["estimators"] = estimators_for(model)
    info["objectives"] = objectives_for(model)
    return info


def _file_error(exc: Any) -> ApiError:
    field = f"text.{exc.field}" if exc.field else "text"
    return ApiError(422, f"text: {exc}", field=field)


@router.get("", response_model=list[ModelInfo])
def list_models() -> list[dict[str, Any]]:
    """Every registered model: built-in, plugin and user."""
    from estune.models import model_names

    return [_describe(n) for n in model_names()]


@router.post("", status_code=201, dependencies=[Depends(require_token)],
             response_model=ModelInfo, responses=errors(401, 409, 422))
def add_model(body: ModelFileIn) -> dict[str, Any]:
    """Store a model file as a user model (409: the name is a built-in or plugin model's, or a
    user model's without ``overwrite``)."""
    from estune.models.declarative import ModelFileError
    from estune.models.user_models import ModelExistsError
    from estune.models.user_models import add_model as store

    try:
        name = store(body.text, overwrite=body.overwrite)
    except ModelFileError as exc:
        raise _file_error(exc) from None
    except ModelExistsError as exc:
        raise ApiError(409, str(exc), field="name") from None
    except ValueError as exc:  # a built-in's or plugin's name
        raise ApiError(409, str(exc), field="name") from None
    return _describe(name)


@router.post("/validate", dependencies=[Depends(require_token)],
             response_model=ModelValidation, responses=errors(401, 422))
def validate_model(body: ModelTextIn) -> dict[str, Any]:
    """Check a model file; nothing is stored."""
    from estune.models.user_models import validate_model_text

    cls, errs = validate_model_text(body.text)
    return {"ok": cls is not None, "errors": [e.to_dict() for e in errs],
            "model": _info(cls()) if cls is not None else None}


@router.get("/{name}", response_model=ModelInfo, responses=errors(404, 422))
def get_model_info(name: str = NAME) -> dict[str, Any]:
    from estune.models import model_names

    if name not in model_names():
        raise not_found("model", name)
    return _describe(name)


@router.delete("/{name}", status_code=204, dependencies=[Depends(require_token)],
               response_class=Response, responses=errors(401, 404, 409, 422))
def delete_model(name: str = NAME) -> Response:
    """Remove a user model (409 for a built-in or plugin model)."""
    from estune.models import model_names, model_source
    from estune.models.user_models import remove_model

    if name not in model_names():
        raise not_found("model", name)
    if model_source(name) != "user":
        kind = "built-in" if model_source(name) == "builtin" else model_source(name)
        raise ApiError(409, f"name: {name!r} is a {kind} model; only user models can be "
                       "deleted", field="name")
    try:
        remove_model(name)
    except KeyError:
        raise not_found("model", name) from None
    return Response(status_code=204)
