"""Build, compile and cache looped CasADi functions (the filters' whole-record loops).

A filter describes its loop as a CasADi Function built on demand. ``get_compiled`` returns it
compiled to a shared library with the system C compiler (C code from CasADi's code generator,
``gcc -O2``, see ``CFLAGS``), loaded through ``casadi.external``; without a compiler, or with
``jit=False``, it returns the Function itself, evaluated by CasADi's virtual machine.
``BufferedCall`` evaluates such a function on numpy arrays without per-call conversions.

Two cache levels, so that a slider re-run never recompiles:
- in-process, keyed by a cheap description (model name, params, Ts, substeps, options);
- on disk under ``$ESTUNE_CACHE_DIR`` (default ``~/.cache/estune``), keyed by that description
  plus a hash of the source files the function is generated from (model and filter modules),
  or, when those are unknown, a hash of the serialised symbolic function itself; either way a
  change in a model or a filter never picks up a stale library.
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
import numpy as np

#: flags for the generated C code (what the benchmarks were measured with); -fno-math-errno
#: lets gcc inline sqrt (no errno bookkeeping; results unchanged). -O3 and -march=native
#: measured no faster on the filters.
CFLAGS = ("-O2", "-fno-math-errno", "-shared", "-fPIC")
#: memory key -> (function, backend)
_MEMORY: dict[str, tuple[ca.Function, str]] = {}
#: memory key -> (gcc thread, library path, function name) of background compilations
_PENDING: dict[str, tuple[threading.Thread, Path, str]] = {}
_CASADI_VERSION = str(ca.CasadiMeta.version())
_LOCK = threading.Lock()


@dataclass
class Compiled:
    """A ready-to-call function and how it was obtained."""

    fn: ca.Function
    setup_s: float
    #: "gcc" (compiled shared library) or "vm" (CasADi virtual machine)
    backend: str
    #: "memory", "disk" (library loaded from the cache dir), "new" (built now) or "compiling"
    #: (VM answer while gcc runs in the background, see ``background_compilation``)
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


def model_identity(model: Any) -> dict[str, Any]:
    """The model's ``cache_identity()`` for a cache key (empty for built-ins, so their keys
    and the libraries already on disk stay as they were)."""
    ident = model.cache_identity() if hasattr(model, "cache_identity") else {}
    return {"identity": ident} if ident else {}


def sources_digest(paths: list[Path]) -> str | None:
    """Hash of the contents of the source files a compiled function was generated from;
    None when one cannot be read (then the disk cache keys on the symbolic function)."""
    h = hashlib.sha256()
    try:
        for p in sorted(set(paths)):
            h.update(p.read_bytes())
    except OSError:
        return None
    return h.hexdigest()[:24]


def background_compilation() -> bool:
    """``ESTUNE_JIT_BACKGROUND=1``: on a cache miss, answer with the virtual machine at once and
    compile in a background thread (for interactive use: the first slider run of a big model
    need not wait for gcc); later calls pick up the library when it is ready."""
    return os.environ.get("ESTUNE_JIT_BACKGROUND", "").strip().lower() in ("1", "true", "yes")


def get_compiled(memory_key: dict[str, Any], build: Callable[[str], ca.Function],
                 jit: bool = True,
                 sources: Callable[[], list[Path] | None] | None = None) -> Compiled:
    """Return the function described by ``memory_key``, building it with ``build(name)`` once.

    ``build`` must return a Function called ``name`` (a valid C identifier); it is only called on
    a cache miss. With ``sources`` (a callable giving the files the function is generated from:
    model and filter code; only called on a miss), a compiled library on disk is found from the
    key and the sources' contents without building anything; otherwise from a hash of the
    serialised function (built first).
    """
    t0 = time.perf_counter()
    cc = compiler() if jit else None
    mkey = describe_key({**memory_key, "jit": cc is not None, "casadi": _CASADI_VERSION})
    with _LOCK:
        pending = _PENDING.get(mkey)
        if pending is not None and not pending[0].is_alive():
            del _PENDING[mkey]
            if pending[1].exists():  # the background compilation finished
                _MEMORY[mkey] = (ca.external(pending[2], str(pending[1])), "gcc")
        hit = _MEMORY.get(mkey)
    if hit is not None:
        return Compiled(hit[0], time.perf_counter() - t0, hit[1], "memory")
    files = sources() if (sources is not None and cc) else None
    src = sources_digest(files) if files else None
    backend, cache = ("gcc" if cc else "vm"), "new"
    if cc is not None and src is not None:
        name = f"estune_{describe_key({'key': mkey, 'sources': src, 'cc': cc, 'flags': CFLAGS})}"
        lib = cache_dir() / f"{name}.so"
        if lib.exists():
            fn, cache = ca.external(name, str(lib)), "disk"
        elif background_compilation():
            fn = build(name)
            thread = _compile_in_background(fn, cc, lib)
            with _LOCK:
                _PENDING[mkey] = (thread, lib, name)
            backend, cache = "vm", "compiling"
        else:
            fn, cache = _compile(build(name), cc, lib)
    elif cc is not None:
        fn, cache = _compile(build(f"estune_{mkey}"), cc)
    else:
        fn = build(f"estune_{mkey}")
    with _LOCK:
        _MEMORY[mkey] = (fn, backend)
    return Compiled(fn, time.perf_counter() - t0, backend, cache)


def _generate(fn: ca.Function, out_dir: Path) -> Path:
    """Write the C code of ``fn`` into ``out_dir``; returns the source file."""
    src_name = f"{fn.name()}.c"
    gen = ca.CodeGenerator(src_name, {"with_header": False})
    gen.add(fn)
    gen.generate(str(out_dir) + os.sep)
    return out_dir / src_name


def _gcc(cc: str, src: Path, lib: Path) -> None:
    """Compile ``src`` to a temporary library next to it, then move it to ``lib`` atomically
    (another process may have won the race: either library is the same code)."""
    tmp_lib = src.with_suffix(".so")
    proc = subprocess.run([cc, *CFLAGS, "-o", str(tmp_lib), str(src), "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {src.stem} with {cc} failed: {proc.stderr.strip()[:2000]}")
    os.replace(tmp_lib, lib)


def _compile(fn: ca.Function, cc: str, lib: Path | None = None) -> tuple[ca.Function, str]:
    """Generate C for ``fn``, compile it into the disk cache and load it. Without ``lib`` the
    library is named by a hash of the serialised function."""
    name = fn.name()
    out_dir = cache_dir()
    if lib is None:
        digest = hashlib.sha256((fn.serialize() + _CASADI_VERSION + " ".join(CFLAGS) + cc)
                                .encode()).hexdigest()[:32]
        lib = out_dir / f"{name}_{digest}.so"
        if lib.exists():
            return ca.external(name, str(lib)), "disk"
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        _gcc(cc, _generate(fn, Path(tmp)), lib)
    return ca.external(name, str(lib)), "new"


def _compile_in_background(fn: ca.Function, cc: str, lib: Path) -> threading.Thread:
    """Generate the C code now (CasADi work stays in the calling thread), run gcc in a thread."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=lib.parent, prefix=".build-"))
    src = _generate(fn, tmp)

    def work() -> None:
        try:
            _gcc(cc, src, lib)
        except (RuntimeError, OSError):
            pass  # the VM keeps serving; the next foreground miss reports the error
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    thread = threading.Thread(target=work, name=f"gcc-{fn.name()}", daemon=True)
    thread.start()
    return thread


def wait_for_background(timeout: float | None = None) -> None:
    """Wait for pending background compilations (tests, orderly shutdown)."""
    with _LOCK:
        threads = [p[0] for p in _PENDING.values()]
    for t in threads:
        t.join(timeout)


class BufferedCall:
    """``fn`` evaluated through CasADi's buffer interface on numpy arrays bound once.

    Calling a Function with numpy arguments converts every argument to a DM and every result
    back, element by element: for a filter's chunk loop that costs about as much as the
    filter itself (≈ 1 µs per sample each way on the EV EKF). Here the inputs are copied into
    flat column-major buffers that CasADi reads directly and the outputs are written into
    buffers it owns; one object per run (not thread-safe)."""

    def __init__(self, fn: ca.Function) -> None:
        for kind, n, sp in (("input", fn.n_in(), fn.sparsity_in),
                            ("output", fn.n_out(), fn.sparsity_out)):
            for i in range(n):
                if not sp(i).is_dense():
                    raise ValueError(f"BufferedCall: {kind} {i} of {fn.name()} is not dense")
        self._shapes_in = [fn.size_in(i) for i in range(fn.n_in())]
        self._shapes_out = [fn.size_out(i) for i in range(fn.n_out())]
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        # Any: the casadi stubs predate the buffer interface's memoryview-only calls
        self._buffer: Any
        self._buffer, self._evaluate = fn.buffer()
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))  # type: ignore[arg-type]
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))  # type: ignore[arg-type]
        self._name = fn.name()

    def __call__(self, *args: Any) -> list[np.ndarray]:
        """Evaluate on numpy arrays (any layout); returns new arrays of the output shapes.
        An argument with the input's rows and a divisor of its columns is repeated
        horizontally, as a call of a mapped Function does."""
        for dst, a, (rows, cols) in zip(self._args, args, self._shapes_in, strict=True):
            a = np.asarray(a, float)
            if a.ndim < 2 and a.size == rows:
                a = a.reshape(rows, 1)
            if a.ndim == 2 and a.shape[0] == rows and a.shape[1] != cols and a.shape[1] > 0 \
                    and cols % a.shape[1] == 0:
                a = np.tile(a, (1, cols // a.shape[1]))
            dst[:] = a.ravel(order="F")
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"evaluating {self._name} failed (return code "
                               f"{self._buffer.ret()})")
        return [r.reshape(shape, order="F").copy()
                for r, shape in zip(self._res, self._shapes_out, strict=True)]


def clear_memory_cache() -> None:
    """Forget in-process compiled functions (tests use it to measure the disk cache)."""
    with _LOCK:
        _MEMORY.clear()
