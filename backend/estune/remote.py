"""The command lines' side of a running server: one job followed to its end, an error answer in
one line. ``estune submit`` and ``estune tune --server`` use it."""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import typer


def detail(r: Any) -> str:
    """The ``detail`` of an error answer (``HTTP <code>`` when it is not JSON)."""
    try:
        return str(r.json().get("detail", r.text))
    except json.JSONDecodeError:
        return f"HTTP {r.status_code}"


def follow(c: Any, job_id: str) -> str:
    """Poll the job until it ends, printing progress and new log lines."""
    seen = 0
    last = ""
    while True:
        job = c.get(f"/api/jobs/{job_id}").json()
        logs = c.get(f"/api/jobs/{job_id}/logs", params={"after": seen}).json()
        for line in logs:
            typer.echo(f"  {line['message']}")
            seen = max(seen, line["id"])
        p = job["progress"]
        line = (f"{job['status']}: {p['succeeded']}/{p['total']} done, {p['failed']} failed, "
                f"{p['running']} running")
        if line != last:
            typer.echo(line)
            last = line
        if job["status"] in ("succeeded", "failed", "cancelled"):
            if job.get("error"):
                typer.echo(f"error: {job['error']}", err=True)
            return str(job["status"])
        sys.stdout.flush()
        time.sleep(1.0)
