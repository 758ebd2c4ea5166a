"""One entry point for every export target: ``export(request, out_dir, target)``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .source import ExportRequest, check_exportable


def export(req: ExportRequest, out_dir: str | Path, target: str = "c",
           measure: bool = True) -> dict[str, Any]:
    """Write the ``target`` export (``c`` or ``onnx``) of ``req`` into ``out_dir``; returns
    the manifest. Raises ``NotExportableError`` (naming the field) for an estimator or
    configuration without a path to that target, before anything is written."""
    check_exportable(str(req.config.get("estimator", "")), req.config, target)
    if target == "onnx":
        from .nnmhe_export import export_nnmhe_onnx

        return export_nnmhe_onnx(req, out_dir)
    from .c_export import export_c

    return export_c(req, out_dir, measure=measure)
