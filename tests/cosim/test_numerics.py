"""The numerical libraries' CPU choices are pinned before numpy loads (cosim.numerics): the
same seed then gives the same bits on an AVX2 and an AVX-512 machine."""

import os
import subprocess
import sys

import pytest

from cosim.numerics import _x86_v3

PROBE = ("import os, cosim, numpy; "
         "print(os.environ.get('OPENBLAS_CORETYPE'), os.environ.get('OPENBLAS_NUM_THREADS'))")


def probe(**env):
    base = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS_", "NPY_DISABLE"))}
    out = subprocess.run([sys.executable, "-W", "error::ImportWarning", "-c", PROBE], capture_output=True,
                         text=True, env={**base, **env}, check=True)  # fmt: skip
    return out.stdout.split()


@pytest.mark.skipif(not _x86_v3(), reason="pinned only where the CPU has AVX2 and FMA")
def test_the_blas_kernels_and_threads_are_pinned_before_numpy_loads():
    assert probe() == ["Haswell", "1"]


def test_the_users_own_setting_wins():
    assert probe(OPENBLAS_CORETYPE="Sandybridge", OPENBLAS_NUM_THREADS="2") == ["Sandybridge", "2"]
