"""Command line of the factorial study: ``python -m analysis.factorial``.

    python -m analysis.factorial [--design default] [--params params/factorial.yaml]
        [--cohort params/cohort.yaml] [--out build/factorial/default]
        [--scheduler tcp://host:8786] [--jobs 2] [--max-cells N] [--no-progress] [--report]

Computes the missing cells of the design on Dask (a LocalCluster of ``--jobs`` workers, or
the existing cluster at ``--scheduler``; ``--jobs 0`` without Dask) into the resumable Parquet
dataset ``<out>/cells`` (:mod:`analysis.factorial.engine`), and prints one summary line. Bad
input prints ``error: <where>: <what>`` on stderr and exits with status 2. ``--report`` then
prints the designed effects that answer the paper's hypothesis 2
(:func:`analysis.factorial.analysis.hypothesis2_answer`; needs every cell).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cohort.generate import load_params
from analysis.cohort.world import load_world_params
from analysis.errors import exit_status
from analysis.factorial.analysis import hypothesis2_answer, study_tables
from analysis.factorial.design import load_design
from analysis.factorial.engine import read_dataset, run_design
from analysis.layout import BUILD_DIR, factorial_dir, params_path, repository_path

__all__ = ["load_cohort", "main"]


def load_cohort(path: str | Path) -> tuple[dict, dict]:
    """The cohort's instrument parameters and its world parameters (world seed replaced by the
    cohort seed, as the generator does)."""
    p = load_params(path)
    wp = load_world_params(repository_path(p["world_params"]))
    wp["seed"] = int(p["seed"])
    return p, wp


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    ap = argparse.ArgumentParser(
        prog="python -m analysis.factorial", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--design", default="default")
    ap.add_argument("--params", default=str(params_path("factorial")))
    ap.add_argument("--cohort", default=str(params_path("cohort")))
    ap.add_argument("--out", default=None, help="default: build/factorial/<design>")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ap.add_argument("--jobs", type=int, default=2, help="LocalCluster workers (0: serial)")
    ap.add_argument("--max-cells", type=int, default=None)
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--report", action="store_true", help="print the hypothesis-2 effects")
    args = ap.parse_args(argv)

    def body() -> int:
        design = load_design(args.params, args.design)
        cohort, world_params = load_cohort(args.cohort)
        out = Path(args.out) if args.out else factorial_dir(BUILD_DIR, args.design)
        s = run_design(
            design,
            out,
            cohort,
            world_params,
            scheduler=args.scheduler or None,
            jobs=args.jobs,
            progress=not args.no_progress,
            max_cells=args.max_cells,
        )
        where = args.scheduler or f"LocalCluster of {args.jobs} workers"
        print(
            f"factorial {design.name}: {s['n_done_before'] + s['n_computed']}/{s['n_cells']} cells "
            f"({s['n_computed']} computed now on {where}, {s['wall_s']:.0f} s) -> {out / 'cells'}"
        )
        if args.report and s["n_done_before"] + s["n_computed"] == s["n_cells"]:
            tables = study_tables(read_dataset(out), design)
            print("\n".join(hypothesis2_answer(tables)))
        return 0

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
