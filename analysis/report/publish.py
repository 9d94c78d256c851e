"""Publish one executed notebook into ``rendered/`` (the targets outside ``make all``).

``python -m analysis.report.publish build/nb/10_methods.ipynb --rendered rendered``

``make methods`` and ``make factorial`` run it after their notebook: the notebook is copied
machine-independent as ``.ipynb`` and rendered to ``.html``
(:func:`analysis.report.index.publish_notebook`), and ``rendered/README.md`` is rewritten to
list every published notebook (:func:`analysis.report.index.publish_one`). ``make all``'s own
publishing (:func:`analysis.report.index.publish_rendered`) leaves these notebooks in place.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.errors import exit_status
from analysis.report.index import publish_one

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.report.publish", description=__doc__.splitlines()[0]
    )
    ap.add_argument("notebook", type=Path, help="an executed notebook (.ipynb)")
    ap.add_argument("--rendered", type=Path, required=True, help="the published folder")
    args = ap.parse_args(argv)

    def body() -> None:
        publish_one(args.notebook, args.rendered)

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
