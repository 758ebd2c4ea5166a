"""Export a tuned estimator as portable code (``estune export``).

``c_export.export_c(request, out_dir)`` writes a dependency-free C99 library of a tuned EKF or
UKF (CasADi code generation of the filter's own symbolic step); ``source.resolve`` turns a
tuning file, a stored tuning or a stored run into an ``ExportRequest``."""

from .source import (
    ExportError,
    ExportRequest,
    NotExportableError,
    SourceNotFoundError,
    resolve,
)

__all__ = ["ExportError", "ExportRequest", "NotExportableError", "SourceNotFoundError", "resolve"]
