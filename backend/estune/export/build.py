"""Build an export once to measure it: .text bytes, stack use of its step, time per step.

Every export has the same layout: a hand-written wrapper ``<prefix>.c/.h``, one
CasADi-generated file ``<gen>.c/.h`` and ``example.c`` (CSV in, CSV out, ``--bench N`` prints
``step_ns``/``state_bytes``), so one function measures them all.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from .source import ExportError

#: flags every export is checked and measured with
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Werror")


#: functions of a generated file that describe it and are not on the step's path
METADATA = ("_casadi_version", "_int_size", "_real_size", "_checkout", "_release", "_incref",
            "_decref", "_n_in", "_n_out", "_default_in", "_name_in", "_name_out",
            "_sparsity_in", "_sparsity_out", "_work", "_work_bytes")


def run(cmd: list[str], cwd: Path) -> str:
    """Run a build tool; its stderr becomes an ``ExportError`` on failure."""
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ExportError(f"build: {' '.join(cmd)} failed: {proc.stderr.strip()[:2000]}")
    return proc.stdout


def measure_build(out: Path, cc: str, bench_steps: int, prefix: str, gen: str,
                  own_functions: tuple[str, ...] = ()) -> dict[str, Any]:
    """Build a copy of the export in ``out`` with ``-fstack-usage`` and run its benchmark.

    Stack use is the sum of the frames of ``<prefix>_step``, ``own_functions`` of the wrapper
    and every function of the generated file besides its metadata queries (an upper bound of
    the deepest call chain; gcc's clones such as ``f2.constprop`` count under their name)."""
    size = shutil.which("size")
    with tempfile.TemporaryDirectory(prefix="estune-export-") as tmp:
        d = Path(tmp)
        for f in (f"{prefix}.c", f"{prefix}.h", f"{gen}.c", f"{gen}.h", "example.c",
                  "data.csv"):
            shutil.copy(out / f, d / f)
        objs = [f"{prefix}.o", f"{gen}.o"]
        for src in (f"{prefix}.c", f"{gen}.c", "example.c"):
            run([cc, *CFLAGS, "-fstack-usage", "-c", src], d)
        run([cc, *CFLAGS, "-o", "example", "example.o", *objs, "-lm"], d)
        text: dict[str, int] = {}
        if size:
            for line in run([size, *objs], d).splitlines()[1:]:
                parts = line.split()
                text[parts[-1]] = int(parts[0])
        stack: dict[str, int] = {}
        wanted = {f"{prefix}_step", *own_functions}
        for su, everything in ((f"{prefix}.su", False), (f"{gen}.su", True)):
            for line in (d / su).read_text().splitlines() if (d / su).exists() else []:
                parts = line.rsplit("\t", 2)
                if len(parts) != 3 or not parts[1].isdigit():
                    continue
                # "file:line:col:name[.constprop.isra...]": gcc's clones keep the name
                name = parts[0].rsplit(":", 1)[-1].split(".")[0]
                if name in wanted or (everything and not name.endswith(METADATA)):
                    stack[name] = max(stack.get(name, 0), int(parts[1]))
        bench = run(["./example", "data.csv", "--bench", str(bench_steps)], d)
        fields = dict(li.split(",", 1) for li in bench.splitlines() if "," in li)
    return {"compiler": cc, "cflags": " ".join(CFLAGS), "text_bytes": sum(text.values()),
            "text_bytes_by_object": text, "stack_bytes": sum(stack.values()),
            "stack_bytes_by_function": stack, "step_ns": float(fields["step_ns"]),
            "step_cpu_ns": float(fields["step_cpu_ns"]) if "step_cpu_ns" in fields else None,
            "bench_steps": bench_steps, "state_bytes": int(fields["state_bytes"])}


def python_per_sample(model: Any, dataset: Any, config: Any) -> float | None:
    """Wall time per sample of the Python estimator on the export's dataset (one run, setup
    such as compiling or loading the compiled step excluded)."""
    from estune import estimators

    try:
        return float(estimators.run(model, dataset, config).time_per_sample_s)
    except Exception:  # the comparison is informative only; the export stands without it
        return None


def measured_text(m: dict[str, Any] | None, prefix: str, stack_note: str) -> str:
    """The README's measured section."""
    if not m:
        return "Not measured (no C compiler at export time): run `make report` and `make bench`."
    py = m.get("python_per_sample_s")
    python_line = ([f"- the Python estimator (estune `estimators.run`, setup excluded) on the "
                    f"same data, same machine: {py * 1e9:.0f} ns per sample"] if py else [])
    return "\n".join([
        f"- `sizeof({prefix}_state)`: {m['state_bytes']} bytes (all the memory the estimator "
        "uses besides the stack)",
        f"- code size: {m['text_bytes']} bytes of .text "
        f"({', '.join(f'{k}: {v}' for k, v in m['text_bytes_by_object'].items())}; `size`)",
        f"- stack use of `{prefix}_step`: {m['stack_bytes']} bytes "
        f"({_largest(m['stack_bytes_by_function'])}; `-fstack-usage`, {stack_note})",
        f"- time per step: {m['step_ns']:.1f} ns wall"
        + (f", {m['step_cpu_ns']:.1f} ns CPU" if m.get("step_cpu_ns") else "")
        + f" ({m['bench_steps']} steps cycling over data.csv, `./example data.csv --bench N`, "
        "one core of the export machine)",
        *python_line])


def _largest(frames: dict[str, int], n: int = 4) -> str:
    top = sorted(frames.items(), key=lambda kv: -kv[1])
    text = ", ".join(f"{k}: {v}" for k, v in top[:n])
    return text + (f", {len(top) - n} more in manifest.json" if len(top) > n else "")
