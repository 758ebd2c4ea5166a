"""Request checks that run before any route (and before a body is read): cross-site writes
and, with ``ESTUNE_AUTH=all``, reads without the token. docs/security.md has the threat model.

* Writes (POST, PUT, PATCH, DELETE) from a browser page of another site are refused with 403:
  ``Sec-Fetch-Site: cross-site``, or an ``Origin`` that is neither this server's own (same
  host and port as the ``Host`` header) nor one of ``ESTUNE_CORS_ORIGINS`` (``Origin: null``,
  sent by sandboxed frames and files, is refused too). A browser sends ``Origin`` with every
  cross-origin request and every non-GET one, so a form or ``fetch`` of a foreign page cannot
  write, even to a tokenless loopback server; clients that send no ``Origin`` (the CLI,
  scripts, curl) are not browsers and are unaffected.
* With a token set, every ``/api`` write must carry it as ``Authorization: Bearer``; the guard
  answers 401 before the body is read, so an unauthenticated upload costs no more than its
  headers (``deps.require_token`` checks the same again and documents it in OpenAPI).
* ``ESTUNE_AUTH=all``: every ``/api`` route except ``/api/health`` needs the token, reads and
  the job WebSocket included. It comes as ``Authorization: Bearer <token>`` or, for reads only
  (``<img>``, WebSockets and downloads cannot set headers), as the ``estune_token`` cookie the
  dashboard sets (``SameSite=Strict``). ``ESTUNE_AUTH=writes`` (the default on a loopback
  bind) protects writes only; ``estune serve`` makes ``all`` the default on any other bind.
"""

from __future__ import annotations

import hmac
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import unquote, urlsplit

from .jsonsafe import SafeJSONResponse

WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
TOKEN_COOKIE = "estune_token"
#: reachable without the token in ``all`` mode (load balancers, ``estune submit`` probes)
OPEN_PATHS = frozenset({"/api/health"})


def _headers(scope: Any) -> dict[bytes, bytes]:
    return {k.lower(): v for k, v in scope.get("headers") or []}


def _error(status: int, field: str, message: str) -> SafeJSONResponse:
    resp = SafeJSONResponse({"detail": message, "errors": [{"field": field,
                                                            "message": message}]},
                            status_code=status)
    if status == 401:
        resp.headers["WWW-Authenticate"] = "Bearer"
    return resp


def cross_site(headers: dict[bytes, bytes], allowed: set[str]) -> str | None:
    """Why a request is a cross-site browser request (None when it is not)."""
    site = headers.get(b"sec-fetch-site", b"").decode("latin-1").lower()
    origin = headers.get(b"origin", b"").decode("latin-1")
    if origin:
        if origin in allowed:
            return None
        host = headers.get(b"host", b"").decode("latin-1").lower()
        if origin == "null" or urlsplit(origin).netloc.lower() != host:
            return f"Origin {origin!r} is not this server's"
        return None  # same origin, whatever Sec-Fetch-Site says about the frame
    if site == "cross-site":
        return "Sec-Fetch-Site is cross-site"
    return None


def given_token(headers: dict[bytes, bytes], cookie_ok: bool) -> str:
    auth = headers.get(b"authorization", b"").decode("latin-1")
    if auth[:7].lower() == "bearer ":
        return auth[7:].strip()
    if cookie_ok and b"cookie" in headers:
        jar: SimpleCookie = SimpleCookie()
        try:
            jar.load(headers[b"cookie"].decode("latin-1"))
        except Exception:  # a malformed cookie header: no token
            return ""
        if TOKEN_COOKIE in jar:
            return unquote(jar[TOKEN_COOKIE].value)
    return ""


class RequestGuard:
    """ASGI middleware: the write-origin check always; the read token with ``auth="all"``."""

    def __init__(self, app: Any, cors_origins: list[str], auth: str,
                 token: str | None) -> None:
        self.app = app
        self.allowed = set(cors_origins)
        self.token = token
        self.read_token = token if auth == "all" else None

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        method = scope.get("method", "GET").upper() if kind == "http" else "GET"
        if kind == "http" and method in WRITE_METHODS:
            why = cross_site(headers, self.allowed)
            if why is not None:
                await _error(403, "origin", f"origin: cross-site write refused ({why}; "
                             "allow an origin with ESTUNE_CORS_ORIGINS)")(scope, receive, send)
                return
        path = scope.get("path", "")
        if self.token is not None and kind == "http" and method in WRITE_METHODS and \
                path.startswith("/api/"):
            given = given_token(headers, cookie_ok=False)
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                await _error(401, "authorization", "authorization: a valid bearer token is "
                             "required")(scope, receive, send)
                return
        if self.read_token is not None and path.startswith("/api/") and \
                path not in OPEN_PATHS and method in ("GET", "HEAD"):
            given = given_token(headers, cookie_ok=True)
            if not hmac.compare_digest(given.encode(), self.read_token.encode()):
                if kind == "websocket":
                    await send({"type": "websocket.close", "code": 4401})
                    return
                await _error(401, "authorization", "authorization: a valid bearer token is "
                             "required (ESTUNE_AUTH=all)")(scope, receive, send)
                return
        await self.app(scope, receive, send)


#: OpenAPI names of the two ways to give the token (``HTTPBearer`` is FastAPI's name for
#: ``deps.require_token``'s scheme)
BEARER_SCHEME = "HTTPBearer"
COOKIE_SCHEME = "TokenCookie"


def document(doc: dict[str, Any], auth: str, has_token: bool) -> dict[str, Any]:
    """Declare in the OpenAPI ``doc`` the security the guard enforces, operation by operation:
    writes under ``/api`` need the bearer token when the server has one (without a token they
    take it or nothing: ``[{}, bearer]``); with ``auth="all"`` every other ``/api`` operation
    but :data:`OPEN_PATHS` needs the token too, as the header or the cookie; everything else
    declares none. Idempotent; returns ``doc``."""
    bearer: dict[str, list[str]] = {BEARER_SCHEME: []}
    schemes = doc.setdefault("components", {}).setdefault("securitySchemes", {})
    schemes.setdefault(BEARER_SCHEME, {"type": "http", "scheme": "bearer"})
    schemes[BEARER_SCHEME]["description"] = (
        "ESTUNE_API_TOKEN; needed for writes when the server has a token, and for reads too "
        "with ESTUNE_AUTH=all")
    if auth == "all":
        schemes[COOKIE_SCHEME] = {
            "type": "apiKey", "in": "cookie", "name": TOKEN_COOKIE,
            "description": "the token as a cookie (SameSite=Strict), for reads only"}
    else:
        schemes.pop(COOKIE_SCHEME, None)
    for path, item in doc.get("paths", {}).items():
        for method, op in item.items():
            if not isinstance(op, dict) or method.upper() not in WRITE_METHODS | {"GET",
                                                                                  "HEAD"}:
                continue
            api = path.startswith("/api/")
            if api and method.upper() in WRITE_METHODS:
                op["security"] = [bearer] if has_token else [{}, bearer]
            elif api and auth == "all" and has_token and path not in OPEN_PATHS:
                op["security"] = [bearer, {COOKIE_SCHEME: []}]
            else:
                op.pop("security", None)
                continue
            # the guard's answer without the token, as ``schemas.common.errors(401)`` has it
            op.setdefault("responses", {}).setdefault("401", {
                "description": "a valid bearer token is required (ESTUNE_API_TOKEN)",
                "content": {"application/json": {"schema": {
                    "$ref": "#/components/schemas/ErrorBody"}}}})
    return doc


def install(app: Any, settings: Any) -> None:
    """Add the guard, and document what it enforces in the app's OpenAPI (:func:`document`);
    ``auth="all"`` without a token is a configuration error."""
    auth = getattr(settings, "auth", None) or "writes"
    if auth == "all" and settings.token() is None:
        raise ValueError("auth: ESTUNE_AUTH=all needs ESTUNE_API_TOKEN")
    app.add_middleware(RequestGuard, cors_origins=list(settings.cors_origins), auth=auth,
                       token=settings.token())
    build = app.openapi

    def openapi() -> dict[str, Any]:
        return document(build(), auth, settings.token() is not None)

    app.openapi = openapi
