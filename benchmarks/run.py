"""``make bench``: run the benchmark modules and assemble ``benchmarks/results.md``.

Each module in MODULES has ``TITLE`` and ``run(quick: bool) -> str`` (a markdown section). Its
output is written to ``benchmarks/sections/<module>.md``; ``results.md`` is a header (date,
machine, command) followed by every section file, so ``--only NAME`` re-runs one benchmark and
keeps the others' last results.

    python -m benchmarks.run                # everything
    python -m benchmarks.run --only filters # one module
    python -m benchmarks.run --quick        # small sizes, for a smoke test
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SECTIONS = HERE / "sections"
RESULTS = HERE / "results.md"
#: benchmark modules, in the order their sections appear in results.md
MODULES = ["filters", "dashboard", "api_bench", "control_bench", "mhe_bench", "nnmhe_bench",
           "export_bench", "tuning_bench", "soak_bench", "pf_bench", "cold_bench"]


def machine_note() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    return (f"{cpu}; nproc = {os.cpu_count()}; load average at the end {load} (shared "
            f"machine: timings vary with the load); Python {platform.python_version()}")


def assemble(command: str) -> str:
    order = {name: i for i, name in enumerate(MODULES)}
    files = sorted(SECTIONS.glob("*.md"), key=lambda p: (order.get(p.stem, len(order)), p.stem))
    head = ["# Benchmarks", "",
            (f"Generated {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC by `{command}` "
            "(`make bench`)."), "", f"Machine: {machine_note()}.", ""]
    body = [p.read_text().rstrip() + "\n" for p in files]
    return "\n".join(head) + "\n" + "\n".join(body)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", action="append", choices=MODULES,
                    help="run only this module (repeatable)")
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    args = ap.parse_args(argv)
    SECTIONS.mkdir(exist_ok=True)
    for name in args.only or MODULES:
        mod = importlib.import_module(f"benchmarks.{name}")
        print(f"{name}: {mod.TITLE}", flush=True)
        t0 = time.perf_counter()
        text = mod.run(quick=args.quick)
        (SECTIONS / f"{name}.md").write_text(
            text.rstrip() + f"\n\n_{name}: {time.perf_counter() - t0:.0f} s._\n")
    command = "python -m benchmarks.run" + "".join(f" --only {n}" for n in args.only or []) \
        + (" --quick" if args.quick else "")
    RESULTS.write_text(assemble(command))
    print(f"wrote {RESULTS.relative_to(HERE.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
