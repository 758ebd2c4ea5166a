"""Read endpoints, error format and the front page of the service."""

from __future__ import annotations

from typing import Any

from service_fixtures import *
from service_fixtures import battery_dataset, make_settings


def test_models_lists_registered_models(client: Any) -> None:
    from estune.models import model_names

    r = client.get("/api/models")
    assert r.status_code == 200
    names = [m["name"] for m in r.json()]
    assert names == model_names()
    battery = client.get("/api/models/battery").json()
    assert [s["name"] for s in battery["states"]] == ["U_p", "SOC", "R_s", "R_p", "C_p"]


def test_unknown_model_is_json_404_naming_the_field(client: Any) -> None:
    r = client.get("/api/models/no-such-model")
    assert r.status_code == 404
    body = r.json()
    assert body["detail"].startswith("model:")
    assert "Traceback" not in r.text


def test_estimators_carry_config_json_schema(client: Any) -> None:
    from estune.estimators import estimator_names

    rows = client.get("/api/estimators").json()
    assert [e["name"] for e in rows] == estimator_names()
    ekf = client.get("/api/estimators/ekf").json()
    assert ekf["quick"] is True
    assert {"P0", "Q", "R"} <= set(ekf["schema"]["properties"])


def test_datasets_list_and_detail_with_preview(client: Any) -> None:
    ds = battery_dataset(samples=500)
    rows = client.get("/api/datasets").json()
    row = next(r for r in rows if r["name"] == "battery-test")
    assert row["samples"] == 500 and "path" not in row
    d = client.get("/api/datasets/battery-test", params={"width": 50}).json()
    assert d["checksum"] == ds.checksum()
    p = d["preview"]
    assert p["downsampled"] and len(p["t"]) == 50
    soc = next(c for c in p["channels"] if c["name"] == "SOC" and c["role"] == "truth")
    j = ds.state_names.index("SOC")
    # each bucket's envelope brackets the true values of its samples
    assert min(soc["lo"]) <= ds.X[:, j].min() + 1e-6 and max(soc["hi"]) >= ds.X[:, j].max() - 1e-6
    assert client.get("/api/datasets/nope").status_code == 404
    assert client.get("/api/datasets/..%2Fetc").status_code in (404, 422)


def test_front_page_without_built_frontend_links_docs(client: Any) -> None:
    r = client.get("/")
    assert r.status_code == 200 and "/docs" in r.text
    assert client.get("/docs").status_code == 200
    assert "/api/runs" in client.get("/openapi.json").json()["paths"]


def test_front_page_serves_built_frontend(tmp_path: Any) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<html>dashboard</html>")
    (dist / "assets" / "app.js").write_text("console.log(1)")
    s = make_settings(tmp_path)
    s.frontend_dist = dist
    with TestClient(create_app(s)) as c:
        assert "dashboard" in c.get("/").text
        assert c.get("/assets/app.js").text == "console.log(1)"
        assert "dashboard" in c.get("/jobs/abc").text  # client-side route
        assert c.get("/api/models").status_code == 200
        assert c.get("/api/nope").status_code == 404
