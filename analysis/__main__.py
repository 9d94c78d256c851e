"""``python -m analysis``: see :mod:`analysis.cli`."""

import sys

from analysis.cli import main

__all__ = ["console_main"]


def console_main() -> int:
    """The ``angle`` command of the installed package (``pip install .``, pyproject.toml):
    ``angle ARGS`` is ``python -m analysis angle ARGS`` (:func:`analysis.cli.main`)."""
    return main(["angle", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
