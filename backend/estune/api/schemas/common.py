"""Pieces every response model shares: the error body, timestamps, numeric series."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field


def _open_schema(schema: dict[str, Any]) -> None:
    # JSON Schema allows unknown keys by default; an explicit "additionalProperties: true"
    # would only give every generated TypeScript type an index signature of `unknown`
    schema.pop("additionalProperties", None)


class ApiModel(BaseModel):
    """Base of the response models. Unknown keys are kept (``extra="allow"``) so a field a
    route adds is never silently dropped from a response; the tests check that every key a
    sampled route really returns is declared."""

    model_config = ConfigDict(extra="allow", json_schema_extra=_open_schema)


def as_utc(dt: datetime) -> datetime:
    """A stored datetime as an aware UTC one: SQLite hands back naive UTC datetimes,
    PostgreSQL aware ones; answers use one form (``...Z`` in JSON)."""
    return dt.replace(tzinfo=UTC) if dt.tzinfo is None else dt.astimezone(UTC)


#: an ISO 8601 UTC timestamp (``2026-01-02T03:04:05.123456Z``)
Timestamp = Annotated[datetime, AfterValidator(as_utc)]

#: a downsampled numeric series; NaN/Inf are null
Series = list[float | None]

#: a time axis [s] (a dataset's grid is finite, so never null)
TimeAxis = list[float]

#: a JSON object whose keys depend on the model, estimator or job kind
Json = dict[str, Any]


class FieldError(BaseModel):
    field: str = Field(description="dotted path of the offending field ('' if none)")
    message: str


class ErrorBody(BaseModel):
    """Every error answer of the API."""

    detail: str = Field(description="one line naming the field, e.g. 'config.R: ...'")
    errors: list[FieldError]


_WHAT = {
    400: "invalid input rejected by the library (message names the field)",
    401: "a valid bearer token is required (ESTUNE_API_TOKEN)",
    404: "not found",
    409: "already exists",
    413: "over the size limit",
    422: "validation error (message names the field)",
    429: "too many at once",
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries documenting the error statuses of a route with ErrorBody."""
    return {c: {"model": ErrorBody, "description": _WHAT[c]} for c in codes}
