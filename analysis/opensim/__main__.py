"""OpenSim scaling and inverse kinematics on marker files (paper section 3.3).

``python -m analysis.opensim scale --static STATIC.c3d --subject S --out DIR [--mass-kg M]``
    scales the project's generic model to a static trial.
``python -m analysis.opensim ik --model S_scaled.osim --markers TRIAL.c3d [...] --out-dir DIR``
    inverse kinematics of one or more trials.

The manifest-driven rules of the Makefile are :mod:`analysis.opensim.stage`. Bad input: one
line on stderr naming the file or field, exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from analysis.errors import InputError, exit_status
from analysis.opensim.ik import ik_trial
from analysis.opensim.runtime import DEFAULT_PARAMS_PATH, load_params
from analysis.opensim.scale import scale_subject

__all__ = ["main"]


def _command(args) -> None:
    """The body of :func:`main` (``scale`` or ``ik``)."""
    prm = load_params(args.params)
    if args.cmd == "scale":
        r = scale_subject(
            args.static,
            args.subject,
            args.out,
            generic_model=args.generic,
            mass_kg=args.mass_kg,
            params=prm,
            log_path=args.log,
        )
        f = " ".join(
            f"{b}={np.mean(v):.3f}"
            for b, v in r["scale_factors"].items()
            if b != "ground" and not b.endswith("_offset")
        )
        print(f"{args.subject}: wrote {r['model']} (scale factors {f})")
    else:
        if args.out and len(args.markers) > 1:
            raise InputError("--out", "give --out-dir for several --markers files")
        for mk in args.markers:  # one process for several trials: imports paid once
            out = args.out or str(Path(args.out_dir) / f"{Path(mk).stem}_ik.mot")
            r = ik_trial(
                args.model,
                mk,
                out,
                start_s=args.start,
                end_s=args.end,
                params=prm,
                log_path=args.log,
            )
            s = r.summary()
            print(
                f"{mk}: wrote {r.mot_path} ({s['n_frames']} frames, marker RMS "
                f"{1000 * s['marker_rms_m']:.1f} mm, max {1000 * s['marker_max_m']:.1f} mm, "
                f"IK {s['elapsed_s']:.1f} s wall / {s['cpu_s']:.1f} s CPU; "
                f"dropped {len(r.dropped_markers)} non-model markers)"
            )


def main(argv: list[str] | None = None) -> int:
    """Command line: ``scale`` and ``ik`` subcommands (module docstring). Exit 2 on bad input."""
    ap = argparse.ArgumentParser(
        prog="python -m analysis.opensim", description=__doc__.splitlines()[0]
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("scale", help="scale the generic model to a static trial")
    a.add_argument("--static", required=True, help="static trial, C3D or TRC (lab frame, mm)")
    a.add_argument("--subject", required=True, help='subject id, e.g. "Y1"')
    a.add_argument("--out", required=True, help="output folder, e.g. build/opensim/Y1")
    a.add_argument("--mass-kg", type=float, default=None)
    a.add_argument("--generic", default=None, help="generic model (default: built into --out)")
    a.add_argument("--params", default=str(DEFAULT_PARAMS_PATH))
    a.add_argument(
        "--log", default=None, help="OpenSim log file (default build/opensim/opensim.log)"
    )
    b = sub.add_parser("ik", help="inverse kinematics of one trial")
    b.add_argument("--model", required=True, help="scaled .osim")
    b.add_argument(
        "--markers",
        required=True,
        nargs="+",
        help="trial markers, C3D or TRC (lab frame, mm); several files with --out-dir",
    )
    g = b.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="output .mot, e.g. build/opensim/Y1/Y1_TUG06_ik.mot")
    g.add_argument("--out-dir", help="folder for <markers stem>_ik.mot of each --markers file")
    b.add_argument("--start", type=float, default=None, help="IK window start, s")
    b.add_argument("--end", type=float, default=None, help="IK window end, s")
    b.add_argument("--params", default=str(DEFAULT_PARAMS_PATH))
    b.add_argument("--log", default=None)
    args = ap.parse_args(argv)
    return exit_status(
        lambda: _command(args),
        also={ImportError: lambda e: f"opensim: cannot import the OpenSim Python package ({e})"},
    )


if __name__ == "__main__":
    sys.exit(main())
