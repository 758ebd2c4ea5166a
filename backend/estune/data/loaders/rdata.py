"""A small reader of R's ``.Rda``/``.RData`` files (XDR serialisation, versions 2 and 3).

It reads what data files hold: atomic vectors (logical, integer, double, string), lists,
pairlists, symbols, attributes (names, class, levels), references, and the compact integer
sequences that R >= 3.5 writes for row names. Closures, environments, bytecode and other
ALTREP classes are refused with a clear error. Used for NASA's random-walk ``RWxx.Rda``
files; it avoids a dependency for one file format.
"""

from __future__ import annotations

import bz2
import gzip
import lzma
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from estune.data.schema import DatasetError

NA_INT = -(2**31)

NILSXP, SYMSXP, LISTSXP, CLOSXP, ENVSXP, LANGSXP = 0, 1, 2, 3, 4, 6
CHARSXP, LGLSXP, INTSXP, REALSXP, CPLXSXP, STRSXP, VECSXP, EXPRSXP = 9, 10, 13, 14, 15, 16, 19, 20
ALTREP_SXP, ATTRLISTSXP, ATTRLANGSXP, BASEENV_SXP, EMPTYENV_SXP = 238, 239, 240, 241, 242
GLOBALENV_SXP, NILVALUE_SXP, REFSXP, MISSINGARG_SXP, UNBOUNDVALUE_SXP = 253, 254, 255, 251, 252
BASENAMESPACE_SXP = 247


class RDataError(ValueError):
    """The file is not an R data file this reader understands."""


@dataclass
class RObject:
    """An R value: ``value`` is a numpy array, a list, a str or None; ``attributes`` a dict."""

    type: int
    value: Any
    attributes: dict[str, Any] = field(default_factory=dict)

    def attr(self, name: str) -> Any:
        a = self.attributes.get(name)
        return a.value if isinstance(a, RObject) else a


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.b = data
        self.pos = 0
        self.refs: list[Any] = []

    def _take(self, n: int) -> bytes:
        if self.pos + n > len(self.b):
            raise RDataError("file: truncated R data")
        out = self.b[self.pos:self.pos + n]
        self.pos += n
        return out

    def int32(self) -> int:
        return int(struct.unpack(">i", self._take(4))[0])

    def length(self) -> int:
        n = self.int32()
        if n == -1:
            hi, lo = self.int32(), self.int32()
            n = (hi << 32) + lo
        if n < 0:
            raise RDataError("file: negative vector length")
        return n

    def item(self) -> Any:
        flags = self.int32()
        t = flags & 0xFF
        has_attr, has_tag = bool(flags & (1 << 9)), bool(flags & (1 << 10))
        if t == NILVALUE_SXP:
            return None
        if t in (EMPTYENV_SXP, BASEENV_SXP, GLOBALENV_SXP, UNBOUNDVALUE_SXP, MISSINGARG_SXP,
                 BASENAMESPACE_SXP):
            return RObject(t, None)
        if t == REFSXP:
            idx = flags >> 8 or self.int32()
            if not 0 < idx <= len(self.refs):
                raise RDataError("file: bad reference in R data")
            return self.refs[idx - 1]
        if t == SYMSXP:
            name = self.item()
            self.refs.append(name)
            return name
        if t in (LISTSXP, LANGSXP, ATTRLISTSXP, ATTRLANGSXP):
            return self._pairlist(flags)
        if t == CHARSXP:
            n = self.int32()
            return None if n == -1 else self._take(n).decode("utf-8", "replace")
        if t == ALTREP_SXP:
            return self._altrep()
        v: Any
        if t in (LGLSXP, INTSXP):
            n = self.length()
            v = np.frombuffer(self._take(4 * n), dtype=">i4").astype(np.int64)
        elif t == REALSXP:
            n = self.length()
            v = np.frombuffer(self._take(8 * n), dtype=">f8").astype(float)
        elif t == CPLXSXP:
            n = self.length()
            v = np.frombuffer(self._take(16 * n), dtype=">f8").astype(float).view(complex)
        elif t in (STRSXP, VECSXP, EXPRSXP):
            v = [self.item() for _ in range(self.length())]
        else:
            raise RDataError(f"file: R object type {t} is not supported by this reader")
        attrs = self._attributes() if has_attr else {}
        del has_tag
        return RObject(t, v, attrs)

    def _attributes(self) -> dict[str, Any]:
        pl = self.item()
        return dict(pl.value) if isinstance(pl, RObject) else {}

    def _pairlist(self, flags: int) -> RObject:
        items: list[tuple[str | None, Any]] = []
        attrs: dict[str, Any] = {}
        t = flags & 0xFF
        while True:
            if flags & (1 << 9):
                a = self._attributes()
                attrs = attrs or a
            tag = self.item() if flags & (1 << 10) else None
            items.append((tag if isinstance(tag, str) else None, self.item()))
            flags = self.int32()
            if (flags & 0xFF) == NILVALUE_SXP:
                break
            if (flags & 0xFF) not in (LISTSXP, LANGSXP, ATTRLISTSXP, ATTRLANGSXP):
                # a CDR that is not a pairlist: read it as the final element
                self.pos -= 4
                items.append((None, self.item()))
                break
        return RObject(t, items, attrs)

    def _altrep(self) -> Any:
        info = self.item()
        state = self.item()
        attr = self.item()
        cls = info.value[0][1] if isinstance(info, RObject) and info.value else None
        attrs = dict(attr.value) if isinstance(attr, RObject) else {}
        if cls in ("compact_intseq", "compact_realseq"):
            _check_length(float(_vec(state)[0]))
        if cls == "compact_intseq":
            n, start, step = (float(x) for x in _vec(state)[:3])
            return RObject(INTSXP, (start + step * np.arange(int(n))).astype(np.int64), attrs)
        if cls == "compact_realseq":
            n, start, step = (float(x) for x in _vec(state)[:3])
            return RObject(REALSXP, start + step * np.arange(int(n)), attrs)
        if cls in ("wrap_real", "wrap_integer", "wrap_logical", "wrap_string", "wrap_list"):
            inner = state.value[0][1] if isinstance(state, RObject) else state
            return inner
        if cls == "deferred_string":
            inner = state.value[0][1] if isinstance(state, RObject) else state
            v = _vec(inner)
            return RObject(STRSXP, [repr(x) for x in v], attrs)
        raise RDataError(f"file: R ALTREP class {cls!r} is not supported by this reader")


def _check_length(n: float) -> None:
    """A compact sequence's length is a number in the file: bounded before it is expanded."""
    from estune.data import limits

    limits.check_samples(int(n) if np.isfinite(n) and n < 2**62 else 2**62, "file")


def _vec(o: Any) -> Any:
    return o.value if isinstance(o, RObject) else o


def _decompress(raw: bytes) -> bytes:
    if raw[:2] == b"\x1f\x8b":
        return gzip.decompress(raw)
    if raw[:3] == b"BZh":
        return bz2.decompress(raw)
    if raw[:6] == b"\xfd7zXZ\x00":
        return lzma.decompress(raw)
    return raw


def read_rdata(path: str | Path) -> dict[str, Any]:
    """The objects of an ``.Rda`` file as ``{name: RObject}``."""
    try:
        raw = _decompress(Path(path).read_bytes())
    except (OSError, EOFError, lzma.LZMAError) as exc:
        raise RDataError(f"file: cannot read {Path(path).name}: {exc}") from None
    if raw[:5] not in (b"RDX2\n", b"RDX3\n"):
        raise RDataError(f"file: {Path(path).name} is not an R data file (RDX2/RDX3)")
    if raw[5:7] != b"X\n":
        raise RDataError("file: only the XDR (binary, big-endian) R format is supported")
    r = _Reader(raw[7:])
    try:
        version = r.int32()
        r.int32()
        r.int32()
        if version == 3:
            r._take(r.int32())  # native encoding name
        top = r.item()
    except (RDataError, DatasetError):  # DatasetError: over an import size limit
        raise
    except (IndexError, TypeError, ValueError, AttributeError, KeyError, RecursionError,
            struct.error) as exc:  # structurally malformed input
        raise RDataError(f"file: malformed R data in {Path(path).name} ({exc})") from None
    if not isinstance(top, RObject) or top.type != LISTSXP:
        raise RDataError("file: no object list at the top of the R data file")
    return {k: v for k, v in top.value if k is not None}


def to_python(o: Any) -> Any:
    """An ``RObject`` as plain Python: factors as lists of labels, data frames and named lists
    as ``{column: value}``, atomic vectors as numpy arrays (NA integers as -2**31)."""
    if not isinstance(o, RObject):
        return o
    cls = o.attr("class") or []
    if o.type == INTSXP and "factor" in cls:
        levels = o.attr("levels") or []
        return [levels[i - 1] if i != NA_INT else None for i in o.value]
    if o.type in (VECSXP, LISTSXP):
        vals = [to_python(v) for v in (o.value if o.type == VECSXP else [v for _, v in o.value])]
        names = o.attr("names") if o.type == VECSXP else [k for k, _ in o.value]
        if names and len(names) == len(vals):
            return dict(zip(names, vals, strict=True))
        return vals
    return o.value
