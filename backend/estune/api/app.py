"""The app factory. ``create_app(settings)`` wires the store, the job manager and one router
per resource; heavy libraries (CasADi models, rerun, dask) load only when a route needs them,
so the server starts fast."""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.staticfiles import StaticFiles
from starlette.types import Scope

import estune
from estune.settings import Settings
from estune.store import ArtifactStore, Database

from . import errors
from .deps import Service
from .jsonsafe import SafeJSONResponse
from .schemas import Health

log = logging.getLogger("estune.api")

_FALLBACK_PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>estune</title></head>
<body style="font-family:sans-serif;max-width:40em;margin:3em auto">
<h1>estune</h1><p>The API is running. The dashboard has not been built
(<code>npm --prefix frontend run build</code> writes <code>frontend/dist</code>).</p>
<p><a href="/docs">API documentation (OpenAPI)</a></p></body></html>"""


class _SpaFiles(StaticFiles):
    """The built dashboard; unknown non-API paths fall back to index.html (client routing)."""

    async def get_response(self, path: str, scope: Scope) -> Any:
        try:
            return await super().get_response(path, scope)
        except StarletteHTTPException as exc:
            if exc.status_code != 404 or path.startswith("api"):
                raise
            return await super().get_response("index.html", scope)


class _AllowedHosts:
    """Refuse requests whose Host header is not one of ours (DNS rebinding), with JSON."""

    def __init__(self, app: Any, hosts: list[str]) -> None:
        self.app = app
        self.hosts = {h.lower() for h in hosts}

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] in ("http", "websocket"):
            raw = dict(scope.get("headers") or []).get(b"host", b"").decode("latin-1").lower()
            # "name:port" or "[v6]:port" -> the name without the port
            host = raw[: raw.find("]") + 1] if raw.startswith("[") else raw.split(":", 1)[0]
            if host not in self.hosts:
                if scope["type"] == "websocket":
                    await send({"type": "websocket.close", "code": 4400})
                    return
                resp = SafeJSONResponse({"detail": f"host: {raw!r} is not an allowed host "
                                         "(ESTUNE_ALLOWED_HOSTS)", "errors": [
                                             {"field": "host", "message": "not allowed"}]},
                                        status_code=400)
                await resp(scope, receive, send)
                return
        await self.app(scope, receive, send)


class _JsonTooLarge:
    """Outermost: the body-size limiters (app-wide MAX_JOB_BYTES, upload routes
    MAX_UPLOAD_BYTES) answer 413 as text/plain from below every exception handler; this
    makes it the usual JSON error naming the limit."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        replaced = False

        async def send_json(message: Any) -> None:
            nonlocal replaced
            if message["type"] == "http.response.start" and message["status"] == 413:
                ctype = dict(message.get("headers") or []).get(b"content-type", b"")
                if ctype.startswith(b"text/plain"):
                    replaced = True
                    limit = scope.get("starlette.max_body_size")
                    msg = ("body: the request body is over the server's limit"
                           + (f" of {limit} bytes" if limit is not None else ""))
                    resp = SafeJSONResponse({"detail": msg, "errors": [
                        {"field": "body", "message": msg, "limit": limit}]}, status_code=413)
                    await resp(scope, receive, send)
                    return
            if replaced:  # the plain-text body of the replaced answer
                return
            await send(message)

        await self.app(scope, receive, send_json)


#: what a quick run imports beyond the app itself (issue 17 #4: first run ≤ 300 ms)
WARM_MODULES = ("casadi", "estune.estimators.ekf", "estune.estimators.ukf",
                "estune.estimators.least_squares", "estune.analysis.scoring",
                "estune.api.quickrun", "estune.data.registry", "pyarrow.parquet")


def warm_imports() -> None:
    """Import the quick run's modules (a background thread at start-up); failures are left
    for the request that needs the module to report."""
    import importlib

    for name in WARM_MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - the request path reports a broken import
            log.debug("warm import of %s failed", name, exc_info=True)


def create_app(settings: Settings | None = None, *, start_jobs: bool = True) -> FastAPI:
    """Build the app. ``start_jobs=False`` keeps the job manager from executing anything
    (read-only tools, tests of the HTTP layer)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        db = Database(settings.db_url)
        svc = Service(settings=settings, db=db, artifacts=ArtifactStore(settings.artifacts_dir))
        from estune.execution.manager import JobManager

        from .events import EventHub

        svc.events = EventHub()
        svc.jobs = JobManager(settings, db, svc.artifacts, publish=svc.events.publish)
        app.state.service = svc
        if start_jobs:
            svc.jobs.start()
        # the first quick run must not pay the imports behind it (≈ 0.45 s CPU: CasADi, the
        # filters, scoring, Parquet): load them off the request path once the server is up
        threading.Thread(target=warm_imports, name="estune-warm", daemon=True).start()
        try:
            yield
        finally:
            svc.jobs.stop()
            scenes = getattr(app.state, "scenes", None)  # 3-D scene servers, if any started
            if scenes is not None:
                scenes.close()
            db.dispose()

    app = FastAPI(title="estune", version=estune.__version__, lifespan=lifespan,
                  description="Tune state estimators on vehicle and battery data.",
                  default_response_class=SafeJSONResponse,
                  max_body_size=settings.max_job_bytes)
    errors.install(app)
    build_stack = app.build_middleware_stack  # 413s of the body limiters as JSON
    app.build_middleware_stack = lambda: _JsonTooLarge(build_stack())  # type: ignore[method-assign]
    from . import security

    security.install(app, settings)  # cross-site writes; reads too with ESTUNE_AUTH=all
    if settings.allowed_hosts:
        app.add_middleware(_AllowedHosts, hosts=settings.allowed_hosts)
    if settings.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "PUT", "DELETE"],
                           allow_headers=["Authorization", "Content-Type"])

    from .routes import ROUTERS, UPLOAD_ROUTERS

    upload_limit = settings.max_upload_bytes + 1024 * 1024  # multipart framing and fields
    for router in ROUTERS:
        app.include_router(router, prefix="/api", max_body_size=upload_limit
                           if id(router) in UPLOAD_ROUTERS else None)
    from . import events
    from .routes import exports

    app.include_router(events.router, prefix="/api")
    app.include_router(exports.router, prefix="/api")

    @app.get("/api/health", tags=["meta"], response_model=Health)
    def health() -> dict[str, Any]:
        return {"status": "ok", "version": estune.__version__}

    _mount_frontend(app, settings.frontend_dist)
    return app


def _mount_frontend(app: FastAPI, dist: Path) -> None:
    if (dist / "index.html").is_file():
        app.mount("/", _SpaFiles(directory=dist, html=True), name="frontend")
        return

    @app.get("/", include_in_schema=False)
    def index() -> HTMLResponse:
        return HTMLResponse(_FALLBACK_PAGE)
