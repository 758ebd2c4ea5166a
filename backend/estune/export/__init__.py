"""Export a tuned estimator as portable code (``estune export``).

``targets.export(request, out_dir, target)`` writes a dependency-free C99 library (``c``: EKF
and UKF via ``c_export``, NNMHE via ``nnmhe_export``, MHE with ``solver: gn`` via
``mhe_export``) or the NNMHE network as ONNX (``onnx``); ``source.check_exportable`` says what
can be exported and why not; ``source.resolve`` turns a tuning file, a job file entry or an
NNMHE model folder into an ``ExportRequest`` (a stored tuning, run or nnmhe job:
``estune.api.export_sources.resolve``)."""

from .source import (
    ExportError,
    ExportRequest,
    NotExportableError,
    SourceNotFoundError,
    check_exportable,
    resolve,
)

__all__ = ["ExportError", "ExportRequest", "NotExportableError", "SourceNotFoundError",
           "check_exportable", "resolve"]
