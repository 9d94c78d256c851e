"""Make rule: OpenSim inverse kinematics of a subject's trials (the truth, section 3.3).

``python -m analysis.opensim.stage_ik --manifest M --subject S --trials 6,7 --model OSIM
--build-dir BUILD [--inventory INGEST.csv]``

IK of the trials' anatomical markers (the ``markers_c3d`` rows of the manifest), inside the
ingest stage's trial bounds when the inventory is given. Writes each trial's motion at
:func:`analysis.layout.opensim_ik_path` and the summary at
:func:`analysis.layout.ik_summary_path`. One process per subject: loading OpenSim and the
model costs about 2 s, as much as a trial's solve, so subjects (not trials) are the parallel
make jobs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from analysis.files import atomic_path
from analysis.io.manifest import read_manifest, require_file
from analysis.io.markers import read_markers
from analysis.layout import ik_summary_path, opensim_ik_path
from analysis.opensim.ik import ik_trial
from analysis.opensim.runtime import load_params
from analysis.opensim.stage import ik_window, parse_trials, run_rule

__all__ = ["ik", "main"]


def ik(
    manifest: str | Path,
    subject: str,
    trials: list[int],
    model: str | Path,
    build_dir: str | Path,
    inventory: str | Path | None = None,
    margin_s: float = 0.5,
) -> Path:
    """IK of a subject's trials in one process (the model is loaded once).

    Each trial's window is its ingest bounds ± ``margin_s`` (s) when ``inventory`` (the
    ingest stage's table) is given — the truth is only compared inside the bounds — else the
    whole trial. ``ik.csv`` has one row per trial: window, frames, marker RMS and maximum
    error (mm), markers used and dropped. Returns its path.
    """
    man = read_manifest(manifest)
    prm = load_params()
    rows = []
    model = str(Path(model).resolve())
    for trial in trials:
        c3d = require_file(man, "markers_c3d", subject, trial)
        start, end = ik_window(inventory, trial, margin_s)
        if end is not None:
            end = min(end, float(read_markers(c3d).time_s[-1]))
        mot = opensim_ik_path(build_dir, subject, trial).resolve()
        mot.parent.mkdir(parents=True, exist_ok=True)
        r = ik_trial(model, c3d, mot, start_s=start, end_s=end, params=prm)
        s = r.summary()
        rows.append(
            {
                "subject": subject,
                "trial": int(trial),
                "start_s": float(r.time_s[0]),
                "end_s": float(r.time_s[-1]),
                "n_frames": s["n_frames"],
                "marker_rms_mm": 1000 * s["marker_rms_m"],
                "marker_max_mm": 1000 * s["marker_max_m"],
                "n_markers": len(r.markers_used),
                "dropped_markers": " ".join(r.dropped_markers),
            }
        )
    summary = ik_summary_path(build_dir, subject)
    with atomic_path(summary) as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.4f", lineterminator="\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.opensim.stage_ik", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--subject", required=True)
    ap.add_argument("--trials", required=True, help="comma-separated, e.g. 6,7,8")
    ap.add_argument("--model", required=True, help="the subject's scaled model")
    ap.add_argument(
        "--build-dir", required=True, help="the build folder (layout of analysis.layout)"
    )
    ap.add_argument("--inventory", help="the ingest stage's table: IK only inside the trial bounds")
    args = ap.parse_args(argv)

    def rule() -> Path:
        trials = parse_trials(args.trials)
        return ik(args.manifest, args.subject, trials, args.model, args.build_dir, args.inventory)

    return run_rule("ik", args.subject, rule)


if __name__ == "__main__":
    sys.exit(main())
