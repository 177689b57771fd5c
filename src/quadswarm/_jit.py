"""Numba compilation settings shared by every compiled function.

``fastmath`` is restricted to flags that keep NaN/Inf semantics and the order of
operations (only ``nsz`` and ``contract``, i.e. FMA contraction; no ``nnan``/``ninf``/``reassoc``),
so divergence detection with ``isfinite`` is not optimised away and results do not
depend on re-association.  ``error_model="numpy"`` lets division by zero produce inf/nan
instead of raising, which keeps exception checks out of the loops.

Compiled code is cached on disk.  Numba invalidates a cached function only when *its own*
source file changes, not when a function it inlines from another file changes; the cache
therefore lives in a directory keyed by a hash of the package's sources
(``$QUADSWARM_CACHE_DIR`` or ``~/.cache/quadswarm/numba-<hash>``), so any edit or upgrade
starts from a clean cache.  Only quadswarm's own functions are affected.  The hash leaves out
``reproduce/`` (the report's experiments): it holds no compiled code and nothing compiled imports
it (``tests/test_architecture.py``), so editing the report does not recompile the kernels.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from contextlib import contextmanager
from pathlib import Path

import llvmlite.binding as llvm
import numba
from numba.core import config as _nb_config

FASTMATH = {"nsz", "contract"}

# LLVM's loop vectoriser gives up on a loop whose memory accesses need more run-time overlap
# checks or dependence pairs than a few (defaults 8 / 100): the kernels' lane loops update a dozen
# rows of one array in place, which it would then leave scalar ("too many memory checks needed").
# Raised once, process-wide, before anything is compiled; they only let more loops vectorise.  The
# last one vectorises the remainder of a 512-bit loop with 256-bit vectors (a 4-lane group).
LLVM_OPTIONS = ("-runtime-memory-check-threshold=256", "-vectorize-memory-check-threshold=1024",
                "-memory-check-merge-threshold=1024", "-max-dependences=10000",
                "-epilogue-vectorization-minimum-VF=8")
for _opt in LLVM_OPTIONS:
    llvm.set_option("", _opt)


def simd_features(mode: str | None = None) -> str | None:
    """The CPU feature string numba should compile for, or ``None`` for numba's default.

    LLVM's tuning for recent Intel cores prefers 256-bit vectors even where AVX-512 exists
    (``prefer-256-bit``, against the frequency drop of older parts).  The vectorised kernels are
    bound by their floating-point work, and 512-bit vectors made them ~8-10 % faster on this
    machine's Xeon (measured on the since deleted hand-written sampled kernel, 1000-10 000 agents x
    runs; its 5-agent case was ~9 % slower, 4 lanes filling half a vector).  ``mode`` (default
    ``$QUADSWARM_SIMD``): ``"auto"`` (the default) -> 512-bit where the host has AVX-512F, ``"256"`` ->
    numba's default.  An explicit ``$NUMBA_CPU_FEATURES`` always wins.
    """
    mode = (mode or os.environ.get("QUADSWARM_SIMD", "auto")).strip().lower()
    if mode not in ("auto", "256"):
        raise ValueError(f"QUADSWARM_SIMD: must be 'auto' or '256', got {mode!r}")
    if mode == "256" or os.environ.get("NUMBA_CPU_FEATURES"):
        return None
    feats = llvm.get_host_cpu_features()
    if not feats.get("avx512f", False):
        return None
    return feats.flatten() + ",-prefer-256-bit"


# numba reads CPU_FEATURES when it first compiles in this process (its target context is lazy):
# set here, before any quadswarm function is compiled; without effect if other code compiled first
if _nb_config.CPU_FEATURES is None:
    try:
        _nb_config.CPU_FEATURES = simd_features()
    except ValueError as _err:          # a bad $QUADSWARM_SIMD must not stop the import: say so, use the default
        warnings.warn(f"{_err}; using numba's default vector width", stacklevel=1)


def _source_hash() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    root = Path(__file__).parent
    for p in sorted(root.rglob("*.py")):
        if p.relative_to(root).parts[0] == "reproduce":
            continue
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Directory of quadswarm's compiled-code cache."""
    base = os.environ.get("QUADSWARM_CACHE_DIR")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "quadswarm" / f"numba-{_source_hash()}"


_CACHE_DIR = str(cache_dir())


@contextmanager
def compile_lock(name: str):
    """Hold an exclusive lock, across processes, named ``name`` in the cache directory (a no-op where
    ``fcntl`` is missing).  Around the first call of a cached kernel, where numba compiles it or loads what
    another process compiled: parallel workers (the test suite's, a sweep's processes) then compile a
    kernel once instead of each at the same time.  The lock goes with its process if that dies."""
    try:
        import fcntl
    except ImportError:                    # not POSIX: no lock, each process may compile
        yield
        return
    try:
        d = Path(_CACHE_DIR) / "locks"
        d.mkdir(parents=True, exist_ok=True)
        f = open(d / f"{name}.lock", "a")           # noqa: SIM115 - closed below
    except OSError:                        # a read-only cache directory: numba only warns there, so do we not lock
        yield
        return
    with f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def in_cache(dispatcher, sig: tuple) -> bool | None:
    """Whether numba's disk cache holds ``dispatcher`` compiled for the argument types ``sig`` (``None``: cannot
    tell, e.g. a numba whose cache internals differ).  Reads the cache's index only; loads nothing."""
    try:
        cache = dispatcher._cache
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:                    # noqa: BLE001 - numba internals: any failure means "unknown"
        return None


class FirstCallLocked:
    """A compiled function (a numba dispatcher) compiled for the types of its first call's arguments while
    holding :func:`compile_lock` ``name``; the call itself, and every later one, runs without the lock
    (a long first chunk of a simulation does not make the other processes wait).  A later call with other
    argument types (another record dtype) compiles without the lock.  ``fn`` is :attr:`fn`.

    ``compile_elsewhere(sig)``, if given, compiles ``fn`` for ``sig`` in another process, which writes the disk
    cache; this process then only loads it.  A process that compiles a kernel and runs it can run other code
    than every later process that loads the same kernel: numba links a kernel with its own copies of the
    functions it calls, but in the compiling process the calls may go to the separately compiled callees
    already in its JIT.  The fixed-time kernel with the safety filter gave results 8.9e-15 m apart on the
    two paths (docs/architecture.md, "Compiled code").  With the compilation elsewhere, every process runs
    the cached code.  If that fails (no subprocess, a read-only cache), ``fn`` compiles here, with a warning.
    """

    def __init__(self, fn, name: str, compile_elsewhere=None) -> None:
        self.fn = fn
        self.name = name
        self.compile_elsewhere = compile_elsewhere
        self.loaded = False          # whether the code that runs was loaded from the disk cache
        self._compiled = False

    def compile_for(self, *args) -> None:
        """Compile (or load) for the types of ``args`` under the lock, once (before threads call it)."""
        if not self._compiled:
            with compile_lock(self.name):
                if hasattr(self.fn, "compile"):
                    sig = tuple(numba.typeof(a) for a in args)
                    if self.compile_elsewhere is not None and in_cache(self.fn, sig) is False:
                        self._compile_elsewhere(sig)
                    self.fn.compile(sig)
                    self.loaded = self.fn._cache_hits.get(sig, 0) > 0
            self._compiled = True

    def _compile_elsewhere(self, sig: tuple) -> None:
        from numba.core import event
        # numba's compile event, as if the compilation ran here: the progress bar's notice and its clock
        with event.trigger_event("numba:compile", data={"dispatcher": self.fn, "args": sig, "return_type": None}):
            try:
                self.compile_elsewhere(sig)
            except Exception as err:     # noqa: BLE001 - any failure: compile here instead
                warnings.warn(f"quadswarm: compiling {self.name} in a subprocess failed ({err}); compiling it in "
                              "this process, whose results may differ in the last bits from the runs that load "
                              "it from the cache", RuntimeWarning, stacklevel=3)

    def __call__(self, *args):
        self.compile_for(*args)
        return self.fn(*args)


def _compile(fn, cache: bool = True, **kw):
    """``numba.njit`` with our settings and our cache directory (set only while decorating)."""
    old = _nb_config.CACHE_DIR
    _nb_config.CACHE_DIR = _CACHE_DIR
    try:
        return numba.njit(cache=cache, fastmath=FASTMATH, error_model="numpy", **kw)(fn)
    finally:
        _nb_config.CACHE_DIR = old


def njit(fn=None, *, cache: bool = True):
    """Compile a per-agent function or kernel (cached on disk unless ``cache=False``; fast math that
    keeps NaN/Inf).  Components defined outside the package use it too: ``@quadswarm.njit``, or
    ``@quadswarm.njit(cache=False)`` for code without a source file (a notebook cell, ``exec``)."""
    if fn is None:
        return lambda f: _compile(f, cache=cache)
    return _compile(fn, cache=cache)


def njit_nogil(fn, *, cache: bool = True):
    """Compile a kernel that releases the GIL, so that Python threads can run it on disjoint work side by
    side (the generated kernel's groups, :func:`quadswarm.sim.runner.run_groups`): numba's ``parallel``
    pipeline (parfors) costs 15-20 s of compile time on the generated kernel and buys nothing a thread
    pool over independent groups does not."""
    return _compile(fn, cache=cache, nogil=True)


def njit_borrowed(fn, *, cache: bool = True):
    """Compile a loop that allocates nothing and only reads and writes the arrays it is given, without numba's
    reference counting (``_nrt=False``): numba increfs an array argument on entry and every view it takes,
    and decrefs them at exit, atomic operations that cost ~5 ns each.  A function compiled so may not create
    an array (numba refuses to compile it)."""
    return _compile(fn, cache=cache, _nrt=False)


def njit_parallel(fn, *, cache: bool = True):
    """Compile a kernel that loops over runs with ``numba.prange``."""
    return _compile(fn, cache=cache, parallel=True)


def njit_inline(fn):
    """Like :func:`njit`, and inlined into every caller at numba-IR level (needed for a helper
    called inside a loop that LLVM should vectorise).

    Not LLVM's inliner (numba's ``forceinline``, the ``alwaysinline`` attribute), although that compiles
    faster (first calls of paper 000's and paper 002's compositions 48 / 53 s against 36 / 31 s; numba
    deep-copies a callee's IR at every call site): LLVM inlines after numba's per-function vectoriser has
    run, and the continuous loop ``derivs_rec`` then has no vector instruction (docs/architecture.md).
    """
    return _compile(fn, inline="always")
