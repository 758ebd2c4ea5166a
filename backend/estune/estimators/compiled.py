"""Build, compile and cache looped CasADi functions (the filters' whole-record loops).

A filter describes its loop as a CasADi Function built on demand. ``get_compiled`` returns it
compiled to a shared library with the system C compiler (C code from CasADi's code generator,
or from the caller's ``generate``: the filters' ``loop_c``; ``gcc -O2``, see ``CFLAGS``),
loaded through ``casadi.external``; without a compiler, or with
``jit=False``, it returns the Function itself, evaluated by CasADi's virtual machine.
``BufferedCall`` evaluates such a function on numpy arrays without per-call conversions.

Two cache levels, so that a slider re-run never recompiles:
- in-process, keyed by a cheap description (model name, params, Ts, substeps, options);
- on disk under ``$ESTUNE_CACHE_DIR`` (default ``~/.cache/estune``), keyed by that description
  plus a hash of the source files the function is generated from (model and filter modules),
  or, when those are unknown, a hash of the serialised symbolic function itself; either way a
  change in a model or a filter never picks up a stale library.

Both are bounded per family (filter kind and model): a slider that tries a new model parameter
or ``substeps`` on every move adds one variant each time, and only the ``variant_cap()`` most
recently used variants stay (``ESTUNE_JIT_CACHE_VARIANTS``, default 16; LRU by file mtime on
disk, touched on use). Several processes share the cache directory: libraries are written to a
temporary name and renamed, and a library that another process pruned is built again.
Background compilation (``background(True)``, or ``ESTUNE_JIT_BACKGROUND=1``) runs gcc on one
worker thread with a short queue: a miss is answered by the VM at once, and when the queue is
full the VM keeps answering without compiling, so a burst of new variants never queues gcc
runs without bound. ``prefetch`` queues a variant nobody asked for yet (the neighbouring MHE
window lengths of a live N slider) on the same worker, only while the queue has more than one
free slot, so a miss the user waits for always finds room.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import queue
import re
import shutil
import subprocess
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

#: flags for the generated C code (what the benchmarks were measured with); -fno-math-errno
#: lets gcc inline sqrt (no errno bookkeeping; results unchanged). -O3 and -march=native
#: measured no faster on the filters. -fno-semantic-interposition lets gcc inline CasADi's
#: helpers (casadi_sq, casadi_fabs, fmin/fmax): with -fPIC they are exported, so by default
#: each use is a call through the PLT that spills every live register (results unchanged;
#: EV EKF, 1 RK4 sub-step: 8 % less CPU).
CFLAGS = ("-O2", "-fno-math-errno", "-fno-semantic-interposition", "-shared", "-fPIC")
#: ``ESTUNE_JIT_CFLAGS=native``: opt-in flags for this machine's CPU. ``-ffp-contract=off``
#: keeps gcc from fusing a*b+c into FMA instructions (which -march=native enables and which
#: round differently), so the results stay bit-for-bit those of ``CFLAGS``
#: (tests/backend/test_ekf_ukf.py checks it); the library is cached under its own name.
NATIVE_CFLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-fno-math-errno",
                 "-fno-semantic-interposition", "-shared", "-fPIC")
#: ``ESTUNE_JIT_CFLAGS=fast``: opt-in, not bit-for-bit. gcc may reassociate, fuse
#: multiply-adds and divide by reciprocals (CasADi turns x*(1/y) back into x/y, so only the
#: compiler can); finite-math-only stays off for the NaN/Inf tests the filters' flags and
#: missing measurements rely on. The parts of -ffast-math are named one by one: -ffast-math
#: (or -funsafe-math-optimizations) on gcc's link line adds crtfastmath.o, whose constructor
#: sets flush-to-zero for the whole process that loads the library (the server, a test run:
#: every subnormal in numpy became 0). Results move by ~1e-15 to 1e-12 relative
#: (benchmarks/results.md; tests/backend/test_compiled_driver.py checks filterpy agreement).
FAST_CFLAGS = ("-O3", "-march=native", "-fno-math-errno", "-fno-signed-zeros",
               "-fno-trapping-math", "-fassociative-math", "-freciprocal-math",
               "-fno-semantic-interposition", "-shared", "-fPIC")
_TIERS = {"native": NATIVE_CFLAGS, "fast": FAST_CFLAGS}


def cflags() -> tuple[str, ...]:
    """The flags compiled loops are built with: ``CFLAGS``, or ``NATIVE_CFLAGS`` /
    ``FAST_CFLAGS`` when ``ESTUNE_JIT_CFLAGS`` is ``native`` / ``fast``."""
    choice = os.environ.get("ESTUNE_JIT_CFLAGS", "").strip().lower()
    return _TIERS.get(choice, CFLAGS)


@functools.cache
def _cpu() -> str:
    """This machine's CPU model and feature flags (from /proc/cpuinfo where there is one)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or platform.machine()
    keep = [ln for ln in lines if ln.startswith(("model name", "flags"))][:2]
    return hashlib.sha256("\n".join(keep).encode()).hexdigest()[:16]


def cpu_identity(flags: tuple[str, ...]) -> dict[str, str]:
    """For -march=native builds, the CPU the code is for (a cache directory shared by
    different machines must not hand one a library with instructions it lacks); else empty,
    so the default builds keep their library names."""
    return {"cpu": _cpu()} if "-march=native" in flags else {}

#: memory key -> (function, backend, family), least recently used first
_MEMORY: OrderedDict[str, tuple[ca.Function, str, str]] = OrderedDict()
#: memory key -> (done event, library path, function name) of background compilations
_PENDING: dict[str, tuple[threading.Event, Path, str]] = {}
#: background gcc jobs waiting for the worker (beyond this, misses are served by the VM only)
_QUEUE_SIZE = 2
#: (compiler, C source or a generator of it into a folder, library, done, flags)
_JOBS: queue.Queue[tuple[str, Path | Callable[[Path], Path], Path, threading.Event,
                         tuple[str, ...]]] = queue.Queue(_QUEUE_SIZE)
_WORKER: list[threading.Thread] = []
_BACKGROUND: ContextVar[bool | None] = ContextVar("estune_jit_background", default=None)
_CASADI_VERSION = str(ca.CasadiMeta.version())
_LOCK = threading.Lock()
#: ($CC, $PATH) -> (compiler or None,)
_COMPILER: dict[tuple[str | None, str | None], tuple[str | None]] = {}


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
    """The C compiler to use: ``$CC`` if set, else gcc or cc on PATH; None when there is none.
    (Looked up once per ``$CC``/``$PATH``: ``shutil.which`` stats every PATH entry, ≈ 1 ms,
    a third of a whole battery EKF run.)"""
    env = (os.environ.get("CC"), os.environ.get("PATH"))
    hit = _COMPILER.get(env)
    if hit is not None:
        return hit[0]
    found = None
    for cand in (env[0], "gcc", "cc"):
        if cand and shutil.which(cand):
            found = cand
            break
    _COMPILER[env] = (found,)
    return found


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
    """``ESTUNE_JIT_BACKGROUND=1`` (or inside ``background(True)``): on a cache miss, answer with
    the virtual machine at once and compile in a background thread (for interactive use: the
    first slider run of a big model need not wait for gcc); later calls pick up the library
    when it is ready."""
    chosen = _BACKGROUND.get()
    if chosen is not None:
        return chosen
    return os.environ.get("ESTUNE_JIT_BACKGROUND", "").strip().lower() in ("1", "true", "yes")


@contextlib.contextmanager
def background(on: bool = True) -> Iterator[None]:
    """Compile in the background (or not) inside the block, whatever the environment says;
    the service's quick runs use it so that no request thread waits for gcc."""
    token = _BACKGROUND.set(on)
    try:
        yield
    finally:
        _BACKGROUND.reset(token)


def variant_cap() -> int:
    """Compiled variants kept per family, on disk and in memory (``ESTUNE_JIT_CACHE_VARIANTS``,
    default 16, at least 1)."""
    try:
        return max(1, int(os.environ.get("ESTUNE_JIT_CACHE_VARIANTS", "16")))
    except ValueError:
        return 16


def family(memory_key: dict[str, Any]) -> str:
    """The group a variant is counted in: the filter (or function kind) and the model."""
    kind = memory_key.get("filter") or memory_key.get("kind") or "fn"
    name = re.sub(r"[^a-z0-9]+", "_", f"{kind}_{memory_key.get('model', '')}".lower())
    return name.strip("_")[:48]


def _remember(mkey: str, fam: str, fn: ca.Function, backend: str) -> None:
    """Keep ``fn`` in memory, dropping the least recently used variants of its family past the
    cap (callers hold ``_LOCK``)."""
    _MEMORY[mkey] = (fn, backend, fam)
    _MEMORY.move_to_end(mkey)
    same = [k for k, v in _MEMORY.items() if v[2] == fam]
    for k in same[: max(0, len(same) - variant_cap())]:
        del _MEMORY[k]


def prune_disk(fam: str, keep: Path | None = None) -> None:
    """Delete the least recently used libraries of ``fam`` past the cap. Safe while other
    processes write and prune: a file that vanishes meanwhile is skipped (a process that has a
    library loaded keeps its mapping; the next one to want it builds it again)."""
    found = []
    for p in cache_dir().glob(f"estune_{fam}_*.so"):
        if not _LIBRARY.fullmatch(p.name) or family_of_library(p) != fam:
            continue  # another family whose name starts like this one
        with contextlib.suppress(OSError):
            found.append((p.stat().st_mtime, p))
    found.sort(reverse=True)
    cap = variant_cap()
    kept = 1 if keep is not None else 0
    for _mtime, p in found:
        if p == keep:
            continue
        if kept < cap:
            kept += 1
            continue
        with contextlib.suppress(OSError):
            p.unlink()


def _load(name: str, lib: Path) -> ca.Function | None:
    """The library's function, marked as recently used; None when it vanished (pruned by
    another process) or cannot be loaded."""
    try:
        os.utime(lib)
        return ca.external(name, str(lib))
    except (OSError, RuntimeError):
        return None


#: writes the C source of a built function into a folder, returns the file
Generator = Callable[[ca.Function, Path], Path]


def get_compiled(memory_key: dict[str, Any], build: Callable[[str], ca.Function],
                 jit: bool = True,
                 sources: Callable[[], list[Path] | None] | None = None,
                 generate: Generator | None = None) -> Compiled:
    """Return the function described by ``memory_key``, building it with ``build(name)`` once.

    ``build`` must return a Function called ``name`` (a valid C identifier); it is only called on
    a cache miss. With ``sources`` (a callable giving the files the function is generated from:
    model and filter code; only called on a miss), a compiled library on disk is found from the
    key and the sources' contents without building anything; otherwise from a hash of the
    serialised function (built first). ``generate(fn, folder)`` writes the C code compiled for
    ``fn`` (default: CasADi's code generator on ``fn``; the filters write their own loop around
    the step, ``loop_c``); the VM always evaluates ``fn`` itself.
    """
    gen = generate or _generate
    t0 = time.perf_counter()
    cc = compiler() if jit else None
    flags = cflags()
    mkey = _memory_key(memory_key, cc, flags)
    fam = family(memory_key)
    with _LOCK:
        pending = _PENDING.get(mkey)
        if pending is not None and pending[0].is_set():
            del _PENDING[mkey]
            done = _load(pending[2], pending[1])  # the background compilation finished
            if done is not None:
                _remember(mkey, fam, done, "gcc")
            pending = None
        hit = _MEMORY.get(mkey)
        if hit is not None:
            _MEMORY.move_to_end(mkey)
    if hit is not None:
        return Compiled(hit[0], time.perf_counter() - t0, hit[1], "memory")
    files = sources() if (sources is not None and cc) else None
    src = sources_digest(files) if files else None
    backend, cache = ("gcc" if cc else "vm"), "new"
    if cc is not None and src is not None:
        name, lib = _library(mkey, fam, src, cc, flags)
        loaded = _load(name, lib) if lib.exists() else None
        if loaded is not None:
            fn, cache = loaded, "disk"
        elif pending is not None:  # queued or compiling already (a prefetch): the VM answers
            fn = build(name)
            backend, cache = "vm", "compiling"
        elif background_compilation():
            fn = build(name)
            event = _compile_in_background(fn, cc, lib, gen, flags)
            if event is not None:
                with _LOCK:
                    _PENDING[mkey] = (event, lib, name)
                backend, cache = "vm", "compiling"
            else:  # gcc is busy: the VM answers, the next miss tries again
                return Compiled(fn, time.perf_counter() - t0, "vm", "new")
        else:
            fn, cache = _compile(build(name), cc, gen, flags, lib)
            prune_disk(fam, keep=lib)
    elif cc is not None:
        fn, cache = _compile(build(f"estune_{fam}_{mkey}"), cc, gen, flags)
        prune_disk(fam)
    else:
        fn = build(f"estune_{fam}_{mkey}")
    with _LOCK:
        _remember(mkey, fam, fn, backend)
    return Compiled(fn, time.perf_counter() - t0, backend, cache)


def _memory_key(memory_key: dict[str, Any], cc: str | None, flags: tuple[str, ...]) -> str:
    return describe_key({**memory_key, "jit": cc is not None, "casadi": _CASADI_VERSION,
                         **({"cflags": flags} if flags != CFLAGS else {})})


def _library(mkey: str, fam: str, src: str, cc: str, flags: tuple[str, ...]) -> tuple[str, Path]:
    """The function name and the disk-cache path of a variant whose sources are known."""
    digest = describe_key({'key': mkey, 'sources': src, 'cc': cc, 'flags': flags,
                           **cpu_identity(flags)})
    name = f"estune_{fam}_{digest}"
    return name, cache_dir() / f"{name}.so"


def prefetch(memory_key: dict[str, Any], build: Callable[[str], ca.Function],
             sources: Callable[[], list[Path] | None],
             lock: contextlib.AbstractContextManager[Any] | None = None,
             generate: Generator | None = None) -> bool:
    """Compile a variant in the background before anyone asks for it (as ``get_compiled``
    would build it: same key, same library). Nothing happens (False) without a compiler or
    known sources, when the variant is in memory, pending or on disk already, or when the
    worker's queue has no more than one free slot (that one is kept for a miss a user waits
    for), and with ``ESTUNE_JIT_PREFETCH=0``. ``build`` then runs on the worker, inside
    ``lock`` (the model's lock: its CasADi functions are not used from two threads at once),
    followed by gcc; True when queued."""
    cc = compiler()
    off = os.environ.get("ESTUNE_JIT_PREFETCH", "1").strip().lower() in ("0", "false", "no")
    if cc is None or off:
        return False
    flags = cflags()
    mkey = _memory_key(memory_key, cc, flags)
    fam = family(memory_key)
    with _LOCK:
        if mkey in _MEMORY or mkey in _PENDING or _JOBS.qsize() >= _QUEUE_SIZE - 1:
            return False
    files = sources()
    src = sources_digest(files) if files else None
    if src is None:
        return False
    name, lib = _library(mkey, fam, src, cc, flags)
    if lib.exists():
        return False
    lib.parent.mkdir(parents=True, exist_ok=True)

    gen = generate or _generate

    def write(folder: Path) -> Path:
        with lock if lock is not None else contextlib.nullcontext():
            return gen(build(name), folder)

    event = threading.Event()
    with _LOCK:
        if mkey in _PENDING or _JOBS.qsize() >= _QUEUE_SIZE - 1:
            return False
        try:
            _JOBS.put_nowait((cc, write, lib, event, flags))
        except queue.Full:
            return False
        _PENDING[mkey] = (event, lib, name)
        _start_worker()
    return True


def _generate(fn: ca.Function, out_dir: Path) -> Path:
    """Write the C code of ``fn`` into ``out_dir``; returns the source file."""
    src_name = f"{fn.name()}.c"
    gen = ca.CodeGenerator(src_name, {"with_header": False})
    gen.add(fn)
    gen.generate(str(out_dir) + os.sep)
    return out_dir / src_name


def _gcc(cc: str, src: Path, lib: Path, flags: tuple[str, ...] | None = None) -> None:
    """Compile ``src`` to a temporary library next to it, then move it to ``lib`` atomically
    (another process may have won the race: either library is the same code)."""
    flags = flags or cflags()
    tmp_lib = src.with_suffix(".so")
    proc = subprocess.run([cc, *flags, "-o", str(tmp_lib), str(src), "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {src.stem} with {cc} failed: {proc.stderr.strip()[:2000]}")
    os.replace(tmp_lib, lib)


def _compile(fn: ca.Function, cc: str, generate: Generator, flags: tuple[str, ...],
             lib: Path | None = None) -> tuple[ca.Function, str]:
    """Generate C for ``fn``, compile it with ``flags`` (those its key was made with) into the
    disk cache and load it. Without ``lib`` the library is named by a hash of the serialised
    function."""
    name = fn.name()
    out_dir = cache_dir()
    if lib is None:
        build = " ".join(flags) + cc + "".join(cpu_identity(flags).values())
        digest = hashlib.sha256((fn.serialize() + _CASADI_VERSION + build)
                                .encode()).hexdigest()[:32]
        lib = out_dir / f"{name}_{digest}.so"
        loaded = _load(name, lib) if lib.exists() else None
        if loaded is not None:
            return loaded, "disk"
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        _gcc(cc, generate(fn, Path(tmp)), lib, flags)
    return ca.external(name, str(lib)), "new"


def _compile_in_background(fn: ca.Function, cc: str, lib: Path, generate: Generator,
                           flags: tuple[str, ...]) -> threading.Event | None:
    """Generate the C code now (CasADi work stays in the calling thread) and queue gcc for the
    one background worker; None (nothing queued) when the queue is full."""
    if _JOBS.full():
        return None
    lib.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=lib.parent, prefix=".build-"))
    src = generate(fn, tmp)
    event = threading.Event()
    try:
        _JOBS.put_nowait((cc, src, lib, event, flags))
    except queue.Full:
        shutil.rmtree(tmp, ignore_errors=True)
        return None
    with _LOCK:
        _start_worker()
    return event


def _start_worker() -> None:
    """The one background gcc thread, started on first use (callers hold ``_LOCK``)."""
    if not _WORKER or not _WORKER[0].is_alive():
        _WORKER[:] = [threading.Thread(target=_background_worker, name="estune-gcc",
                                       daemon=True)]
        _WORKER[0].start()


def _background_worker() -> None:
    while True:
        cc, job, lib, event, flags = _JOBS.get()
        folder: Path | None = None
        try:
            if isinstance(job, Path):  # a miss: its C code was generated by the caller
                src, folder = job, job.parent
            elif lib.exists():  # a prefetch another process built meanwhile
                continue  # (``finally`` still marks the job done)
            else:  # a prefetch: generate the C code here first
                folder = Path(tempfile.mkdtemp(dir=lib.parent, prefix=".build-"))
                src = job(folder)
            _gcc(cc, src, lib, flags)
            prune_disk(family_of_library(lib), keep=lib)
        except Exception:  # noqa: BLE001 - the VM keeps serving; a foreground miss reports it
            pass
        finally:
            if folder is not None:
                shutil.rmtree(folder, ignore_errors=True)
            event.set()
            _JOBS.task_done()


def family_of_library(lib: Path) -> str:
    """``estune_<family>_<24 hex>[_<32 hex>].so`` -> family."""
    m = _LIBRARY.fullmatch(lib.name)
    return m.group(1) if m else ""


_LIBRARY = re.compile(r"estune_([a-z0-9_]+?)_[0-9a-f]{24}(?:_[0-9a-f]{32})?\.so")


def wait_for_background(timeout: float | None = None) -> None:
    """Wait for pending background compilations (tests, orderly shutdown)."""
    with _LOCK:
        events = [p[0] for p in _PENDING.values()]
    for e in events:
        e.wait(timeout)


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

    # the raw interface: callers that fill inputs and read outputs in place (the filter driver)
    def arg(self, i: int) -> np.ndarray:
        """Input ``i``'s flat column-major buffer (write the argument into it)."""
        return self._args[i]

    def res(self, i: int) -> np.ndarray:
        """Output ``i``'s flat column-major buffer, valid until the next evaluation."""
        return self._res[i]

    def evaluate(self) -> None:
        """Evaluate on the current contents of the input buffers."""
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"evaluating {self._name} failed (return code "
                               f"{self._buffer.ret()})")


#: id(fn) -> (fn, idle BufferedCalls); the entry holds fn, so its id is not reused meanwhile
_POOL: OrderedDict[int, tuple[ca.Function, list[BufferedCall]]] = OrderedDict()
_POOL_FUNCTIONS = 32
#: (id(fn), n, threads) -> (fn, fn.map(n, "thread", threads)), most recently used last
_MAPPED: OrderedDict[tuple[int, int, int], tuple[ca.Function, ca.Function]] = OrderedDict()
_POOL_LOCK = threading.Lock()


@contextlib.contextmanager
def pooled(fn: ca.Function) -> Iterator[BufferedCall]:
    """A ``BufferedCall`` of ``fn`` for the block, reused across calls (creating one costs
    ≈ 0.5 ms: buffers and CasADi's work memory); concurrent blocks get separate ones."""
    with _POOL_LOCK:
        entry = _POOL.get(id(fn))
        call = entry[1].pop() if entry is not None and entry[1] else None
    if call is None:
        call = BufferedCall(fn)
    try:
        yield call
    finally:
        with _POOL_LOCK:
            entry = _POOL.get(id(fn))
            if entry is None:
                entry = _POOL[id(fn)] = (fn, [])
            _POOL.move_to_end(id(fn))
            if len(entry[1]) < 4:
                entry[1].append(call)
            while len(_POOL) > _POOL_FUNCTIONS:
                _POOL.popitem(last=False)


def mapped(fn: ca.Function, n: int, threads: int) -> ca.Function:
    """``fn.map(n, "thread", threads)``, built once per function and n (a Monte Carlo of
    tuning trials calls the same map again and again)."""
    key = (id(fn), n, threads)
    with _POOL_LOCK:
        hit = _MAPPED.get(key)
        if hit is not None:
            _MAPPED.move_to_end(key)
            return hit[1]
    out = fn.map(n, "thread", threads)
    with _POOL_LOCK:
        _MAPPED[key] = (fn, out)
        while len(_MAPPED) > _POOL_FUNCTIONS:
            _MAPPED.popitem(last=False)
    return out


def clear_memory_cache() -> None:
    """Forget in-process compiled functions (tests use it to measure the disk cache)."""
    with _LOCK:
        _MEMORY.clear()
