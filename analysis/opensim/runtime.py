"""The OpenSim runtime: importing it, its log, and the settings file ``params/opensim.yaml``.

``opensim`` is imported only when a function needs it (:func:`import_opensim`, a one-line
:class:`~analysis.errors.InputError` when the package is missing), so the method and its CLI
work without OpenSim. OpenSim's own logging goes to a file, never to the console:
:func:`opensim_log` points ``opensim.Logger`` at a file sink and redirects the process's
stdout/stderr file descriptors around OpenSim calls (the console sink of OpenSim 4.6 cannot
be removed from Python).

**One BLAS kernel on every x86-64 CPU.** OpenSim's wheel carries its own OpenBLAS, which picks
its kernel for the CPU it finds (Haswell's FMA kernels here, others elsewhere). The IK solve
rounds differently with each: forcing ``OPENBLAS_CORETYPE=Sandybridge`` on this machine moved
the cohort's IK coordinates by up to 6e-5 degrees at the solver accuracy 1e-9, which changed
last printed digits of 12 published files. :func:`import_opensim` therefore loads OpenSim with
``OPENBLAS_CORETYPE`` set to :data:`OPENSIM_BLAS_CORETYPE` (``Prescott``, SSE3 without FMA:
every x86-64 CPU runs it, and the same instructions round the same way on each) and restores
the variable afterwards, so the rest of the process and its children keep theirs. Three trials
of subject Y4 took 9.7 s CPU with it and 9.5 s with the Haswell kernel. Other architectures
(ARM) keep OpenBLAS's own choice.
"""

from __future__ import annotations

import contextlib
import os
import platform
import sys
from pathlib import Path

from analysis.errors import InputError
from analysis.layout import PARAMS_DIR
from analysis.params import load_params_file

__all__ = [
    "DEFAULT_PARAMS_PATH",
    "DEFAULT_LOG",
    "OPENSIM_BLAS_CORETYPE",
    "BLAS_PINNED_MACHINES",
    "import_opensim",
    "load_params",
    "opensim_log",
]

#: the OpenBLAS kernel OpenSim runs with on x86-64 (module docstring)
OPENSIM_BLAS_CORETYPE = "Prescott"
#: ``platform.machine()`` (lower case) of the CPUs it is pinned on: x86-64 (the Makefile's
#: ``BLAS_CORETYPE`` default tests ``uname -m`` against the same names)
BLAS_PINNED_MACHINES = ("x86_64", "amd64")

DEFAULT_PARAMS_PATH = PARAMS_DIR / "opensim.yaml"


#: OpenSim's log file; the Makefile sets OPENSIM_LOG_DIR to build/log.
DEFAULT_LOG = Path(os.environ.get("OPENSIM_LOG_DIR", str(Path("build") / "log"))) / "opensim.log"


def import_opensim():
    """Import ``opensim`` lazily (the rest of ``analysis`` works without it).

    OpenSim opens a default file sink ``opensim.log`` in the current directory at its first
    log message; it is removed here so that logging goes only where :func:`opensim_log` says.
    On x86-64, OpenSim's OpenBLAS is loaded with the kernel :data:`OPENSIM_BLAS_CORETYPE`.
    """

    pin = "opensim" not in sys.modules and platform.machine().lower() in BLAS_PINNED_MACHINES
    saved = os.environ.get("OPENBLAS_CORETYPE")
    if pin:  # read once, when OpenSim's OpenBLAS is loaded (module docstring)
        os.environ["OPENBLAS_CORETYPE"] = OPENSIM_BLAS_CORETYPE
    try:
        import opensim as osim
    except ImportError:
        raise InputError(
            "opensim", "the opensim package is not installed (pip install opensim)"
        ) from None
    finally:
        if pin and saved is None:
            os.environ.pop("OPENBLAS_CORETYPE", None)
        elif pin:
            os.environ["OPENBLAS_CORETYPE"] = saved
    osim.Logger.removeFileSink()
    return osim


def load_params(path: str | Path = DEFAULT_PARAMS_PATH) -> dict:
    """Read and check ``params/opensim.yaml`` (filter, IK weights, scaling measurements)
    against ``params/schema/opensim.schema.json`` (:func:`analysis.params.load_params_file`)."""
    return load_params_file(path, "opensim")


@contextlib.contextmanager
def opensim_log(log_path: str | Path | None = None, level: str = "Warn"):
    """Send OpenSim's log to ``log_path`` (appending) and keep the console quiet.

    Sets ``opensim.Logger`` to ``level`` (default Warn: the per-frame Info lines of the
    IK tool cost time and are in the marker-error report anyway) and redirects file
    descriptors 1 and 2 to the file for the duration (OpenSim's console sink writes
    there). Restores everything afterwards, also on error.
    """
    osim = import_opensim()

    lp = Path(log_path) if log_path else DEFAULT_LOG
    lp.parent.mkdir(parents=True, exist_ok=True)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    fd = os.open(lp, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        osim.Logger.setLevelString(level)
        yield lp
    finally:
        with contextlib.suppress(Exception):
            import ctypes

            ctypes.CDLL(None).fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for f in (*saved, fd):
            os.close(f)
