"""Numba compilation settings shared by every compiled function.

``fastmath`` is restricted to flags that keep NaN/Inf semantics and the order of
operations (only ``nsz`` and ``contract``, i.e. FMA contraction; no ``nnan``/``ninf``/``reassoc``),
so divergence detection with ``isfinite`` is not optimised away and results do not
depend on re-association.  ``error_model="numpy"`` lets division by zero produce inf/nan
instead of raising, which keeps exception checks out of the loops.

Compiled code is cached on disk.  Numba invalidates a cached function only when *its own*
source file changes, not when a function it inlines from another file changes; the cache
therefore lives in a directory keyed by a hash of the whole package's sources
(``$QUADSWARM_CACHE_DIR`` or ``~/.cache/quadswarm/numba-<hash>``), so any edit or upgrade
starts from a clean cache.  Only quadswarm's own functions are affected.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import llvmlite.binding as llvm
import numba
from numba.core import config as _nb_config

FASTMATH = {"nsz", "contract"}

# LLVM's loop vectoriser gives up on a loop whose memory accesses need more run-time overlap
# checks or dependence pairs than a few (defaults 8 / 100): the kernels' lane loops update a dozen
# rows of one array in place, which it would then leave scalar ("too many memory checks needed").
# Raised once, process-wide, before anything is compiled; they only let more loops vectorise.
LLVM_OPTIONS = ("-runtime-memory-check-threshold=256", "-vectorize-memory-check-threshold=1024",
                "-memory-check-merge-threshold=1024", "-max-dependences=10000")
for _opt in LLVM_OPTIONS:
    llvm.set_option("", _opt)


def _source_hash() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    root = Path(__file__).parent
    for p in sorted(root.rglob("*.py")):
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


def _compile(fn, **kw):
    """``numba.njit`` with our settings and our cache directory (set only while decorating)."""
    old = _nb_config.CACHE_DIR
    _nb_config.CACHE_DIR = _CACHE_DIR
    try:
        return numba.njit(cache=True, fastmath=FASTMATH, error_model="numpy", **kw)(fn)
    finally:
        _nb_config.CACHE_DIR = old


def njit(fn):
    """Compile a per-agent function or kernel (cached, fast math that keeps NaN/Inf)."""
    return _compile(fn)


def njit_parallel(fn):
    """Compile a kernel that loops over runs with ``numba.prange``."""
    return _compile(fn, parallel=True)


def njit_inline(fn):
    """Like :func:`njit`, and inlined into every caller at numba-IR level (needed for a helper
    called inside a loop that LLVM should vectorise)."""
    return _compile(fn, inline="always")
