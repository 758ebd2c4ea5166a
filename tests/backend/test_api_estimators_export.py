"""GET /api/estimators says which estimators POST /api/exports can export (the dashboard's
Export C button is disabled, with the reason, for the others)."""

from __future__ import annotations

from typing import Any

from service_fixtures import *


def test_estimators_say_whether_they_export(client: Any) -> None:
    rows = {e["name"]: e for e in client.get("/api/estimators").json()}
    assert all(isinstance(r["exportable"], bool) for r in rows.values())
    for name in ("ekf", "ukf"):
        assert rows[name]["exportable"] is True and rows[name]["export_reason"] is None
    # least squares identifies parameters: there is no filter to export
    for name in ("ls", "rls"):
        assert rows[name]["exportable"] is False
        assert "export" in rows[name]["export_reason"]
        assert not rows[name]["export_reason"].startswith("config.")
    one = client.get("/api/estimators/rls").json()
    assert one["exportable"] is False and one["export_reason"] == rows["rls"]["export_reason"]


def test_export_flag_agrees_with_the_export_endpoint(client: Any) -> None:
    """An estimator flagged not exportable is refused by POST /api/exports with 422."""
    rows = client.get("/api/estimators").json()
    refused = [r["name"] for r in rows if not r["exportable"]]
    assert refused
    for name in refused:
        r = client.post("/api/exports", json={"tuning": {"model": "battery", "config": {"estimator": name}}})
        assert r.status_code == 422, (name, r.text)
        assert r.json()["detail"].startswith("config.estimator:")
