"""Size limits of imports, checked from declared or cheaply read sizes before anything large is
allocated (decompression bombs, Parquet files of millions of constant rows, a tiny CSV asking
for a grid step of 1e-7 s).

The limits travel in a context variable: ``read_file(..., limits=ImportLimits(...))`` applies
them for the duration of one import (the service passes its settings, the library uses the
generous ``ImportLimits()`` defaults), and the checks below read ``current()``:

* ``check_file(path)``, before any parser runs: compressed input (gzip, bzip2, xz, zip;
  recognised by its magic bytes, whatever the file is called) is decompressed through a
  counting stream that stops past ``max_expanded_bytes`` without keeping what it read; the
  compressed elements of a MATLAB v5 file likewise; a Parquet file's row count and
  uncompressed size come from its footer;
* ``check_grid(n)``: the size of a uniform grid from its span and step, before it exists
  (``resample.uniform_grid`` calls it);
* ``check_samples(n, field)``: samples of a dataset on any branch (uniform time included);
* ``check_dataset(ds)``: the finished dataset, samples and bytes.

Each raises ``ImportTooLargeError`` (a ``DatasetImportError``; the API answers 413) whose
message starts with the field and names the limit (``limit`` attribute: the setting).
"""

from __future__ import annotations

import bz2
import contextlib
import lzma
import struct
import zipfile
import zlib
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Literal

from estune.data.schema import DatasetImportError

CHUNK = 1 << 20


class ImportTooLargeError(DatasetImportError):
    """An import over a size limit; ``limit`` names the setting (e.g. ``max_expanded_bytes``)."""

    def __init__(self, message: str, limit: str) -> None:
        super().__init__(message)
        self.limit = limit


@dataclass(frozen=True)
class ImportLimits:
    """What one import may expand to. The library defaults are generous (a local user
    importing their own files); the service passes ``ESTUNE_MAX_EXPANDED_BYTES`` and
    ``ESTUNE_MAX_DATASET_SAMPLES``."""

    #: bytes a compressed file (or the compressed parts of a MAT file) may expand to, and
    #: the float64 size a dataset may have in memory
    max_expanded_bytes: int = 4 * 1024**3
    #: samples (rows of the uniform grid) a dataset may have
    max_samples: int = 50_000_000


_DEFAULT = ImportLimits()
_CURRENT: ContextVar[ImportLimits | None] = ContextVar("estune_import_limits", default=None)


def current() -> ImportLimits:
    return _CURRENT.get() or _DEFAULT


@contextlib.contextmanager
def applied(limits: ImportLimits | None) -> Iterator[ImportLimits]:
    """Apply ``limits`` (None: keep the current ones) inside the block."""
    if limits is None:
        yield current()
        return
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)


def _too_big(field: str, what: str, limit: str, value: int) -> ImportTooLargeError:
    return ImportTooLargeError(f"{field}: {what}, over the limit {limit} = {value}", limit)


# ---- sizes known before allocation ----------------------------------------------------------
def check_grid(n: int, dt: float | None = None) -> None:
    """A uniform grid of ``n`` points (from its span and step) fits ``max_samples``."""
    lim = current()
    if n > lim.max_samples:
        step = f" with dt = {dt:g} s" if dt is not None else ""
        raise _too_big("mapping.dt", f"the time span{step} gives {n} samples",
                       "max_dataset_samples", lim.max_samples)


def check_samples(n: int, field: str = "time") -> None:
    lim = current()
    if n > lim.max_samples:
        raise _too_big(field, f"{n} samples", "max_dataset_samples", lim.max_samples)


def check_values(n_values: int, field: str = "file") -> None:
    """``n_values`` float64 values fit ``max_expanded_bytes``."""
    lim = current()
    if 8 * n_values > lim.max_expanded_bytes:
        raise _too_big(field, f"{n_values} values ({8 * n_values} bytes as float64)",
                       "max_expanded_bytes", lim.max_expanded_bytes)


def check_dataset(ds: Any) -> None:
    """The finished dataset fits both limits."""
    check_samples(int(ds.T), "time")
    width = 1 + ds.U.shape[1] + ds.Z.shape[1] + (ds.X.shape[1] if ds.X is not None else 0)
    check_values(int(ds.T) * width, "file")


# ---- what a file expands to -----------------------------------------------------------------
MAGIC: dict[bytes, Compression] = {b"\x1f\x8b": "gzip", b"BZh": "bz2", b"\xfd7zXZ\x00": "xz",
                                   b"PK\x03\x04": "zip"}


Compression = Literal["gzip", "bz2", "xz", "zip"]


def compression_of(path: Path) -> Compression | None:
    """``gzip``, ``bz2``, ``xz`` or ``zip`` from the file's first bytes (never from its name),
    None for anything else."""
    with path.open("rb") as f:
        head = f.read(8)
    for magic, kind in MAGIC.items():
        if head.startswith(magic):
            return kind
    return None


def _count(stream: IO[bytes], budget: int, field: str) -> int:
    """Read ``stream`` to its end in chunks, keeping nothing; stop past ``budget`` bytes."""
    total = 0
    while chunk := stream.read(CHUNK):
        total += len(chunk)
        if total > budget:
            raise _too_big(field, f"the compressed file expands to more than {budget} bytes",
                           "max_expanded_bytes", budget)
    return total


def expanded_size(path: Path, kind: str) -> int:
    """Bytes ``path`` decompresses to, counted through a bounded stream."""
    budget = current().max_expanded_bytes
    try:
        if kind == "zip":
            total = 0
            with zipfile.ZipFile(path) as zf:
                members = [i for i in zf.infolist() if not i.is_dir()]
                if len(members) != 1:
                    raise DatasetImportError(
                        f"file: a zip upload must hold exactly one file, this one holds "
                        f"{len(members)}")
                with zf.open(members[0]) as src:
                    total += _count(src, budget, "file")
            return total
        opener: Any = {"gzip": _gzip_open, "bz2": bz2.open, "xz": lzma.open}[kind]
        with opener(path, "rb") as src:
            return _count(src, budget, "file")
    except DatasetImportError:
        raise
    except (OSError, EOFError, lzma.LZMAError, zipfile.BadZipFile, zlib.error, ValueError) \
            as exc:
        raise DatasetImportError(f"file: not a valid {kind} file ({exc})") from None


def _gzip_open(path: Path, mode: str) -> Any:
    import gzip

    return gzip.open(path, mode)


def _mat_expanded(path: Path) -> int:
    """Bytes of a MATLAB v5 file once its compressed variables are inflated, walking its top
    elements: each ``miCOMPRESSED`` one is inflated through a counting, bounded decompressor."""
    budget = current().max_expanded_bytes
    total = 0
    with path.open("rb") as f:
        header = f.read(128)
        endian = "<" if header[126:128] == b"IM" else ">"
        while True:
            tag = f.read(8)
            if len(tag) < 8:
                return total
            dtype, nbytes = struct.unpack(endian + "II", tag)
            if dtype >> 16:  # a small data element: its data is in the tag
                total += 4
                continue
            if dtype != 15:  # miCOMPRESSED
                total += nbytes
                f.seek(nbytes + (-nbytes % 8), 1)
                continue
            d = zlib.decompressobj()
            left = nbytes
            while left > 0:
                data = f.read(min(CHUNK, left))
                if not data:
                    break
                left -= len(data)
                # max_length: at most one chunk inflated at a time, never kept
                total += len(d.decompress(data, CHUNK))
                while d.unconsumed_tail and total <= budget:
                    total += len(d.decompress(d.unconsumed_tail, CHUNK))
                if total > budget:
                    raise _too_big("file", "the MAT file's compressed variables expand to "
                                   f"more than {budget} bytes", "max_expanded_bytes", budget)


def _mat_shapes(path: Path) -> None:
    """The declared shapes of the top-level arrays (MATLAB stores integer-valued doubles in
    fewer bytes, so the inflated size alone can be 8x short of the arrays)."""
    import scipy.io as sio

    try:
        variables = sio.whosmat(path)
    except Exception:  # the reader reports an unreadable file, naming it
        return
    n = 0
    for _name, shape, cls in variables:
        if cls not in ("struct", "cell", "object", "function_handle", "opaque"):
            size = 1
            for d in shape:
                size *= int(d)
            n += size
    check_values(n, "file")


def _parquet_check(path: Path) -> None:
    import pyarrow.parquet as pq

    try:
        md = pq.ParquetFile(path).metadata
    except Exception:  # an unreadable footer: the reader reports it, naming the file
        return
    check_samples(int(md.num_rows), "file")
    check_values(int(md.num_rows) * max(int(md.num_columns), 1), "file")
    lim = current()
    raw = sum(md.row_group(i).total_byte_size for i in range(md.num_row_groups))
    if raw > lim.max_expanded_bytes:
        raise _too_big("file", f"the Parquet data is {raw} bytes uncompressed",
                       "max_expanded_bytes", lim.max_expanded_bytes)


def check_file(path: Path) -> Compression | None:
    """Refuse a file that expands past the limits, before it is parsed; returns its
    compression (``compression_of``) so that the reader decompresses by content, not name."""
    kind = compression_of(path)
    if kind is not None:
        expanded_size(path, kind)
        return kind
    with path.open("rb") as f:
        head = f.read(128)
        tail = b""
        if path.stat().st_size >= 8:
            f.seek(-4, 2)
            tail = f.read(4)
    if head.startswith(b"PAR1") and tail == b"PAR1":
        _parquet_check(path)
    elif head.startswith(b"MATLAB 5.0 MAT-file") and len(head) == 128:
        _mat_expanded(path)
        _mat_shapes(path)
    return None
