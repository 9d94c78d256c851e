"""``python -m analysis``: see :mod:`analysis.cli`.

The command runs with one BLAS / OpenMP thread unless the environment says otherwise (set
before NumPy loads its BLAS): its matrix products are stacked 3x3 ones, which BLAS threads only
slow down, and on a machine that other jobs share they make them several times slower
(``flexion_from_axes`` on a 10-min piece: 0.19 s with OpenBLAS's threads, 0.024 s with one,
under a load average of 12 on 2 cores). ``make`` sets the same for its jobs.
"""

import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from analysis.cli import main  # noqa: E402

__all__ = ["console_main"]


def console_main() -> int:
    """The ``angle`` command of the installed package (``pip install .``, pyproject.toml):
    ``angle ARGS`` is ``python -m analysis angle ARGS`` (:func:`analysis.cli.main`)."""
    return main(["angle", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
