"""Bounded property-based test of the whole OpenAPI surface (schemathesis) with every built-in
check: no 5xx, every answer matching the schema its status documents (ErrorBody for errors),
documented statuses, content types and headers, invalid data rejected and valid data accepted,
405 with an ``Allow`` that lists the path's documented methods, and the documented security
enforced (a request without the token, or with a wrong one, refused with 401).

Two servers, each with about ``TOTAL_EXAMPLES`` generated requests (plus schemathesis's
coverage cases):

* ``open``: the loopback default, no token (writes document the bearer as optional);
* ``locked``: a token with ``ESTUNE_AUTH=all`` (every route but ``/api/health`` documents and
  needs it); schemathesis is given the token and checks that requests without it fail.

Neither sends an ``Origin`` header, so the cross-site write guard lets every request through,
as it does for the CLI and scripts.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.config import SchemathesisConfig

TOTAL_EXAMPLES = 200
TOKEN = "schemathesis-token"


def _app(**auth: Any) -> Any:
    from estune.api.app import create_app
    from estune.settings import Settings

    data = Path(tempfile.mkdtemp(prefix="estune-schemathesis-"))
    # start_jobs=False: accepted jobs stay queued; we test the HTTP layer, not the workers
    return create_app(Settings(data_dir=data, frontend_dist=data / "none",
                               max_quick_samples=2000, **auth), start_jobs=False)


#: Operations whose schema-valid bodies may still be refused with 422: they carry a document
#: or a per-estimator config that JSON Schema cannot describe (a model file's or job file's
#: text, ``config`` whose fields depend on ``config.estimator`` and are documented by
#: ``GET /api/estimators``, an upload's ``mapping`` JSON and file content, a registry name),
#: or a rule across fields ("exactly one of dataset or run_id", "of source and tuning", an
#: ``x0`` of "exactly one of truth, fixed or uniform"). Every other operation must accept
#: whatever its schema allows.
SEMANTIC_422 = ("/api/models", "/api/simulations", "/api/jobs", "/api/datasets", "/api/runs",
                "/api/tunings", "/api/tuning", "/api/exports", "/api/scenes")
#: ``/api/datasets``: an upload's content and format are the importer's to judge (400 naming
#: the field, e.g. ``format: 'x' is not one of csv, parquet, ...``)
_ACCEPTED = ["2xx", "3xx", "401", "403", "404", "409", "422", "429", "5xx"]
CONFIG = SchemathesisConfig.from_dict({
    # 413 is a refusal too: an over-long field is stopped by the body limit before validation
    "checks": {"negative_data_rejection": {"expected-statuses": [
        "400", "401", "403", "404", "405", "406", "409", "413", "415", "422", "428", "429",
        "5xx"]}},
    "operations": [
        {"include-name": f"POST {path}",
         "checks": {"positive_data_acceptance": {"expected-statuses": [
             *_ACCEPTED, *(["400"] if path == "/api/datasets" else [])]}}}
        for path in SEMANTIC_422]})

OPEN = _app()
LOCKED = _app(api_token=TOKEN, auth="all")
open_schema = schemathesis.openapi.from_asgi("/openapi.json", OPEN, config=CONFIG)
locked_schema = schemathesis.openapi.from_asgi("/openapi.json", LOCKED, config=CONFIG)
_N_OPS = max(1, sum(1 for _ in open_schema.get_all_operations()))
PER_OP = max(2, math.ceil(TOTAL_EXAMPLES / _N_OPS))
_SETTINGS = settings(max_examples=PER_OP, deadline=None, derandomize=True,
                     suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module", autouse=True)
def _lifespan() -> Iterator[None]:
    from fastapi.testclient import TestClient

    with TestClient(OPEN), TestClient(LOCKED):  # store, migrations, job manager (idle)
        yield


def _error_body(response: Any) -> None:
    if response.status_code >= 400:
        body = response.json()
        assert isinstance(body.get("detail"), str) and body["detail"], response.text[:500]
        assert "Traceback" not in response.text


@open_schema.parametrize()
@_SETTINGS
def test_open_server(case: Any) -> None:
    _error_body(case.call_and_validate())


@locked_schema.parametrize()
@_SETTINGS
def test_locked_server(case: Any) -> None:
    _error_body(case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"}))


def test_documented_security_matches_the_guard() -> None:
    """What each server's OpenAPI declares is what its guard enforces."""
    for app, reads in ((OPEN, None), (LOCKED, [{"HTTPBearer": []}, {"TokenCookie": []}])):
        doc = app.openapi()
        for path, item in doc["paths"].items():
            for method, op in item.items():
                if method == "parameters":
                    continue
                if method.upper() in ("POST", "PUT", "PATCH", "DELETE"):
                    want = ([{"HTTPBearer": []}] if app is LOCKED
                            else [{}, {"HTTPBearer": []}])
                else:
                    want = None if path == "/api/health" else reads
                assert op.get("security") == want, (method, path)


def test_405_allow_lists_every_documented_method() -> None:
    """Starlette's 405 names only the first matching route's methods; a path served by several
    routes lists them all, and a concrete path wins over a template (OpenAPI's rule)."""
    from fastapi.testclient import TestClient

    client = TestClient(OPEN)
    for path, allow in (("/api/datasets", "GET, POST"), ("/api/datasets/x", "DELETE, GET"),
                        ("/api/models/validate", "POST"), ("/api/tuning", "GET, POST")):
        r = client.request("PATCH", path)
        assert r.status_code == 405 and r.headers["allow"] == allow, (path, r.headers)
        assert r.json()["errors"][0]["field"] == "method"


def test_undecodable_body_is_422_naming_the_body() -> None:
    from fastapi.testclient import TestClient

    r = TestClient(OPEN).post("/api/exports/check", content=b"\xff4",
                              headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "body", r.text
