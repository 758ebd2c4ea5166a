"""compose.yaml validates against the Compose specification (offline, check-jsonschema) and
wires what the service needs: PostgreSQL, a Dask scheduler, two workers, the API published on
loopback only with a token, shared data volumes, Dockerfiles whose inputs exist."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "compose.yaml"


def _tool() -> str:
    exe = Path(sys.executable).with_name("check-jsonschema")
    found = str(exe) if exe.exists() else shutil.which("check-jsonschema")
    if not found:
        pytest.skip("check-jsonschema is not installed")
    return found


def test_compose_file_validates_against_the_compose_spec() -> None:
    r = subprocess.run([_tool(), "--builtin-schema", "vendor.compose-spec", str(COMPOSE)],
                       check=False, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_compose_rejects_a_broken_file(tmp_path: Path) -> None:
    bad = tmp_path / "compose.yaml"
    bad.write_text("services:\n  api:\n    ports: 8000\n    build: {context: [1]}\n")
    r = subprocess.run([_tool(), "--builtin-schema", "vendor.compose-spec", str(bad)],
                       check=False, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0  # the validation can fail, so passing above means something


def test_compose_services_volumes_and_exposure() -> None:
    doc = yaml.safe_load(COMPOSE.read_text())
    services = doc["services"]
    assert {"api", "postgres", "scheduler", "worker-1", "worker-2"} <= set(services)
    api = services["api"]
    assert api["ports"] == ["127.0.0.1:8000:8000"]
    for name, svc in services.items():
        if name != "api":
            assert "ports" not in svc, f"{name} must not be published"
    env = api["environment"]
    assert env["ESTUNE_DASK_ADDRESS"] == "tcp://scheduler:8786"
    assert "ESTUNE_API_TOKEN" in env and env["ESTUNE_DATABASE_URL"].startswith(
        "postgresql+psycopg://")
    for w in ("worker-1", "worker-2"):
        assert "tcp://scheduler:8786" in services[w]["command"]
        assert "data:/data" in services[w]["volumes"]
    assert "data:/data" in api["volumes"]
    assert set(doc["volumes"]) == {"pgdata", "data"}


@pytest.mark.parametrize("dockerfile", sorted((ROOT / "docker").glob("*.Dockerfile")),
                         ids=lambda p: p.name)
def test_dockerfile_inputs_exist(dockerfile: Path) -> None:
    text = dockerfile.read_text()
    for src in re.findall(r"^COPY (?!--from)(\S+(?: \S+)*?) \S+$", text, flags=re.MULTILINE):
        for part in src.split():
            assert (ROOT / part.rstrip("/")).exists(), part
    ignore = dockerfile.with_name(dockerfile.name + ".dockerignore")
    assert ignore.is_file() and ".venv" in ignore.read_text()


def test_compose_builds_reference_existing_dockerfiles() -> None:
    doc = yaml.safe_load(COMPOSE.read_text())
    for svc in doc["services"].values():
        if "build" in svc:
            assert (ROOT / svc["build"]["dockerfile"]).is_file()
