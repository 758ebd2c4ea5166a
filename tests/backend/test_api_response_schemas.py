"""Every JSON answer of the API is documented: each JSON operation of the OpenAPI document
declares a typed 2xx schema (never an empty or free-form object), documented errors use
ErrorBody, binary routes keep their media type; and the real answers of a sample of routes
validate against the schemas they declare, with no undeclared key."""

from __future__ import annotations

import copy
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from service_fixtures import (
    EKF_BATTERY,
    REPO_ROOT,
    battery_dataset,
    make_settings,
    wait_final,
)

jsonschema = pytest.importorskip("jsonschema")

JOB_YAML = """
job: schema-test
model: {name: battery}
dataset:
  simulate: battery-soc
  options: {duration: 990.0}
noise: [0.001]
realisations: 1
estimators:
  - estimator: ekf
    label: EKF
    config: {P0: [1.0e-4, 1.0e-2, 1.0e-4, 1.0e-4, 100.0], Q: [1.0e-10, 1.0e-10, 1.0e-10,
             1.0e-10, 1.0e-10], R: [1.0e-6], jit: false}
metrics: {variables: [SOC, U_p], armse_last: 20}
"""

#: binary answers and the media type each must document
BINARY = {
    ("get", "/api/jobs/{job_id}/report"): "text/markdown",
    ("get", "/api/jobs/{job_id}/figures/{name}"): "image/png",
    ("get", "/api/runs/{run_id}/recording.rrd"): "application/x-rerun",
    ("get", "/api/jobs/{job_id}/recording.rrd"): "application/x-rerun",
    ("post", "/api/exports"): "application/zip",
}


@pytest.fixture(scope="module")
def doc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from estune.api.app import create_app

    s = make_settings(tmp_path_factory.mktemp("openapi"))
    return create_app(s, start_jobs=False).openapi()  # type: ignore[no-any-return]


def _resolve(doc: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        schema = doc["components"]["schemas"][name]
    return schema


def _typed(doc: dict[str, Any], schema: dict[str, Any]) -> bool:
    """An object with declared properties, or an array of them (not ``{}``, not a dict)."""
    schema = _resolve(doc, schema)
    if schema.get("type") == "array":
        return _typed(doc, schema.get("items") or {})
    return bool(schema.get("properties"))


def _operations(doc: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any]]]:
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            if method in ("get", "post", "put", "patch", "delete"):
                yield method, path, op


def test_every_json_operation_declares_a_typed_success_schema(doc: dict[str, Any]) -> None:
    untyped = []
    for method, path, op in _operations(doc):
        responses = op["responses"]
        ok = [c for c in ("200", "201", "202") if c in responses]
        if not ok:
            assert "204" in responses, (method, path, "no success response documented")
            continue
        content = responses[ok[0]].get("content") or {}
        if (method, path) in BINARY:
            assert BINARY[(method, path)] in content, (method, path, list(content))
        if content and "application/json" not in content:
            continue  # a binary or text answer, documented by its media type
        schema = (content.get("application/json") or {}).get("schema")
        if schema is None or not _typed(doc, schema):
            untyped.append(f"{method.upper()} {path}")
    assert not untyped, "operations whose JSON answer has no typed schema: " + ", ".join(untyped)


def test_documented_errors_use_the_error_body(doc: dict[str, Any]) -> None:
    assert "HTTPValidationError" not in doc["components"]["schemas"]  # FastAPI's default 422
    for method, path, op in _operations(doc):
        for code, resp in op["responses"].items():
            if code.startswith("4"):
                schema = resp["content"]["application/json"]["schema"]
                assert schema == {"$ref": "#/components/schemas/ErrorBody"}, (method, path, code)
    # the status the documented errors are built from
    err = _resolve(doc, {"$ref": "#/components/schemas/ErrorBody"})
    assert set(err["required"]) == {"detail", "errors"}


# ---- real answers against their schemas ----------------------------------------------------
def _strict(components: dict[str, Any]) -> dict[str, Any]:
    """The components with every model closed (additionalProperties false), so a key a route
    returns without declaring it fails validation here (the server itself keeps it)."""
    out = copy.deepcopy(components)
    for schema in out["schemas"].values():
        if schema.get("properties") and schema.get("additionalProperties", True) is True:
            schema["additionalProperties"] = False
    return out


class Checker:
    def __init__(self, doc: dict[str, Any]) -> None:
        self.doc = doc
        self.components = _strict(doc["components"])
        self.checked: set[tuple[str, str, int]] = set()
        self._routes = [(re.compile("^" + re.sub(r"\{[^}]+\}", "[^/]+", p) + "$"), p)
                        for p in doc["paths"]]

    def template(self, url: str) -> str:
        path = url.split("?", 1)[0]
        hits = [p for rx, p in self._routes if rx.match(path)]
        assert hits, f"{path} is not in the OpenAPI document"
        return min(hits, key=lambda p: p.count("{"))  # /api/runs/x/trace before /{run_id}

    def __call__(self, r: Any) -> Any:
        method = r.request.method.lower()
        path = self.template(str(r.request.url.path))
        op = self.doc["paths"][path][method]
        code = str(r.status_code)
        assert code in op["responses"], f"{method} {path}: status {code} is not documented"
        content = op["responses"][code].get("content") or {}
        media = r.headers.get("content-type", "").split(";")[0]
        assert media in content, f"{method} {path} {code}: {media} not in {list(content)}"
        schema = content[media].get("schema")
        if media == "application/json" and schema:
            root = {**schema, "components": self.components}
            errors = sorted(jsonschema.Draft202012Validator(root).iter_errors(r.json()),
                            key=lambda e: list(e.absolute_path))
            assert not errors, (f"{method} {path} {code}: " + "; ".join(
                f"{'/'.join(map(str, e.absolute_path))}: {e.message[:200]}"
                for e in errors[:5]))
        self.checked.add((method, path, r.status_code))
        return r


def test_real_answers_validate_against_their_declared_schemas(tmp_path: Path,
                                                              doc: dict[str, Any]) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    settings = make_settings(tmp_path)
    battery_dataset(samples=400)
    check = Checker(doc)
    with TestClient(create_app(settings)) as c:
        job_id = check(c.post("/api/jobs", json={"yaml": JOB_YAML})).json()["id"]
        for url in ("/api/health", "/api/models", "/api/models/battery", "/api/estimators",
                    "/api/estimators/ukf", "/api/datasets", "/api/examples/jobs",
                    "/api/datasets/battery-test?width=40", "/api/datasets/battery-soc-sim?width=30"):
            check(c.get(url))
        csv = "t,I,V\n0,1,3.7\n1,1,3.6\n2,1,3.5\n"
        mapping = '{"time": "t", "inputs": {"I": "I"}, "outputs": {"V": "V"}}'
        check(c.post("/api/datasets", files={"file": ("x.csv", csv)},
                     data={"name": "tiny", "mapping": mapping}))
        assert check(c.post("/api/datasets", files={"file": ("x.csv", csv)},
                            data={"name": "tiny", "mapping": mapping})).status_code == 409
        body = {"model": "battery", "dataset": "battery-test", "config": EKF_BATTERY,
                "width": 60}
        saved = check(c.post("/api/runs", json={**body, "save": True})).json()
        check(c.post("/api/runs", json={**body, "downsample": "lttb", "width": 30}))
        check(c.post("/api/runs", json={**body, "width": 1000}))  # nothing merged
        assert check(c.post("/api/runs", json={**body, "config": {"estimator": "mhe"}})
                     ).status_code == 422
        rid = saved["id"]
        for url in (f"/api/runs/{rid}", "/api/runs", f"/api/runs/{rid}/trace?width=20",
                    f"/api/runs/{rid}/trace?width=20&method=lttb", "/api/comparisons",
                    "/api/runs/nope", "/api/models/nope", "/api/datasets/battery-test?width=1"):
            check(c.get(url))
        t = check(c.post("/api/tunings", json={"name": "t1", "model": "battery",
                                              "config": EKF_BATTERY})).json()
        check(c.get("/api/tunings"))
        check(c.get(f"/api/tunings/{t['id']}"))
        check(c.get("/api/tuning"))
        for cfg in (EKF_BATTERY, {"estimator": "mhe", "solver": "ipopt"}):
            check(c.post("/api/exports/check", json={"config": cfg}))
        spring = (REPO_ROOT / "docs" / "examples" / "models" / "mass_spring.yaml").read_text()
        check(c.post("/api/models/validate", json={"text": spring}))
        check(c.post("/api/models/validate", json={"text": spring.replace("c*v", "c*w")}))
        check(c.post("/api/models", json={"text": spring}))
        check(c.get("/api/models/mass_spring"))
        assert check(c.post("/api/models", json={"text": spring.replace("c*v", "c.v")})
                     ).status_code == 422

        job = wait_final(c, job_id)
        assert job["status"] == "succeeded", job
        for url in ("/api/jobs", f"/api/jobs/{job_id}", f"/api/jobs/{job_id}/results",
                    f"/api/jobs/{job_id}/runs", f"/api/jobs/{job_id}/logs",
                    f"/api/jobs/{job_id}/figures", f"/api/jobs/{job_id}/report",
                    f"/api/runs?job_id={job_id}", f"/api/comparisons?job_id={job_id}"):
            check(c.get(url))
        check(c.post(f"/api/jobs/{job_id}/cancel"))
        with c.websocket_connect(f"/api/jobs/{job_id}/events") as ws:
            snap = ws.receive_json()
        rest = c.get(f"/api/jobs/{job_id}").json()
        logs = c.get(f"/api/jobs/{job_id}/logs").json()
        # one timestamp form (UTC, Z) over REST and the WebSocket
        assert snap["job"]["created_at"] == rest["created_at"] and rest["created_at"][-1] == "Z"
        assert snap["logs"][0]["ts"] == logs[0]["ts"] and logs[0]["ts"][-1] == "Z"
        results = c.get(f"/api/jobs/{job_id}/results").json()
        assert results["summary"] and results["runs"]  # the summary rows were checked
    assert len({(m, p) for m, p, _ in check.checked}) >= 25
