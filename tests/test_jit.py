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
