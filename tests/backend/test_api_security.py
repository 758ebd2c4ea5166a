"""Security and limits: bearer token on writes, loopback-only serving without a token,
upload and body size limits, name validation, CORS closed by default."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import EKF_BATTERY, make_settings

TOKEN = "s3cret-token-for-tests"


@pytest.fixture
def secured(tmp_path: Path) -> Iterator[Any]:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, api_token=TOKEN, max_upload_bytes=20_000,
                      max_job_bytes=50_000)
    with TestClient(create_app(s)) as c:
        yield c


def _csv(n: int) -> bytes:
    t = np.arange(n) * 0.1
    rows = ["t,i,v"] + [f"{a:.1f},{np.sin(a):.6f},{3.7 + 0.01 * np.cos(a):.6f}" for a in t]
    return ("\n".join(rows) + "\n").encode()


MAPPING = '{"time": "t", "inputs": ["i"], "outputs": ["v"]}'


def test_writes_need_the_token_reads_do_not(secured: Any) -> None:
    body = {"model": "battery", "dataset": "nope", "config": EKF_BATTERY}
    r = secured.post("/api/runs", json=body)
    assert r.status_code == 401 and r.json()["detail"].startswith("authorization")
    r = secured.post("/api/runs", json=body, headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 401
    r = secured.post("/api/runs", json=body, headers={"Authorization": f"Bearer {TOKEN}"})
    assert r.status_code == 404  # authorised; the dataset does not exist
    assert secured.post("/api/jobs", json={"yaml": "job: x\n"}).status_code == 401
    assert secured.post("/api/tunings", json={}).status_code in (401, 422)
    assert secured.delete("/api/datasets/x").status_code == 401
    assert secured.get("/api/models").status_code == 200


def test_upload_import_list_delete_and_limits(secured: Any) -> None:
    auth = {"Authorization": f"Bearer {TOKEN}"}
    r = secured.post("/api/datasets", headers=auth, files={"file": ("log.csv", _csv(100))},
                     data={"name": "bench-log", "mapping": MAPPING})
    assert r.status_code == 201, r.text
    assert r.json()["samples"] == 100
    names = [d["name"] for d in secured.get("/api/datasets").json()]
    assert "bench-log" in names
    again = secured.post("/api/datasets", headers=auth, files={"file": ("log.csv", _csv(100))},
                         data={"name": "bench-log", "mapping": MAPPING})
    assert again.status_code == 409
    big = secured.post("/api/datasets", headers=auth, files={"file": ("big.csv", _csv(2000))},
                       data={"name": "big-log", "mapping": MAPPING})
    assert big.status_code == 413 and "limit" in big.json()["detail"]
    bad = secured.post("/api/datasets", headers=auth, files={"file": ("x.csv", _csv(10))},
                       data={"name": "../../etc/passwd", "mapping": MAPPING})
    assert bad.status_code == 422 and bad.json()["detail"].startswith("name")
    nomap = secured.post("/api/datasets", headers=auth, files={"file": ("x.csv", _csv(10))},
                         data={"name": "x", "mapping": "{not json"})
    assert nomap.status_code == 422 and nomap.json()["detail"].startswith("mapping")
    assert secured.delete("/api/datasets/bench-log", headers=auth).status_code == 204
    assert secured.get("/api/datasets/bench-log").status_code == 404


def test_json_bodies_over_the_limit_are_413(secured: Any) -> None:
    auth = {"Authorization": f"Bearer {TOKEN}"}
    r = secured.post("/api/jobs", headers=auth, json={"yaml": "x" * 60_000})
    assert r.status_code == 413
    assert "Traceback" not in r.text


def test_cors_closed_by_default_open_when_configured(client: Any, tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    pre = {"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"}
    r = client.options("/api/runs", headers=pre)
    assert "access-control-allow-origin" not in r.headers
    s = make_settings(tmp_path / "cors", cors_origins="http://localhost:5173")
    with TestClient(create_app(s)) as c:
        ok = c.options("/api/runs", headers={**pre, "Origin": "http://localhost:5173"})
        assert ok.headers.get("access-control-allow-origin") == "http://localhost:5173"
        no = c.options("/api/runs", headers=pre)
        assert "access-control-allow-origin" not in no.headers


def test_serve_refuses_a_public_host_without_a_token(monkeypatch: pytest.MonkeyPatch) -> None:
    from estune.api.cli import app, is_loopback
    from typer.testing import CliRunner

    monkeypatch.delenv("ESTUNE_API_TOKEN", raising=False)
    r = CliRunner().invoke(app, ["serve", "--host", "0.0.0.0"])
    assert r.exit_code == 2 and "ESTUNE_API_TOKEN" in r.output
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")


def test_websocket_refuses_pages_of_other_sites(client: Any) -> None:
    from starlette.websockets import WebSocketDisconnect

    job = "0" * 32
    with pytest.raises(WebSocketDisconnect) as exc, client.websocket_connect(
            f"/api/jobs/{job}/events", headers={"Origin": "http://evil.example"}) as ws:
        ws.receive_json()
    assert exc.value.code == 4403
    with client.websocket_connect(f"/api/jobs/{job}/events",
                                  headers={"Origin": "http://testserver"}) as ws:
        assert ws.receive_json()["type"] == "error"  # same origin: accepted (unknown job)


def test_allowed_hosts_reject_rebound_names(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path, allowed_hosts="127.0.0.1,localhost")
    with TestClient(create_app(s), base_url="http://127.0.0.1:8000") as c:
        assert c.get("/api/health").status_code == 200
        r = c.get("/api/health", headers={"Host": "evil.example"})
        assert r.status_code == 400 and r.json()["detail"].startswith("host:")
        assert c.get("/api/health", headers={"Host": "localhost:8000"}).status_code == 200
