"""Compile a generated kernel in a separate process, into the disk cache (``python -m quadswarm.sim.compile_child``).

:func:`compile_in_subprocess` runs this module with a pickled request on its standard input: the generated
source file, its module name, the laws bound into it (numba dispatchers, pickled), the argument types and
numba's target CPU.  The child executes the file as a module, compiles ``integrate`` for the types (which
writes the cache) and exits; the caller then loads the cached code (:class:`quadswarm._jit.FirstCallLocked`
says why the compilation runs elsewhere).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

__all__ = ["compile_in_subprocess"]


def compile_in_subprocess(name: str, path: Path, laws: dict, sig: tuple) -> None:
    """Compile ``integrate`` of the generated file ``path`` (module ``name``, globals ``laws``) for the argument
    types ``sig`` in a child process, into this process's cache directory; raises ``RuntimeError`` with the
    child's last line of error output if it fails."""
    from numba.core import config

    from .._jit import _CACHE_DIR
    request = pickle.dumps({"name": name, "path": str(path), "laws": laws, "sig": sig,
                            "cpu_name": config.CPU_NAME, "cpu_features": config.CPU_FEATURES})
    env = dict(os.environ, QUADSWARM_CACHE_DIR=_CACHE_DIR)
    done = subprocess.run([sys.executable, "-m", "quadswarm.sim.compile_child"], input=request,
                          capture_output=True, env=env, check=False)
    if done.returncode != 0:
        lines = done.stderr.decode("utf-8", "replace").strip().splitlines() or [f"exit code {done.returncode}"]
        raise RuntimeError(lines[-1])


def _main() -> int:
    from numba.core import config
    request = pickle.loads(sys.stdin.buffer.read())
    # the parent's target CPU (set before anything compiles here: numba reads it at its first compilation)
    config.CPU_NAME = request["cpu_name"]
    config.CPU_FEATURES = request["cpu_features"]
    from .generated import _module_from_file
    mod = _module_from_file(request["name"], Path(request["path"]), request["laws"])
    mod.integrate.compile(request["sig"])
    return 0


if __name__ == "__main__":
    sys.exit(_main())
