"""Sign and datum per synthetic motion, both paths: the evidence behind docs/motion.md.

    .venv/bin/python bench/motion_eval.py [--out build/bench/motion_eval]

Every motion of ``analysis/cohort/motions.py: make_motion`` (sit-to-stand at three speeds, squats,
jumps, running from 2.5 to 9 m/s, forward and backward walking, turning in place, a TUG,
seated cycling), with lateral and anterior sensors, on the marker path
(:func:`analysis.core.estimate.flexion_from_triads`) and the IMU path
(:func:`analysis.core.estimate.flexion_from_imus`), default options (the ``auto`` datum):
whether the flexion sign is right (the sign of the correlation with the generator's knee
angle), whether it is confident, the deciding rule, the motion classes found, the datum's rule
and confidence, its offset from the truth (mean of output minus truth, deg, after the sign) and
the absolute RMSE. Written as ``<out>.csv`` and ``<out>.md``; the last line counts the
estimates that are wrong and confident (must be 0) and the absolute RMSE median and maximum.
Not a published table: the motions are the tests' generator.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from analysis.cohort.motions import MOTIONS, make_motion  # noqa: E402
from analysis.core.kinematics.metrics import rmse  # noqa: E402
from analysis.core.kinematics.rotations import wrap_deg  # noqa: E402
from analysis.core.options import MethodOptions  # noqa: E402
from analysis.report.tables import write_table  # noqa: E402

PLACEMENTS = ("lateral", "anterior-both")


def _estimate(h: dict, path: str):
    from analysis.core.estimate import flexion_from_imus, flexion_from_triads

    if path == "markers":
        t = h["triads"]
        return flexion_from_triads(t["thigh"], t["shank"], h["rate_hz"], MethodOptions())
    return flexion_from_imus(h["imu"]["thigh"], h["imu"]["shank"], MethodOptions())


def _truth_on(h: dict, est, path: str) -> np.ndarray:
    """The generator's knee angle on the estimate's samples."""
    theta = np.asarray(h["theta_deg"], float)
    if path == "markers":
        return theta
    t = np.arange(theta.size) / float(h["rate_hz"])
    return np.interp(est.time_s - est.time_s[0] + h["imu"]["thigh"].time_s[0], t, theta)


def row(kind: str, placement: str, path: str) -> dict:
    """One motion x placement x path (module docstring)."""
    h = make_motion(kind, placement, seed=3)
    est = _estimate(h, path)
    r = est.result
    x = np.asarray(r.flexion_deg, float)
    truth = _truth_on(h, est, path)
    ok = np.isfinite(x) & np.isfinite(truth)
    corr = float(np.corrcoef(np.unwrap(x[ok], period=360.0), truth[ok])[0, 1])
    right = corr > 0
    out = x if right else -x
    m = rmse(truth, out)
    return {
        "motion": kind,
        "placement": placement,
        "path": path,
        "sign": "right" if right else "WRONG",
        "confident": bool(r.sign_confident),
        "sign_rule": r.sign_rule,
        "classes": "" if r.motion is None else r.motion.summary().removeprefix("motion: "),
        "datum_rule": est.datum.rule,
        "datum_confident": bool(est.datum.confident),
        "datum_offset_deg": float(np.nanmean(wrap_deg(out[ok] - truth[ok]))),
        "rmse_abs_deg": m.absolute,
        "rmse0_deg": m.zero_mean,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "bench" / "motion_eval")
    args = ap.parse_args(argv)
    rows = [row(k, pl, p) for k in MOTIONS for pl in PLACEMENTS for p in ("markers", "imu")]
    df = pd.DataFrame(rows)
    write_table(df, args.out, float_format="%.2f")
    wrong_conf = int(((df.sign == "WRONG") & df.confident).sum())
    summary = (
        f"{len(df)} estimates: {int((df.sign == 'right').sum())} right "
        f"({int(((df.sign == 'right') & df.confident).sum())} confident), "
        f"{int((df.sign == 'WRONG').sum())} wrong, {wrong_conf} wrong and confident; "
        f"absolute RMSE median {df.rmse_abs_deg.median():.2f} deg, max {df.rmse_abs_deg.max():.2f}"
    )
    md = args.out.with_suffix(".md")
    md.write_text(md.read_text() + "\n" + summary + "\n")
    print(md.read_text())
    return 0 if wrong_conf == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
