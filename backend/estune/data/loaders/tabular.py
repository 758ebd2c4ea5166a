"""CSV, Parquet and MATLAB v5 files as named columns, then a ``Dataset`` through a mapping.

Reading never raises anything but ``DatasetImportError`` for a bad file: parsers raise many
error types on malformed input, and each is turned into one line naming the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from estune.data.columns import ColumnMapping, build_dataset
from estune.data.schema import Dataset, DatasetImportError


def read_csv_columns(path: Path) -> dict[str, np.ndarray]:
    """Numeric columns of a CSV (comma, or tab for .tsv); empty cells become NaN, text cells
    are an error naming the column and row."""
    import pandas as pd

    from estune.data import limits

    sep = "\t" if path.name.lower().endswith(".tsv") else ","
    try:
        # decompressed by content, never by name (``limits.check_file`` bounded its size)
        df = pd.read_csv(path, sep=sep, dtype=str, keep_default_na=False, skipinitialspace=True,
                         compression=limits.compression_of(path))
    except UnicodeDecodeError:
        raise DatasetImportError(f"file: {path.name} is not UTF-8 text") from None
    except Exception as exc:  # pandas' parser errors (ParserError, EmptyDataError, ...)
        raise DatasetImportError(f"file: {_csv_problem(path.name, exc)}") from None
    if df.shape[1] == 0 or df.shape[0] == 0:
        raise DatasetImportError(f"file: {path.name} has no data rows")
    cols: dict[str, np.ndarray] = {}
    for c in df.columns:
        raw = df[c].str.strip()
        num = pd.to_numeric(raw.where(raw != "", None), errors="coerce")
        text = num.isna() & (raw != "") & ~raw.str.lower().isin(["nan", "na", "null", "none"])
        if text.any():
            k = int(np.flatnonzero(text.to_numpy())[0])
            if _numeric_share(num, raw) < 0.5:
                continue  # a text column (labels, comments): not a channel, skip it
            raise DatasetImportError(
                f"column {str(c)!r}: value {str(raw.iloc[k])[:40]!r} at row {k} is not a number")
        cols[str(c)] = num.to_numpy(dtype=float, na_value=np.nan)
    if not cols:
        raise DatasetImportError(f"file: {path.name} has no numeric columns")
    return cols


def _csv_problem(name: str, exc: Exception) -> str:
    """pandas' parser error in plain words (no "C error", no tokenizer jargon)."""
    import re

    text = str(exc)
    m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", text)
    if m:
        want, line, got = m.groups()
        return (f"line {line} of {name} has {got} fields but the header has {want} "
                "(a stray separator, or a header name missing?)")
    if "No columns to parse" in text:
        return f"{name} is empty"
    m = re.search(r"EOF inside string starting at row (\d+)", text)
    if m:
        return f"{name} has a quote opened at row {m.group(1)} that is never closed"
    text = re.sub(r"^Error tokenizing data\.\s*|C error:\s*", "", text).strip()
    return f"cannot read {name} as CSV: {text[:200]}"


def _numeric_share(num: Any, raw: Any) -> float:
    filled = (raw != "").sum()
    return float(num.notna().sum()) / max(int(filled), 1)


def read_parquet_columns(path: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError, ...
        why = str(exc).replace(str(path), path.name)  # no server path in the message
        raise DatasetImportError(f"file: cannot read {path.name} as Parquet: {why}") from None
    cols: dict[str, np.ndarray] = {}
    for name in table.column_names:
        try:
            cols[name] = np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            continue  # non-numeric column: not a channel
    return cols


def mat_variable_names(path: Path) -> list[str]:
    import scipy.io as sio

    try:
        return [v[0] for v in sio.whosmat(path)]
    except Exception as exc:  # scipy raises ValueError, MatReadError, ...
        raise DatasetImportError(
            f"file: cannot read {path.name} as a MATLAB v5 file: {exc}") from None


def read_mat_columns(path: Path) -> dict[str, np.ndarray]:
    """Top-level numeric vectors of a MATLAB v5 file, and the vector fields of top-level
    structs as ``struct.field``. (MATLAB v7.3 files are HDF5 and not supported.)"""
    import scipy.io as sio

    try:
        raw = sio.loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:
        raise DatasetImportError(
            f"file: {path.name} is a MATLAB v7.3 (HDF5) file; save it with -v7 or as CSV") from None
    except Exception as exc:  # scipy raises ValueError, MatReadError, TypeError, ...
        raise DatasetImportError(
            f"file: cannot read {path.name} as a MATLAB v5 file: {exc}") from None
    cols: dict[str, np.ndarray] = {}

    def add(name: str, v: Any) -> None:
        if isinstance(v, np.ndarray) and v.dtype.kind in "fiub" and v.ndim == 1 and v.size > 1:
            cols[name] = v.astype(float)

    for k, v in raw.items():
        if k.startswith("__"):
            continue
        if isinstance(v, sio.matlab.mat_struct):
            for f in v._fieldnames:
                add(f"{k}.{f}", getattr(v, f))
        else:
            add(k, v)
    if not cols:
        raise DatasetImportError(f"file: {path.name} holds no numeric vectors")
    return cols


READERS = {"csv": read_csv_columns, "parquet": read_parquet_columns, "mat": read_mat_columns}


def read_columns(path: Path, fmt: str) -> dict[str, np.ndarray]:
    if fmt not in READERS:
        raise DatasetImportError(f"format: {fmt!r} is not a tabular format (csv, parquet, mat)")
    return READERS[fmt](path)


def load_tabular(path: Path, name: str, mapping: ColumnMapping | dict[str, Any] | None, *,
                 fmt: str, provenance: dict[str, Any] | None = None,
                 nonfinite: Literal["reject", "interpolate"] | None = None) -> Dataset:
    """Loader of csv/parquet/mat (``data.loaders``): read the file and build a dataset through
    ``mapping``, a user's import (provenance source "user import").

    A Parquet file written by estune (``Dataset.to_parquet``) needs no mapping."""
    if fmt == "parquet" and not mapping:
        from estune.data.schema import DatasetError

        try:
            ds = Dataset.from_parquet(path)
        except (DatasetError, KeyError, TypeError, ValueError):
            raise DatasetImportError(
                f"mapping: {path.name} is not an estune dataset; give a column mapping") from None
        ds.name = name
        # an exported estune dataset keeps its own source (NASA cell, simulator, ...)
        extra = {k: v for k, v in (provenance or {}).items() if k != "source"}
        ds.provenance = {**ds.provenance, **extra}
        return ds
    if not mapping:
        raise DatasetImportError(
            "mapping: a column mapping is needed (time, inputs, outputs, truth, units)")
    cols = read_columns(path, fmt)
    return build_dataset(cols, mapping, name, provenance={"source": "user import",
                                                          **(provenance or {})},
                         nonfinite=nonfinite)
