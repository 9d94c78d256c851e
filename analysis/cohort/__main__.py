"""Command line: ``python -m analysis.cohort`` generates the synthetic TUG cohort.

    python -m analysis.cohort [--params params/cohort.yaml] [--out build/data/synthetic]
        [--manifest data-manifest.csv] [--subjects Y1,Y2] [--trials 6,7] [--seed N]
        [--jobs N] [--no-progress]

Paper sections 3.1–3.3 (see :mod:`analysis.cohort.generate`). Bad input (an unknown or
mistyped key in the parameters file, a bad subject/trial list) prints one line
``error: <where>: <what>`` on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
import time

from analysis.cohort.generate import (
    DEFAULT_OUT,
    DEFAULT_PARAMS,
    GenerateRun,
    generate_cohort,
    load_params,
)
from analysis.errors import InputError, exit_status
from analysis.layout import MANIFEST_PATH

__all__ = ["main"]


def _parse_list(text: str, where: str, conv):
    try:
        return [conv(x.strip()) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(where, f"cannot parse {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    ap = argparse.ArgumentParser(
        prog="python -m analysis.cohort", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--params", default=str(DEFAULT_PARAMS))
    ap.add_argument("--out", default=str(DEFAULT_OUT))
    ap.add_argument("--manifest", default=str(MANIFEST_PATH))
    ap.add_argument("--subjects", default=None, help="comma-separated, e.g. Y1,Y2")
    ap.add_argument("--trials", default=None, help="comma-separated TUG trials, e.g. 6,7")
    ap.add_argument("--seed", type=int, default=None, help="overrides the seed of --params")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    def body() -> int:
        params = load_params(args.params)
        if args.seed is not None:
            params["seed"] = args.seed
        subjects = _parse_list(args.subjects, "--subjects", str) if args.subjects else None
        trials = _parse_list(args.trials, "--trials", int) if args.trials else None
        t0 = time.perf_counter()
        summary = generate_cohort(
            params,
            args.out,
            args.manifest,
            subjects,
            trials,
            run=GenerateRun(jobs=args.jobs, progress=not args.no_progress),
        )
        dt = time.perf_counter() - t0
        print(
            f"{summary['n_trials']} trials, {summary['n_files']} files -> {summary['out']} "
            f"in {dt:.1f} s ({summary['provenance']})"
        )
        return 0

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
