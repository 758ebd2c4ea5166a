"""Dashboard benchmarks, measured in chromium against a real ``estune serve`` on a free loopback
port: slider-to-updated-plot time on the Tune page (``tests/e2e/bench-slider.mjs``) and the Tune
page's first paint and first plotted trace on a cold server (``tests/e2e/bench-first-paint.mjs``)."""

from __future__ import annotations

import subprocess
from pathlib import Path

TITLE = "Dashboard: slider to updated plot, cold first paint, in the browser"
ROOT = Path(__file__).resolve().parents[1]


def _node(script: str, *args: str) -> str:
    out = subprocess.run(["node", f"tests/e2e/{script}", *args, "--markdown"],
                         cwd=ROOT, check=True, capture_output=True, text=True, timeout=900)
    return out.stdout.rstrip() + "\n"


def run(quick: bool = False) -> str:
    """The markdown sections printed by the browser benchmarks (need node, npm ci in frontend/,
    a built frontend/dist and /usr/bin/chromium)."""
    slider = _node("bench-slider.mjs", "--samples", "10" if quick else "30")
    cold = _node("bench-first-paint.mjs", "--runs", "1" if quick else "3")
    return slider + "\n" + cold
