"""Build, compile and cache looped CasADi functions (the filters' whole-record loops).

A filter describes its loop as a CasADi Function built on demand. ``get_compiled`` returns it
compiled to a shared library with the system C compiler (C code from CasADi's code generator,
``gcc -O2``), loaded through ``casadi.external``; without a compiler, or with ``jit=False``,
it returns the Function itself, evaluated by CasADi's virtual machine.

Two cache levels, so that a slider re-run never recompiles:
- in-process, keyed by a cheap description (model name, params, Ts, substeps, options);
- on disk under ``$ESTUNE_CACHE_DIR`` (default ``~/.cache/estune``), keyed by a hash of the
  serialised symbolic function itself, so a change in a model or a filter can never pick up a
  stale library.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

#: flags for the generated C code; -O2 is what the benchmarks were measured with
CFLAGS = ("-O2", "-shared", "-fPIC")
_MEMORY: dict[str, ca.Function] = {}
_CASADI_VERSION = str(ca.CasadiMeta.version())
_LOCK = threading.Lock()


@dataclass
class Compiled:
    """A ready-to-call function and how it was obtained."""

    fn: ca.Function
    setup_s: float
    #: "gcc" (compiled shared library) or "vm" (CasADi virtual machine)
    backend: str
    #: "memory", "disk" (library loaded from the cache dir) or "new" (built now)
    cache: str


def cache_dir() -> Path:
    """Directory of the compiled-library cache (created on demand)."""
    base = os.environ.get("ESTUNE_CACHE_DIR")
    path = Path(base) if base else Path.home() / ".cache" / "estune"
    return path / "casadi"


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` if set, else gcc or cc on PATH; None when there is none."""
    for cand in (os.environ.get("CC"), "gcc", "cc"):
        if cand and shutil.which(cand):
            return cand
    return None


def describe_key(parts: dict[str, Any]) -> str:
    """Stable short hash of a JSON-able description."""
    blob = json.dumps(parts, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:24]


def get_compiled(memory_key: dict[str, Any], build: Callable[[str], ca.Function],
                 jit: bool = True) -> Compiled:
    """Return the function described by ``memory_key``, building it with ``build(name)`` once.

    ``build`` must return a Function called ``name`` (a valid C identifier); it is only called on
    an in-process cache miss.
    """
    t0 = time.perf_counter()
    cc = compiler() if jit else None
    mkey = describe_key({**memory_key, "backend": "gcc" if cc else "vm",
                         "casadi": _CASADI_VERSION})
    with _LOCK:
        hit = _MEMORY.get(mkey)
    if hit is not None:
        return Compiled(hit, time.perf_counter() - t0, "gcc" if cc else "vm", "memory")
    fn = build(f"estune_{mkey}")
    cache = "new"
    if cc is not None:
        fn, cache = _compile(fn, cc)
    with _LOCK:
        _MEMORY[mkey] = fn
    return Compiled(fn, time.perf_counter() - t0, "gcc" if cc else "vm", cache)


def _compile(fn: ca.Function, cc: str) -> tuple[ca.Function, str]:
    """Generate C for ``fn``, compile it into the disk cache (atomically) and load it."""
    digest = hashlib.sha256(
        (fn.serialize() + _CASADI_VERSION + " ".join(CFLAGS) + cc).encode()).hexdigest()[:32]
    name = fn.name()
    out_dir = cache_dir()
    lib = out_dir / f"{name}_{digest}.so"
    if lib.exists():
        return ca.external(name, str(lib)), "disk"
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        src_name = f"{name}.c"
        gen = ca.CodeGenerator(src_name, {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        tmp_lib = Path(tmp) / f"{name}.so"
        proc = subprocess.run([cc, *CFLAGS, "-o", str(tmp_lib), str(Path(tmp) / src_name), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling {name} with {cc} failed: {proc.stderr.strip()[:2000]}")
        # another process may have won the race: either library is the same code
        os.replace(tmp_lib, lib)
    return ca.external(name, str(lib)), "new"


def clear_memory_cache() -> None:
    """Forget in-process compiled functions (tests use it to measure the disk cache)."""
    with _LOCK:
        _MEMORY.clear()
