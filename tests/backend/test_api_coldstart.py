"""A fresh server process answers its first requests without importing torch (or the other
heavy libraries that only some routes need). Start-up time is measured in benchmarks/."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

PROBE = """
import json, sys
from fastapi.testclient import TestClient
from estune.api.app import create_app
from estune.settings import Settings
s = Settings(data_dir=sys.argv[1], frontend_dist=sys.argv[1] + "/none")
with TestClient(create_app(s)) as c:
    codes = [c.get(p).status_code for p in ("/api/health", "/api/datasets", "/api/jobs", "/")]
heavy = [m for m in ("torch", "matplotlib", "rerun", "viser", "distributed", "optuna")
         if m in sys.modules]
print(json.dumps({"codes": codes, "heavy": heavy}))
"""


def test_server_start_does_not_import_heavy_libraries(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-c", PROBE, str(tmp_path)], capture_output=True,
                       text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["codes"] == [200, 200, 200, 200]
    assert out["heavy"] == []
