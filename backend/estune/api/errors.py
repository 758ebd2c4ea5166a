"""Every error is JSON ``{"detail": "<field>: <message>", "errors": [...]}``; no traceback ever
reaches a client. Library errors (ValueError, DatasetError, pydantic ValidationError) already
name the field, so they pass through as 400/422."""

from __future__ import annotations

import functools
import logging
import os
import re
import tempfile
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from estune.files import is_disk_full
from estune.serialize import jsonable

from .jsonsafe import SafeJSONResponse

log = logging.getLogger("estune.api")


class ApiError(Exception):
    """An error with an HTTP status and a message that names the field."""

    def __init__(self, status: int, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.field = field


def not_found(what: str, name: str) -> ApiError:
    return ApiError(404, f"{what}: no {what} named {name!r}", field=what)


def _loc(loc: Any) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header")]
    return ".".join(parts) or "body"


def validation_errors(errors: list[Any], prefix: str = "") -> list[dict[str, str]]:
    out = []
    for e in errors:
        field = _loc(e.get("loc", ()))
        if prefix:
            field = f"{prefix}.{field}" if field != "body" else prefix
        msg = str(e.get("msg", "invalid"))
        # a validator's own message already starts with the field name
        msg = msg.removeprefix("Value error, ")
        out.append({"field": field, "message": msg})
    return out


def _line(item: dict[str, str]) -> str:
    field, msg = item["field"], item["message"]
    # model-level validators and our own messages already start with the field name
    if field in ("", "body") or msg.startswith(field.split(".")[-1] + ":"):
        return msg
    return f"{field}: {msg}"


#: an absolute path under a usual root (data dir, temp dir, home, checkout, install)
_ABS_PATH = re.compile(r"(?<![\w.:/~-])/(?:tmp|var|home|root|Users|work|srv|opt|mnt|data|run|usr"
                       r"|etc|proc|private|nix)(?:/[^\s'\"`:,;()\[\]{}<>]*)?")


def scrub_paths(text: str) -> str:
    """``text`` without server paths: the data dir (``ESTUNE_DATA_DIR``), the temp dir and any
    absolute path under a usual root become their last component, so no error tells a client
    where the server keeps its files."""
    text = _ABS_PATH.sub(lambda m: m.group(0).rstrip("/").rsplit("/", 1)[-1] or "<path>", text)
    for base in (os.environ.get("ESTUNE_DATA_DIR"), tempfile.gettempdir()):
        if base and len(base) > 1 and base in text:  # a root the pattern does not know
            text = text.replace(base.rstrip("/") + "/", "").replace(base, "<data>")
    return text


def _response(status: int, items: list[dict[str, str]], detail: str | None = None) -> Any:
    if detail is None:
        detail = "; ".join(_line(i) for i in items)
    items = [{k: scrub_paths(v) if isinstance(v, str) else v for k, v in i.items()}
             for i in items]
    return SafeJSONResponse({"detail": scrub_paths(detail), "errors": jsonable(items)},
                            status_code=status)


def install(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _request_validation(_r: Request, exc: RequestValidationError) -> Any:
        return _response(422, validation_errors(list(exc.errors())))

    @app.exception_handler(ValidationError)
    async def _pydantic(_r: Request, exc: ValidationError) -> Any:
        return _response(422, validation_errors(list(exc.errors())))

    @app.exception_handler(ApiError)
    async def _api(_r: Request, exc: ApiError) -> Any:
        return _response(exc.status, [{"field": exc.field or "", "message": exc.message}],
                         detail=exc.message)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> Any:
        headers = dict(exc.headers or {})
        if exc.status_code == 400 and exc.detail == _UNPARSABLE_BODY:
            # FastAPI's answer to a body it cannot decode (not UTF-8, broken multipart): the
            # same 422 as a body that is not JSON, naming the body like every other error
            msg = ("body: could not be parsed (JSON must be UTF-8 and nested at most a few hundred "
                   "levels deep, a form well-formed multipart)")
            return _response(422, [{"field": "body", "message": msg}], detail=msg)
        if exc.status_code == 405:
            allow = allowed_methods(request)
            if allow:  # else the route's own Allow (a path the OpenAPI does not describe)
                headers["Allow"] = ", ".join(allow)
            msg = f"method: {request.method} is not allowed on {request.url.path}"
            if headers.get("Allow"):
                msg += f" (allowed: {headers['Allow']})"
            resp = _response(405, [{"field": "method", "message": msg}], detail=msg)
        else:
            resp = _response(exc.status_code, [{"field": "", "message": str(exc.detail)}],
                             detail=str(exc.detail))
        for k, v in headers.items():
            resp.headers[k] = v
        return resp

    from estune.data.limits import ImportTooLargeError
    from estune.data.registry import DatasetExistsError, DatasetNotFoundError

    @app.exception_handler(ImportTooLargeError)
    async def _too_large(_r: Request, exc: ImportTooLargeError) -> Any:
        msg = str(exc)
        return _response(413, [{"field": msg.split(":", 1)[0], "message": msg,
                                "limit": exc.limit}], detail=msg)

    @app.exception_handler(DatasetNotFoundError)
    async def _no_dataset(_r: Request, exc: DatasetNotFoundError) -> Any:
        msg = str(exc).replace("name:", "dataset:", 1)
        return _response(404, [{"field": "dataset", "message": msg}], detail=msg)

    @app.exception_handler(DatasetExistsError)
    async def _dataset_exists(_r: Request, exc: DatasetExistsError) -> Any:
        return _response(409, [{"field": "name", "message": str(exc)}], detail=str(exc))

    @app.exception_handler(OSError)
    async def _os_error(request: Request, exc: OSError) -> Any:
        if is_disk_full(exc):
            return _disk_full(request, exc)
        return await _internal(request, exc)

    @app.exception_handler(ValueError)
    async def _value(request: Request, exc: ValueError) -> Any:
        if is_disk_full(exc):  # e.g. an import error raised from an ENOSPC
            return _disk_full(request, exc)
        msg = str(exc) or type(exc).__name__
        field = msg.split(":", 1)[0] if ":" in msg else ""
        return _response(400, [{"field": field, "message": msg}], detail=msg)

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> Any:
        if is_disk_full(exc):  # e.g. SQLite's "database or disk is full"
            return _disk_full(request, exc)
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return _response(500, [{"field": "", "message": type(exc).__name__}],
                         detail=f"internal error ({type(exc).__name__}); see the server log")


#: FastAPI's 400 detail for a request body it could not read
_UNPARSABLE_BODY = "There was an error parsing the body"


_HTTP_METHODS = frozenset({"get", "put", "post", "delete", "options", "head", "patch",
                           "trace"})


@functools.lru_cache(maxsize=256)
def _template(path: str) -> re.Pattern[str]:
    """``/api/jobs/{job_id}`` as a pattern of the paths it serves."""
    parts = re.split(r"\{[^/{}]+\}", path)
    return re.compile("[^/]+".join(re.escape(p) for p in parts))


def allowed_methods(request: Request) -> list[str]:
    """Every method the app documents at the request's path, for the ``Allow`` header of a
    405, from the app's OpenAPI. Starlette names only the methods of the first route whose
    path matched, while a path is often served by several routes (``GET`` and ``DELETE
    /api/datasets/{name}``). Empty for a path the OpenAPI does not describe (``/docs``:
    Starlette's own ``Allow`` is right)."""
    path = request.url.path
    by_params: dict[int, set[str]] = {}
    for template, item in request.app.openapi().get("paths", {}).items():
        if _template(template).fullmatch(path):
            methods = by_params.setdefault(template.count("{"), set())
            methods |= {m.upper() for m in item if m in _HTTP_METHODS}
    # as OpenAPI matches: a concrete path (``/api/models/validate``) before a templated one
    # (``/api/models/{name}``)
    return sorted(by_params[min(by_params)]) if by_params else []


def _disk_full(request: Request, exc: BaseException) -> Any:
    """507 Insufficient Storage: nothing was stored; one log line, no traceback."""
    log.warning("disk full on %s %s: %s", request.method, request.url.path,
                scrub_paths(str(exc)))
    msg = ("storage: the server's disk is full (or its quota is used up); nothing was "
           "stored, retry when space is freed")
    return _response(507, [{"field": "storage", "message": msg}], detail=msg)


def invalid(exc: ValidationError, prefix: str) -> ApiError:
    """A pydantic error of a nested object (e.g. an estimator config) as a 422 whose
    message names the full field path, e.g. ``config.Q: diagonal entries must be ...``."""
    items = validation_errors(list(exc.errors()), prefix=prefix)
    first = items[0] if items else {"field": prefix, "message": "invalid"}
    leaf = first["field"].split(".")[-1]
    msg = first["message"]
    text = (f"{first['field'].rsplit('.', 1)[0]}.{msg}" if msg.startswith(leaf + ":")
            and "." in first["field"] else f"{first['field']}: {msg}")
    err = ApiError(422, text, field=first["field"])
    return err
