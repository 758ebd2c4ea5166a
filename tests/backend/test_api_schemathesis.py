"""Bounded property-based smoke test of the whole OpenAPI surface (schemathesis): about 200
generated, mostly malformed requests; none may produce a 5xx or a non-JSON error, and every
answer must match the schema its status documents (ErrorBody for errors)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import response_schema_conformance

TOTAL_EXAMPLES = 200

_data = Path(tempfile.mkdtemp(prefix="estune-schemathesis-"))


def _app() -> Any:
    from estune.api.app import create_app
    from estune.settings import Settings

    # start_jobs=False: accepted jobs stay queued; we test the HTTP layer, not the workers
    return create_app(Settings(data_dir=_data, frontend_dist=_data / "none",
                               max_quick_samples=2000), start_jobs=False)


APP = _app()
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)
_N_OPS = max(1, sum(1 for _ in schema.get_all_operations()))
PER_OP = max(2, math.ceil(TOTAL_EXAMPLES / _N_OPS))


@pytest.fixture(scope="module", autouse=True)
def _lifespan() -> Iterator[None]:
    from fastapi.testclient import TestClient

    with TestClient(APP):  # runs the lifespan: store, migrations, job manager (idle)
        yield


@schema.parametrize()
@settings(max_examples=PER_OP, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors(case: Any) -> None:
    response = case.call()
    assert response.status_code < 500, (case.method, case.path, response.text[:500])
    if response.status_code >= 400:
        body = response.json()
        assert isinstance(body.get("detail"), str) and body["detail"]
        assert "Traceback" not in response.text
    case.validate_response(response, checks=[response_schema_conformance])
