"""Numba compilation settings shared by every compiled function.

``fastmath`` is restricted to flags that keep NaN/Inf semantics and the order of
operations (only ``nsz`` and ``contract``, i.e. FMA contraction; no ``nnan``/``ninf``/``reassoc``),
so divergence detection with ``isfinite`` is not optimised away.
``error_model="numpy"`` lets division by zero produce inf/nan instead of raising,
which is what allows loops to be compiled without exception checks.
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "contract"}

#: decorator for per-agent functions and kernels (cached, fast math that keeps NaN/Inf)
njit = numba.njit(cache=True, fastmath=FASTMATH, error_model="numpy")

#: decorator for kernels that loop over runs with ``numba.prange``
njit_parallel = numba.njit(cache=True, fastmath=FASTMATH, error_model="numpy", parallel=True)
