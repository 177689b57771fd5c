"""Compilation settings: the SIMD width choice."""

import os
import subprocess
import sys

import llvmlite.binding as llvm
import pytest

from quadswarm import _jit


def test_simd_features_follow_the_host_and_the_switches(monkeypatch):
    monkeypatch.delenv("NUMBA_CPU_FEATURES", raising=False)
    assert _jit.simd_features("256") is None
    auto = _jit.simd_features("auto")
    if llvm.get_host_cpu_features().get("avx512f", False):
        assert auto is not None and "+avx512f" in auto and auto.endswith(",-prefer-256-bit")
    else:
        assert auto is None
    monkeypatch.setenv("NUMBA_CPU_FEATURES", "+sse2")      # an explicit numba setting wins
    assert _jit.simd_features("auto") is None
    monkeypatch.setenv("QUADSWARM_SIMD", "wide")
    with pytest.raises(ValueError, match="QUADSWARM_SIMD"):
        _jit.simd_features()


def test_a_bad_simd_setting_warns_and_keeps_the_default():
    env = {**os.environ, "QUADSWARM_SIMD": "wide"}
    env.pop("NUMBA_CPU_FEATURES", None)
    strict = "import warnings; warnings.simplefilter('error'); import quadswarm._jit"
    out = subprocess.run([sys.executable, "-c", strict], env=env, capture_output=True, text=True)
    assert out.returncode != 0 and "QUADSWARM_SIMD" in out.stderr     # the warning, made an error here
    show = "import quadswarm._jit; from numba.core import config; print(config.CPU_FEATURES)"
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", show], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "None"


def test_compile_lock_makes_a_second_process_wait():
    """A process asking for a held compile lock waits until it is released (then loads, not compiles)."""
    import time
    env = {**os.environ, "QUADSWARM_CACHE_DIR": _jit._CACHE_DIR}
    child = ("import sys, time; from quadswarm._jit import compile_lock\n"
             "print('ready', flush=True); t = time.perf_counter()\n"
             "with compile_lock('test-lock'):\n"
             "    print(time.perf_counter() - t, flush=True)\n")
    with _jit.compile_lock("test-lock"):
        p = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True, env=env)
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.5)                     # the child is at the lock: it must wait for this release
    waited = float(p.stdout.readline())
    assert p.wait(timeout=60) == 0 and waited > 0.3       # 0.5 s less the time from 'ready' to the lock


def test_first_call_locked_passes_calls_through():
    f = _jit.FirstCallLocked(lambda a, b: a + b, "test-first-call")
    assert f(1, 2) == 3 and f(3, 4) == 7 and f.fn(5, 6) == 11


def test_first_call_locked_compiles_once_under_the_lock(monkeypatch):
    import numba
    import numpy as np
    held = []
    real = _jit.compile_lock

    class Spy:
        def __init__(self, name):
            self.cm = real(name)

        def __enter__(self):
            held.append(True)
            return self.cm.__enter__()

        def __exit__(self, *e):
            held.append(False)
            return self.cm.__exit__(*e)

    monkeypatch.setattr(_jit, "compile_lock", Spy)
    @numba.njit
    def add(a, b):
        return a + b

    f = _jit.FirstCallLocked(add, "test-compile")
    assert f(np.ones(2), 2.0).tolist() == [3.0, 3.0]
    assert held == [True, False] and len(add.signatures) == 1     # compiled once, for these types
    assert f(np.ones(3), 1.0).tolist() == [2.0] * 3 and held == [True, False] and len(add.signatures) == 1


def _cached_add(tmp_path, monkeypatch, tag: str):
    """A fresh dispatcher of ``add`` (defined in a file, so numba can cache it) compiled into ``tmp_path``'s cache."""
    import importlib.util
    monkeypatch.setattr(_jit, "_CACHE_DIR", str(tmp_path / "cache"))
    src = tmp_path / "cached_add.py"
    if not src.exists():
        src.write_text("from quadswarm._jit import njit\n\n\n@njit\ndef add(a, b):\n    return a + b\n")
    spec = importlib.util.spec_from_file_location(f"cached_add_{tag}", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.add


def test_a_kernel_compiled_elsewhere_is_loaded_from_the_cache_here(tmp_path, monkeypatch):
    """With ``compile_elsewhere`` the first call's compilation happens in that callable (here a second
    dispatcher of the same function, standing in for the subprocess), and the code that runs is loaded from
    the disk cache it wrote -- never compiled in this process; a later process finds it cached and compiles
    nothing anywhere."""
    import numpy as np
    calls = []

    def elsewhere(sig):
        calls.append(sig)
        _cached_add(tmp_path, monkeypatch, f"child{len(calls)}").compile(sig)

    first = _jit.FirstCallLocked(_cached_add(tmp_path, monkeypatch, "a"), "test-elsewhere", elsewhere)
    assert first(np.ones(2), 2.0).tolist() == [3.0, 3.0]
    assert len(calls) == 1 and first.loaded and not first.fn._cache_misses     # loaded, not compiled here
    later = _jit.FirstCallLocked(_cached_add(tmp_path, monkeypatch, "b"), "test-elsewhere", elsewhere)
    assert _jit.in_cache(later.fn, calls[0]) is True
    assert later(np.ones(2), 1.0).tolist() == [2.0, 2.0] and len(calls) == 1 and later.loaded


def test_a_failed_compilation_elsewhere_warns_and_compiles_here(tmp_path, monkeypatch):
    import numpy as np

    def broken(sig):
        raise RuntimeError("no subprocess here")

    f = _jit.FirstCallLocked(_cached_add(tmp_path, monkeypatch, "c"), "test-broken", broken)
    with pytest.warns(RuntimeWarning, match="no subprocess here"):
        assert f(np.ones(2), 2.0).tolist() == [3.0, 3.0]
    assert not f.loaded and sum(f.fn._cache_misses.values()) == 1
