"""One entry point for every export target: ``export(request, out_dir, target)``.

The writers are one registry keyed by (target, estimator): ``register_writer(target,
estimator, "module:function")``, each ``writer(req, out_dir, measure=) -> manifest``, imported on
first use. Which estimator may go to which target is its ``Capabilities.export_targets``
(``source.check_exportable``); ``tests/backend/test_export_targets.py`` holds the two equal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..entries import is_entry, resolve
from .source import TARGETS, ExportRequest, check_exportable

#: (target, estimator) -> "module:function"
_WRITERS: dict[tuple[str, str], str] = {}


def register_writer(target: str, estimator: str, writer: str, *, replace: bool = False) -> None:
    """Register ``writer`` (``"module:function"``) for ``estimator`` to ``target``. An unknown
    target, a malformed writer or one already registered (without ``replace``) raises
    ``ValueError``."""
    if target not in TARGETS:
        raise ValueError(f"target: {target!r} is not an export target ({', '.join(TARGETS)})")
    if not is_entry(writer):
        raise ValueError(f"writer: {writer!r} for {estimator} -> {target} must be "
                         "'module:function'")
    if (target, estimator) in _WRITERS and not replace:
        raise ValueError(f"writer: {estimator} -> {target} has one already "
                         f"({_WRITERS[(target, estimator)]})")
    _WRITERS[(target, estimator)] = writer


def writers() -> dict[tuple[str, str], str]:
    """Every registered (target, estimator) and its writer."""
    return dict(_WRITERS)


def export(req: ExportRequest, out_dir: str | Path, target: str = "c",
           measure: bool = True) -> dict[str, Any]:
    """Write the ``target`` export of ``req`` into ``out_dir``; returns the manifest. Raises
    ``NotExportableError`` (naming the field) for an estimator or configuration without a
    path to that target, before anything is written."""
    estimator = str(req.config.get("estimator", ""))
    check_exportable(estimator, req.config, target)
    writer = resolve(_WRITERS[(target, estimator)], f"writer of {estimator} -> {target}")
    return writer(req, out_dir, measure=measure)  # type: ignore[no-any-return]


def export_zip(req: ExportRequest, measure: bool = False,
               target: str = "c") -> tuple[bytes, dict[str, Any]]:
    """The export of ``req`` to ``target`` as a zip archive (files under one folder) and its
    manifest."""
    import io
    import tempfile
    import zipfile

    with tempfile.TemporaryDirectory(prefix="estune-export-") as tmp:
        folder = Path(tmp) / "export"
        manifest = export(req, folder, target=target, measure=measure)
        buf = io.BytesIO()
        root = archive_name(manifest)
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in sorted(folder.iterdir()):
                zf.write(f, f"{root}/{f.name}")
    return buf.getvalue(), manifest


def archive_name(manifest: dict[str, Any]) -> str:
    """``estune-<estimator>-<model>`` (C) or ``...-onnx`` (ONNX): the zip's folder and name."""
    base = f"estune-{manifest['estimator']}-{manifest['model']['name']}"
    return base if manifest.get("target", "c") == "c" else f"{base}-{manifest['target']}"


for _target, _estimator, _writer in (
        ("c", "ekf", "estune.export.c_export:export_c"),
        ("c", "ukf", "estune.export.c_export:export_c"),
        ("c", "mhe", "estune.export.mhe_export:export_mhe_c"),
        ("c", "nnmhe", "estune.export.nnmhe_export:export_nnmhe_c"),
        ("onnx", "nnmhe", "estune.export.nnmhe_export:export_nnmhe_onnx")):
    register_writer(_target, _estimator, _writer)
