"""What every C export (EKF/UKF, MHE gn, NNMHE) writes the same way: the generated CasADi
source, the header's common fields, example.c / Makefile / data.csv, the manifest's common
part and the closing manifest.json + README.md."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from . import c_templates as ctpl
from .build import measured_text


def c_list(a: np.ndarray) -> str:
    """Exact C literals (17 significant digits round-trip a double), column-major."""
    out = []
    for v in np.asarray(a, float).ravel(order="F"):
        if math.isnan(v):
            out.append("NAN")
        elif math.isinf(v):
            out.append("INFINITY" if v > 0 else "-INFINITY")
        else:
            out.append(format(float(v), ".17g"))
    return ", ".join(out)


def var_lines(vars_: Any) -> str:
    """The header comment's listing of states, inputs or outputs (index, name, unit, what)."""
    return "\n".join(f" *   [{i}] {v.name}" + (f" [{v.unit}]" if v.unit else "")
                     + (f": {v.description}" if getattr(v, "description", "") else "")
                     for i, v in enumerate(vars_))


def generate(fn: Any, out: Path, gen: str) -> None:
    """CasADi C code of ``fn`` as ``<gen>.c`` / ``<gen>.h`` in ``out`` (doubles)."""
    import casadi as ca

    cg = ca.CodeGenerator(f"{gen}.c", {"with_header": True, "casadi_real": "double"})
    cg.add(fn)
    cg.generate(str(out) + "/")


def common_fields(prefix: str, gen: str, model: Any, ds: Any, origin: str,
                  title: str) -> dict[str, Any]:
    """The template fields every C export fills the same way."""
    import estune

    return {"prefix": prefix, "gen": gen, "version": estune.__version__, "nx": model.nx,
            "nu": model.nu, "nz": model.nz, "model": model.name, "Ts": f"{model.Ts:g}",
            "dataset": ds.name, "checksum": ds.checksum(), "origin": origin, "title": title}


def header_fields(prefix: str, model: Any, fn: Any, min_arg: int,
                  min_res: int) -> dict[str, Any]:
    """Include guard, variable listings and work sizes of ``<prefix>.h``; ``min_arg`` /
    ``min_res`` are the pointer slots the wrapper fills even where CasADi needs fewer."""
    return {"guard": f"{prefix.upper()}_H", "states": var_lines(model.states),
            "inputs": var_lines(model.inputs), "outputs": var_lines(model.outputs),
            "sz_arg": max(fn.sz_arg(), min_arg), "sz_res": max(fn.sz_res(), min_res),
            "sz_iw": max(fn.sz_iw(), 1), "sz_w": max(fn.sz_w(), 1)}


def write_example(out: Path, model: Any, ds: Any, common: dict[str, Any]) -> None:
    """example.c, the Makefile (the EKF export's, shared by all) and data.csv (the dataset's
    inputs and measurements in the example's column order)."""
    from estune.data.binding import bind

    columns = [f"u:{n}" for n in model.input_names()] + [f"z:{n}" for n in model.output_names()]
    (out / "example.c").write_text(ctpl.EXAMPLE.format(
        **common, columns=", ".join(columns),
        state_names=", ".join(json.dumps(n) for n in model.state_names())))
    (out / "Makefile").write_text(ctpl.MAKEFILE.format(**common))
    b = bind(model, ds)
    U, Z = b.U, b.Z
    rows = [",".join(columns)] + [",".join(repr(float(v)) for v in row)
                                  for row in np.hstack([U, Z])]
    (out / "data.csv").write_text("\n".join(rows) + "\n")


def base_manifest(target: str, origin: str | None, estimator: str, model: Any, ds: Any,
                  config: Any, x0: np.ndarray, **extra: Any) -> dict[str, Any]:
    """The manifest's common part (versions, model, dataset, config, x0), then ``extra`` in
    its order."""
    import casadi as ca

    import estune

    return {
        "estune_version": estune.__version__, "casadi_version": str(ca.CasadiMeta.version()),
        "target": target, "origin": origin, "estimator": estimator,
        "model": {"name": model.name, "params": model.p.model_dump(mode="json"),
                  "Ts": model.Ts, "substeps": model.substeps,
                  "states": model.state_names(), "inputs": model.input_names(),
                  "outputs": model.output_names()},
        "dataset": {"name": ds.name, "checksum": ds.checksum(), "samples": int(len(ds.t))},
        "config": config.model_dump(mode="json"), "x0": np.asarray(x0).tolist(), **extra,
    }


def write_manifest_readme(out: Path, manifest: dict[str, Any], readme: str,
                          common: dict[str, Any], cc: str | None, stack_note: str,
                          **fields: Any) -> None:
    """manifest.json and README.md (``readme`` filled with ``common``, ``fields``, the CasADi
    version, the sample count and the measured build; ``stack_note`` says what the stack
    figure covers)."""
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2, allow_nan=False) + "\n")
    measured = manifest["measured"]
    (out / "README.md").write_text(readme.format(
        **common, **fields, casadi=manifest["casadi_version"],
        samples=manifest["dataset"]["samples"], cc=cc or "no compiler",
        measured=measured_text(measured, common["prefix"], stack_note)))
