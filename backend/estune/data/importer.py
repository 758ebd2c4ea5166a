"""Imports of user files into the registry, with validation and clear errors.

``import_file(path, name, format=..., mapping=...)`` reads a CSV, Parquet or MATLAB v5 file (or
a NASA random-walk cell, a tyre test or a Bucknell log), checks it, resamples it onto a uniform
grid and saves it atomically. Every problem with the file or the mapping raises
``DatasetImportError`` whose message starts with the field or column at fault; nothing is
written unless the whole import succeeds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from estune.data.columns import DEFAULT_MAX_BYTES, ColumnMapping, check_file
from estune.data.loaders import formats, loader
from estune.data.schema import Dataset, DatasetError, DatasetImportError

__all__ = ["DatasetImportError", "import_file", "read_file"]


# ---- the dispatcher -------------------------------------------------------------------------
def guess_format(path: Path) -> str:
    """Format from the file name (``.mat`` files are looked into: NASA cell, tyre test or
    plain MAT)."""
    n = path.name.lower()
    if n.endswith((".csv", ".csv.gz", ".txt", ".tsv")):
        return "csv"
    if n.endswith((".parquet", ".pq")):
        return "parquet"
    if n.endswith((".rda", ".rdata")):
        return "nasa-rw"
    if n.endswith(".mat"):
        from estune.data.loaders.tabular import mat_variable_names

        names = mat_variable_names(path)
        if "data" in names and len(names) <= 3:
            return "nasa-rw"
        if {"SA", "FZ", "FY"} <= set(names):
            return "tyre-ttc"
        return "mat"
    raise DatasetImportError(
        f"format: cannot tell the format of {path.name}; pass one of {', '.join(formats())}")


def read_file(path: str | Path, name: str, format: str | None = None,
              mapping: dict[str, Any] | ColumnMapping | None = None, *,
              nonfinite: Literal["reject", "interpolate"] | None = None,
              max_bytes: int = DEFAULT_MAX_BYTES, source_name: str | None = None,
              limits: Any = None) -> Dataset:
    """Read and validate a file into a ``Dataset`` without storing it, within ``limits``
    (``data.limits.ImportLimits``; None: the library's defaults): a file that would expand past
    them raises ``limits.ImportTooLargeError`` before it is parsed."""
    from estune.data import limits as size_limits

    with size_limits.applied(limits):
        size_limits.check_file(check_file(path, max_bytes))
        ds = _read_file(path, name, format, mapping, nonfinite=nonfinite, max_bytes=max_bytes,
                        source_name=source_name)
        size_limits.check_dataset(ds)
    return ds


def _read_file(path: str | Path, name: str, format: str | None = None,
               mapping: dict[str, Any] | ColumnMapping | None = None, *,
               nonfinite: Literal["reject", "interpolate"] | None = None,
               max_bytes: int = DEFAULT_MAX_BYTES, source_name: str | None = None) -> Dataset:
    """Read and validate a file into a ``Dataset`` without storing it.

    ``mapping`` is a column mapping for csv/parquet/mat/bucknell, a selection spec for
    nasa-rw (see ``loaders.nasa_rw.Selection``) or tyre options for tyre-ttc.
    ``source_name`` is the original file name (uploads arrive as temporary files).
    """
    from estune.data.registry import validate_name

    validate_name(name)
    p = check_file(path, max_bytes)
    fmt = format or guess_format(p)
    if fmt not in formats():
        raise DatasetImportError(f"format: {fmt!r} is not one of {', '.join(formats())}")
    # loaders of known sources name the source themselves; a plain table is the user's
    prov: dict[str, Any] = {"file": source_name or p.name, "format": fmt}
    try:
        return loader(fmt)(p, name, mapping, fmt=fmt, provenance=prov, nonfinite=nonfinite)
    except DatasetImportError:
        raise
    except DatasetError as exc:
        raise DatasetImportError(str(exc)) from None


def import_file(path: str | Path, name: str, format: str | None = None,
                mapping: dict[str, Any] | ColumnMapping | None = None, *,
                nonfinite: Literal["reject", "interpolate"] | None = None,
                max_bytes: int = DEFAULT_MAX_BYTES, overwrite: bool = False,
                source_name: str | None = None, limits: Any = None,
                licence: str | None = None) -> Dataset:
    """Read, validate and store a file as dataset ``name``; nothing is stored on failure.
    ``licence`` (the data's terms of use, e.g. "CC-BY-4.0") is kept in the provenance."""
    from estune.data.registry import DatasetExistsError, dataset_exists, save_dataset

    if not overwrite and dataset_exists(name):
        raise DatasetExistsError(f"name: a dataset called {name!r} exists (use overwrite)")
    ds = read_file(path, name, format, mapping, nonfinite=nonfinite, max_bytes=max_bytes,
                   source_name=source_name, limits=limits)
    if licence and licence.strip():
        ds.provenance["licence"] = licence.strip()
    save_dataset(ds, overwrite=overwrite)
    return ds
