"""The environment of the worker processes that quadswarm spawns (``quadswarm reproduce``, ``quadswarm sweep``).

numpy's and scipy's OpenBLAS start a pool of threads at import, one per CPU, that spin for a while after each
call into BLAS or LAPACK.  A worker does no large linear algebra (its work is the compiled kernels, which run
their own threads), so those spinning threads only take CPU from the other workers: in ``perf`` they were 9 %
of the samples of a robustness batch's process, and that process's user time fell from 12.0 to 11.0 s with
``OPENBLAS_NUM_THREADS=1`` at the same wall time.  A spawned process reads the variables when it imports numpy,
so they are set in this process's environment while the workers start, unless the user has set them.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["BLAS_THREAD_VARIABLES", "one_blas_thread"]

#: the variables that size the BLAS libraries' thread pools (OpenBLAS, and MKL where numpy is built on it)
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Within the block, processes started from this one use one BLAS thread (each variable of
    :data:`BLAS_THREAD_VARIABLES` the user has not set is ``"1"``); afterwards the environment is as before."""
    added = [k for k in BLAS_THREAD_VARIABLES if k not in os.environ]
    for k in added:
        os.environ[k] = "1"
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)
