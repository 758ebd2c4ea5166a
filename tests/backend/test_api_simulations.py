"""POST /api/simulations: the generic simulator over HTTP (detail like GET /api/datasets/{name},
save_as, 409, 422 naming the field, the sample cap checked before simulating, model_text)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from service_fixtures import *
from service_fixtures import make_settings
from test_simulate_model import MASS_SPRING

SPEC = {"model": "battery", "duration": 3600.0, "x0": {"SOC": 0.8, "U_p": 0.0},
        "inputs": {"i": {"kind": "steps", "times": [600.0], "values": [1.0]}},
        "parameters": {"R_s": {"kind": "ramp", "t0": 0.0, "t1": 3600.0, "end": 0.06}}}


def test_simulation_answers_the_dataset_detail(client: Any) -> None:
    r = client.post("/api/simulations", json={"spec": SPEC, "seed": 2, "noise": 0.001,
                                              "width": 40})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["source"] == "simulated" and "saved_as" not in d
    assert d["samples"] == 361 and d["dt"] == 10.0
    assert [c["name"] for c in d["outputs"]] == ["U_t"]
    assert d["model_params"]["battery"]["C_n"] > 0
    prov = d["provenance"]
    assert prov["generator"] == "model" and prov["seed"] == 2
    assert prov["noise_std"]["U_t"] > 0 and prov["options"]["parameters"]["R_s"]["end"] == 0.06
    p = d["preview"]
    assert p["downsampled"] and len(p["t"]) == 40
    rs = next(c for c in p["channels"] if c["name"] == "R_s" and c["role"] == "truth")
    assert min(rs["lo"]) == pytest.approx(0.05) and max(rs["hi"]) == pytest.approx(0.06)
    again = client.post("/api/simulations", json={"spec": SPEC, "seed": 2, "noise": 0.001})
    assert again.json()["checksum"] == d["checksum"]  # seeded: the same request, the same data
    other = client.post("/api/simulations", json={"spec": SPEC, "seed": 3, "noise": 0.001})
    assert other.json()["checksum"] != d["checksum"]


def test_save_as_stores_it_and_409_unless_overwrite(client: Any) -> None:
    body = {"spec": SPEC, "seed": 1, "noise": 0.001, "save_as": "sim-cell"}
    r = client.post("/api/simulations", json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["name"] == "sim-cell" and d["saved_as"] == "sim-cell" and d["source"] == "imported"
    stored = client.get("/api/datasets/sim-cell").json()
    assert stored["checksum"] == d["checksum"]
    assert stored["provenance"]["options"] == d["provenance"]["options"]
    r = client.post("/api/simulations", json=body)
    assert r.status_code == 409 and r.json()["detail"].startswith("name:")
    r = client.post("/api/simulations", json={**body, "seed": 5, "overwrite": True})
    assert r.status_code == 200
    assert client.get("/api/datasets/sim-cell").json()["provenance"]["seed"] == 5


@pytest.mark.parametrize(("spec", "field"), [
    ({**SPEC, "inputs": {"i": {"kind": "wobble"}}}, "spec.inputs.i.kind"),
    ({**SPEC, "inputs": {"nope": 1}}, "spec.inputs.nope"),
    ({**SPEC, "model": "no_such_model"}, "spec.model"),
    ({**SPEC, "colour": "red"}, "spec.colour"),
    ({"duration": 10.0}, "spec.model"),
    ({**SPEC, "parameters": {"SOC": 0.5}}, "spec.parameters.SOC"),
])
def test_bad_spec_is_422_naming_the_field(client: Any, spec: dict[str, Any],
                                          field: str) -> None:
    r = client.post("/api/simulations", json={"spec": spec})
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["errors"][0]["field"] == field
    assert body["detail"].startswith(field + ":") and "Traceback" not in r.text


def test_bad_body_fields_are_422(client: Any) -> None:
    assert client.post("/api/simulations", json={"spec": SPEC, "noise": -1}).status_code == 422
    r = client.post("/api/simulations", json={"spec": SPEC, "save_as": "Bad Name"})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "save_as"


@pytest.fixture
def small_client(tmp_path: Path) -> Iterator[Any]:
    from estune.api.app import create_app
    from fastapi.testclient import TestClient

    with TestClient(create_app(make_settings(tmp_path, max_quick_samples=500))) as c:
        yield c


def test_over_the_sample_limit_is_rejected_before_simulating(
        small_client: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import estune.data.simulate_model as sm

    def boom(*a: Any, **k: Any) -> Any:
        raise AssertionError("simulated although over the limit")

    monkeypatch.setattr(sm, "run_plan", boom)
    r = small_client.post("/api/simulations", json={"spec": {**SPEC, "duration": 5000 * 10.0}})
    assert r.status_code == 422, r.text
    assert r.json()["errors"][0]["field"] == "spec.duration"
    assert "5001 samples" in r.json()["detail"] and "500" in r.json()["detail"]


def test_model_text_simulates_an_unsaved_declaration(client: Any) -> None:
    spec = {"duration": 2.0, "x0": {"x": 0.1},
            "inputs": {"F": {"kind": "chirp", "amplitude": 1.0, "f0": 0.5, "f1": 3.0}},
            "parameters": {"k": {"kind": "steps", "times": [1.0], "values": [150.0]}}}
    r = client.post("/api/simulations", json={"spec": spec, "model_text": MASS_SPRING,
                                              "save_as": "spring-sim"})
    assert r.status_code == 200, r.text
    d = r.json()
    assert [s["name"] for s in d["states"]] == ["x", "v", "k"]
    assert d["provenance"]["model"] == "mass_spring_sim"
    assert d["provenance"]["model_text"] == MASS_SPRING
    from estune.data.registry import load_dataset
    from estune.models import model_names

    assert "mass_spring_sim" not in model_names()  # simulated, not registered
    ds = load_dataset("spring-sim")
    k = ds.X[:, ds.state_names.index("k")]  # type: ignore[index]
    np.testing.assert_array_equal(k, np.where(ds.t >= 1.0, 150.0, 100.0))

    bad = MASS_SPRING.replace("v: (F - c*v - k*x)/m", "v: (F - c*v - k*x)/mass")
    r = client.post("/api/simulations", json={"spec": spec, "model_text": bad})
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"].startswith("model_text")
    assert "mass" in r.json()["detail"]
    r = client.post("/api/simulations", json={"spec": {**spec, "model": "battery"},
                                              "model_text": MASS_SPRING})
    assert r.status_code == 422 and r.json()["errors"][0]["field"] == "spec.model"


JOB = """\
job: sim-model-service
model: {name: battery}
dataset:
  simulate: model
  options:
    duration: 3600
    x0: {SOC: 0.8, U_p: 0.0}
    inputs: {i: {kind: random_walk, std: 0.5, hold: 60, start: 1.0, lower: -2, upper: 2}}
noise: [0.001]
x0: {fixed: [0.0, 0.75, 0.05, 0.05, 500.0]}
estimators:
  - {estimator: ekf, match_noise: true,
     config: {P0: [1.0e-4, 1.0e-2, 1.0e-8, 1.0e-8, 1.0], Q: [1.0e-8, 1.0e-10, 1.0e-14, 1.0e-14,
              1.0e-8], R: [1.0e-4]}}
metrics: {variables: [SOC]}
"""


def test_a_job_simulating_the_model_runs_in_the_service(client: Any) -> None:
    from service_fixtures import wait_final

    r = client.post("/api/jobs", json={"yaml": JOB})
    assert r.status_code == 201, r.text
    job = wait_final(client, r.json()["id"])
    assert job["status"] == "succeeded", client.get(f"/api/jobs/{job['id']}/logs").json()
    runs = client.get(f"/api/jobs/{job['id']}/runs").json()
    assert [x["status"] for x in runs] == ["succeeded"], runs
    assert runs[0]["metrics"]["rmse"]["SOC"] < 5e-3  # started 0.05 off
    bad = JOB.replace("kind: random_walk", "kind: wobble")
    r = client.post("/api/jobs", json={"yaml": bad})
    assert r.status_code == 422
    assert r.json()["detail"].startswith("dataset.options.inputs.i.kind: unknown profile")
