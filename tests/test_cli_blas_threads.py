"""`taskc` processes run OpenBLAS on one thread unless the environment says otherwise (the
planner's small products lose several times over with threads on loaded cores)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

#: Imports what the ``taskc`` command imports first, then asks numpy's OpenBLAS its thread count.
PROBE = """
import ctypes
import taskc.cli
import numpy
maps = open('/proc/self/maps').read().split()
lib = next((p for p in maps if 'openblas' in p and p.endswith('.so')), None)
names = ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads64_', 'openblas_get_num_threads')
calls = [getattr(ctypes.CDLL(lib), n, None) for n in names] if lib else []
print(next((f() for f in calls if f is not None), 'unknown'))
"""


def _threads(extra_env: dict[str, str]) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    env.update(extra_env)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    value = out.stdout.strip()
    if value == "unknown" or not sys.platform.startswith("linux"):
        pytest.skip("numpy's BLAS is not an OpenBLAS this probe can ask")
    return value


def test_the_cli_runs_blas_on_one_thread():
    assert _threads({}) == "1"


def test_the_environment_can_still_choose():
    assert _threads({"OPENBLAS_NUM_THREADS": "2"}) == "2"
