"""Dashboard benchmark: slider-to-updated-plot time on the Tune page, measured in chromium by
``tests/e2e/bench-slider.mjs`` (a real ``estune serve`` on a free loopback port)."""

from __future__ import annotations

import subprocess
from pathlib import Path

TITLE = "Dashboard: EKF R slider to updated plot, in the browser"
ROOT = Path(__file__).resolve().parents[1]


def run(quick: bool = False) -> str:
    """The markdown section printed by the browser benchmark (needs node, npm ci in frontend/,
    a built frontend/dist and /usr/bin/chromium)."""
    samples = "10" if quick else "30"
    out = subprocess.run(["node", "tests/e2e/bench-slider.mjs", "--samples", samples, "--markdown"],
                         cwd=ROOT, check=True, capture_output=True, text=True, timeout=900)
    return out.stdout
