"""/api/models for user model files: add, validate, delete, collisions, the token, a restart,
and a quick run that follows an edited model."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import client, make_settings, settings  # noqa: F401 - fixtures

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "models" / "mass_spring.yaml"
TOKEN = "s3cret-token-for-models"


def _text(**replace: str) -> str:
    text = EXAMPLE.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


def _models_dir(settings: Any) -> Path:  # noqa: F811 - the fixture's value
    return Path(settings.data_dir) / "models"


def test_add_list_describe_delete(client: Any, settings: Any) -> None:  # noqa: F811
    r = client.post("/api/models", json={"text": EXAMPLE.read_text()})
    assert r.status_code == 201, r.text
    info = r.json()
    assert info["name"] == "mass_spring" and info["source"] == "user"
    assert info["text"] == EXAMPLE.read_text()
    assert [s["name"] for s in info["states"]] == ["x", "v", "k"]
    assert info["params"] == {"m": 1.0, "c": 0.5}
    assert (_models_dir(settings) / "mass_spring.yaml").read_text() == EXAMPLE.read_text()
    listed = {m["name"]: m for m in client.get("/api/models").json()}
    assert listed["mass_spring"]["source"] == "user" and listed["battery"]["source"] == "builtin"
    assert listed["battery"].get("text") is None
    assert client.get("/api/models/mass_spring").json()["title"].startswith("Mass-spring")
    # a second add without overwrite conflicts; with it, the new text replaces the old
    r = client.post("/api/models", json={"text": EXAMPLE.read_text()})
    assert r.status_code == 409 and r.json()["detail"].startswith("name:")
    r = client.post("/api/models", json={"text": _text(**{"value: 0.5": "value: 0.8"}),
                                         "overwrite": True})
    assert r.status_code == 201 and r.json()["params"]["c"] == 0.8
    assert client.delete("/api/models/mass_spring").status_code == 204
    assert client.get("/api/models/mass_spring").status_code == 404
    assert client.delete("/api/models/mass_spring").status_code == 404
    assert not (_models_dir(settings) / "mass_spring.yaml").exists()


def test_bad_file_is_422_naming_the_line_and_stores_nothing(client: Any,  # noqa: F811
                                                            settings: Any) -> None:  # noqa: F811
    r = client.post("/api/models", json={"text": _text(**{"c*v": "c*w"})})
    assert r.status_code == 422
    body = r.json()
    assert body["detail"].startswith("text: line 17: rhs.v: unknown name 'w'"), body
    assert body["errors"][0]["field"] == "text.rhs.v"
    assert not _models_dir(settings).exists() or not any(_models_dir(settings).iterdir())
    assert "mass_spring" not in [m["name"] for m in client.get("/api/models").json()]
    r = client.post("/api/models", json={"text": "x" * 80_000})
    assert r.status_code == 422 and "text" in r.json()["detail"]
    r = client.post("/api/models", json={"text": "a: &x [1]\nb: *x\n"})
    assert r.status_code == 422 and "anchors" in r.json()["detail"]


def test_names_of_builtins_are_refused(client: Any) -> None:  # noqa: F811
    r = client.post("/api/models", json={"text": _text(mass_spring="battery")})
    assert r.status_code == 409 and "built-in" in r.json()["detail"]
    r = client.delete("/api/models/battery")
    assert r.status_code == 409 and "built-in" in r.json()["detail"]
    assert client.delete("/api/models/nope").status_code == 404


def test_validate_stores_nothing_and_lists_every_problem(client: Any,  # noqa: F811
                                                         settings: Any) -> None:  # noqa: F811
    ok = client.post("/api/models/validate", json={"text": EXAMPLE.read_text()}).json()
    assert ok["ok"] is True and ok["errors"] == []
    assert ok["model"]["name"] == "mass_spring" and ok["model"]["source"] == "user"
    assert "mass_spring" not in [m["name"] for m in client.get("/api/models").json()]
    bad = client.post("/api/models/validate",
                      json={"text": _text(**{"c*v": "c.v", "x_meas: x": "x_meas: q"})}).json()
    assert bad["ok"] is False and bad["model"] is None
    assert [(e["line"], e["field"]) for e in bad["errors"]] == [(17, "rhs.v"),
                                                                (20, "output.x_meas")]
    assert "attribute access" in bad["errors"][0]["message"]
    clash = client.post("/api/models/validate", json={"text": _text(mass_spring="battery")})
    assert clash.json()["errors"][0] == {"line": 1, "field": "name", "message":
                                         "'battery' is a built-in model; choose another name"}
    assert not _models_dir(settings).exists()


def test_write_routes_need_the_token_when_set(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    with TestClient(create_app(make_settings(tmp_path, api_token=TOKEN))) as c:
        assert c.post("/api/models", json={"text": EXAMPLE.read_text()}).status_code == 401
        assert c.post("/api/models/validate",
                      json={"text": EXAMPLE.read_text()}).status_code == 401
        auth = {"Authorization": f"Bearer {TOKEN}"}
        assert c.post("/api/models", json={"text": EXAMPLE.read_text()},
                      headers=auth).status_code == 201
        assert c.delete("/api/models/mass_spring").status_code == 401
        assert c.get("/api/models/mass_spring").status_code == 200  # reads stay open
        assert c.delete("/api/models/mass_spring", headers=auth).status_code == 204


def test_user_models_survive_a_restart(tmp_path: Path) -> None:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    s = make_settings(tmp_path)
    with TestClient(create_app(s)) as c:
        assert c.post("/api/models", json={"text": EXAMPLE.read_text()}).status_code == 201
    # a fresh process reads the data dir anew (the registry is per process)
    import os
    import subprocess
    import sys

    code = ("from estune.api.app import create_app; from estune.settings import Settings;"
            "from fastapi.testclient import TestClient\n"
            "with TestClient(create_app(Settings(), start_jobs=False)) as c:\n"
            "    print(c.get('/api/models/mass_spring').json()['source'])")
    env = {**os.environ, "ESTUNE_DATA_DIR": str(s.data_dir)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=180, check=True)
    assert out.stdout.strip().splitlines()[-1] == "user"


def test_quick_run_follows_an_edited_user_model(client: Any) -> None:  # noqa: F811
    from estune.data.registry import save_dataset
    from estune.data.schema import Dataset
    from estune.models.declarative import declare

    model = declare(EXAMPLE.read_text())()
    T = 300
    F = np.repeat(np.random.default_rng(0).uniform(-5, 5, T // 30), 30)[:, None]
    X = model.simulate(np.array([0.05, 0.0, 100.0]), F)
    Z = X[:, :1] + 1e-3 * np.random.default_rng(1).standard_normal((T, 1))
    save_dataset(Dataset("spring-api", np.arange(T) * 0.01, F, Z, ["F"], ["x_meas"], X=X,
                         state_names=["x", "v", "k"]))
    assert client.post("/api/models", json={"text": EXAMPLE.read_text()}).status_code == 201
    body = {"model": "mass_spring", "dataset": "spring-api", "width": 50,
            "config": {"estimator": "ekf", "x0": [0.0, 0.0, 60.0], "P0": [1e-2, 1e-1, 1e3],
                       "Q": [1e-10, 1e-8, 1e-6], "R": [1e-6], "jit": False}}
    r1 = client.post("/api/runs", json=body)
    assert r1.status_code == 200, r1.text
    edited = _text(**{"x_meas: x": "x_meas: 2*x"})
    assert client.post("/api/models", json={"text": edited, "overwrite": True}).status_code == 201
    r2 = client.post("/api/runs", json=body)
    assert r2.status_code == 200, r2.text

    def k_end(r: Any) -> float:
        ch = next(c for c in r.json()["traces"]["channels"] if c["name"] == "estimate:k")
        return float(ch["y"][-1])

    # the edited output map halves the position the filter infers: k is no longer ~100
    assert abs(k_end(r1) - 100.0) < 5.0
    assert abs(k_end(r2) - k_end(r1)) > 1.0
    assert r1.json()["metrics"] != r2.json()["metrics"]


@pytest.mark.parametrize("path", ["/api/models", "/api/models/validate"])
def test_unknown_keys_are_refused(client: Any, path: str) -> None:  # noqa: F811
    r = client.post(path, json={"text": EXAMPLE.read_text(), "colour": "red"})
    assert r.status_code == 422 and "colour" in r.json()["detail"]
