"""Shared objects of one app (settings, database, artifacts, job manager, caches) and the
dependencies routes use to reach them."""

from __future__ import annotations

import hmac
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from estune.settings import Settings
from estune.store import ArtifactStore, Database

from .errors import ApiError


class LRU:
    """A small thread-safe least-recently-used cache (datasets, models)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._d: OrderedDict[Any, Any] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Any, make: Callable[[], Any]) -> Any:
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                return self._d[key]
        value = make()
        with self._lock:
            self._d[key] = value
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return value

    def discard(self, pred: Callable[[Any], bool]) -> None:
        with self._lock:
            for k in [k for k in self._d if pred(k)]:
                del self._d[k]


@dataclass
class Service:
    settings: Settings
    db: Database
    artifacts: ArtifactStore
    jobs: Any = None  # estune.execution.manager.JobManager, set by the app lifespan
    events: Any = None  # estune.api.events.EventHub
    datasets: LRU = field(default_factory=lambda: LRU(16))
    models: LRU = field(default_factory=lambda: LRU(32))


def service(request: Request) -> Service:
    return request.app.state.service  # type: ignore[no-any-return]


_bearer = HTTPBearer(auto_error=False, description="ESTUNE_API_TOKEN, when the server has one")


def require_token(request: Request,
                  cred: HTTPAuthorizationCredentials | None = Depends(_bearer)) -> None:
    """Write endpoints: when the server has a token, the request must carry it."""
    token = service(request).settings.token()
    if token is None:
        return
    given = cred.credentials if cred else ""
    if not hmac.compare_digest(given.encode(), token.encode()):
        raise ApiError(401, "authorization: a valid bearer token is required",
                       field="authorization")
