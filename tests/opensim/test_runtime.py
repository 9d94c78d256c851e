"""The OpenSim runtime (analysis/opensim/runtime.py): OpenSim's own OpenBLAS runs one kernel on
every x86-64 CPU, whatever the environment asks for, and the environment is left as it was."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from analysis.layout import ROOT
from analysis.opensim.runtime import BLAS_PINNED_MACHINES, OPENSIM_BLAS_CORETYPE

pytest.importorskip("opensim")

PROBE = """
import ctypes, glob, os
from analysis.opensim.runtime import import_opensim
import_opensim()
import opensim
lib = glob.glob(os.path.join(os.path.dirname(opensim.__file__), "..", "opensim.libs", "libopenblas*"))
blas = ctypes.CDLL(lib[0])  # the library OpenSim loaded (same path, same handle)
blas.openblas_get_corename.restype = ctypes.c_char_p
print(blas.openblas_get_corename().decode(), os.environ.get("OPENBLAS_CORETYPE", "-"))
"""


@pytest.mark.skipif(
    platform.machine().lower() not in BLAS_PINNED_MACHINES, reason="the pin is for x86-64 only"
)
@pytest.mark.parametrize("asked", [None, "Sandybridge", "Haswell"])
def test_opensim_runs_the_pinned_blas_kernel_and_the_environment_is_restored(asked):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    if asked:
        env["OPENBLAS_CORETYPE"] = asked
    r = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    core, left = r.stdout.split()
    assert core.lower() == OPENSIM_BLAS_CORETYPE.lower()
    assert left == (asked or "-")
