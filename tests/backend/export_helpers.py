"""Shared by the C export tests: build an export with the issue's flags, run its example
program and compare its estimates with the Python estimator's trace."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from estune import estimators
from estune.estimators.compiled import compiler
from estune.export import resolve
from estune.export.build import CFLAGS
from estune.export.c_export import prepare

#: the dataset fields a copy with other measurements keeps
_KEPT = ("t", "U", "input_names", "output_names", "X", "state_names", "units", "provenance",
         "meta")


def build_example(export_dir: Path, prefix: str, gen: str) -> None:
    """Compile the export with the issue's flags (not its Makefile) into ``example``."""
    cc = compiler()
    assert cc is not None
    for src in (f"{prefix}.c", f"{gen}.c", "example.c"):
        subprocess.run([cc, *CFLAGS, "-c", src], cwd=export_dir, check=True,
                       capture_output=True)
    subprocess.run([cc, *CFLAGS, "-o", "example", "example.o", f"{prefix}.o", f"{gen}.o",
                    "-lm"], cwd=export_dir, check=True, capture_output=True)


def run_example(export_dir: Path, csv: str = "data.csv") -> np.ndarray:
    """The example's output on ``csv``: rows of k, the states, status."""
    proc = subprocess.run(["./example", csv], cwd=export_dir, check=True,
                          capture_output=True, text=True)
    rows = proc.stdout.strip().splitlines()
    return np.array([[float(v) for v in r.split(",")] for r in rows[1:]])


def assert_matches(C: np.ndarray, trace: Any, tol: float) -> None:
    """C output equals the trace: sample index, estimates to ``tol`` relative to each
    state's range, status bits exactly."""
    assert C.shape == (trace.T, trace.x_hat.shape[1] + 2)
    np.testing.assert_array_equal(C[:, 0], np.arange(trace.T))
    scale = np.maximum(np.abs(trace.x_hat).max(axis=0), 1e-300)
    err = np.abs(C[:, 1:-1] - trace.x_hat) / scale
    assert err.max() <= tol, f"max relative deviation {err.max():.3g} per state {err.max(0)}"
    assert trace.status is not None
    np.testing.assert_array_equal(C[:, -1].astype(int), trace.status)


def with_measurements(ds: Any, Z: np.ndarray, name: str = "battery-holes") -> Any:
    """A copy of dataset ``ds`` named ``name`` with measurements ``Z``."""
    return type(ds)(**{**{f: getattr(ds, f) for f in _KEPT}, "name": name, "Z": Z})


def run_with_holes(export_dir: Path, src: Path,
                   holes: list[tuple[Any, float]]) -> tuple[np.ndarray, Any]:
    """The built example and the Python estimator of ``src`` on its (single-input,
    single-output) dataset with ``Z[index] = value`` for each hole: (C output, trace)."""
    p = prepare(resolve(str(src)))
    ds = p.dataset
    Z = np.array(ds.Z, float)
    for index, value in holes:
        Z[index] = value
    lines = (export_dir / "data.csv").read_text().splitlines()
    rows = [lines[0]] + [f"{float(u)!r},{float(z)!r}" for u, z in zip(ds.U[:, 0], Z[:, 0],
                                                                     strict=True)]
    (export_dir / "holes.csv").write_text("\n".join(rows) + "\n")
    return (run_example(export_dir, "holes.csv"),
            estimators.run(p.model, with_measurements(ds, Z), p.config))


def cli_export_measured(args: list[str], out: Path, prefix: str,
                        gen: str) -> tuple[dict[str, Any], str]:
    """``estune export ARGS --out OUT`` (measuring the build): checks it wrote every file of a
    C export and measured size, stack and time; returns (manifest, README text)."""
    from estune.export.cli import app
    from typer.testing import CliRunner

    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    for f in (f"{prefix}.h", f"{prefix}.c", f"{gen}.c", f"{gen}.h", "example.c", "Makefile",
              "README.md", "manifest.json", "data.csv"):
        assert (out / f).is_file(), f
    manifest = json.loads((out / "manifest.json").read_text())
    m = manifest["measured"]
    assert m["text_bytes"] > 0 and m["stack_bytes"] > 0 and m["step_ns"] > 0
    assert m["python_per_sample_s"] > 0  # the Python estimator on the same data, for scale
    readme = (out / "README.md").read_text()
    assert f"{m['text_bytes']} bytes of .text" in readme
    return manifest, readme


def assert_makefile_builds(export_dir: Path) -> None:
    """The export's own Makefile builds the example (with its strict flags)."""
    proc = subprocess.run(["make", "-s", "example"], cwd=export_dir, capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 0, proc.stderr
