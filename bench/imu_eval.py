"""Every axis estimator x orientation option on the real IMU recordings in ../shared/realdata.

    .venv/bin/python bench/imu_eval.py [--realdata ../shared/realdata] [--out build/bench/imu_eval]

Truth-free checks (issue "Every common IMU recording in", part 3): no optical reference comes
with these recordings, so each knee is reported by what the method says about itself, read
through the project's own readers (:mod:`analysis.io.imu`) and the one estimation path
(:func:`analysis.core.estimate.flexion_from_imus`):

* OpenSim's Xsens thigh-shank pair (``opensim-imu/xsens/MT_012005D6_031-000_*``);
* the OpenSense walk, both legs (orientation, no gyroscope: the angular velocity is the
  orientation's derivative; ``opensim-imu/opensense-example``);
* the APDM pendulum's two mechanical hinges (``opensim-imu/apdm/imuData01.csv``);
* qmt's full-body recording, both legs (``qmt-full-body``, MATLAB .mat read with scipy here:
  a research data file, not a lab format).

Per knee x orientation source x axis estimator: the PCA variance fraction (the paper's quality),
the axis's angle from the PCA axis of the same samples (thigh frame A / shank frame B, deg),
the flexion sign's rule and confidence, the motion classes found, the knee angle's range
(2-98 %, deg, with the ``auto`` datum) and its zero-mean RMS difference from the PCA angle of
the same orientation (deg), and for ``onboard`` the verdict of the file orientation's check
against its gyroscope (:mod:`analysis.core.sensors.onboard`). Written as ``<out>.csv`` / ``<out>.md``;
a clone without ``../shared`` cannot make it, so it is not a published table (README quotes it
with this command).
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

from analysis.core.estimate import flexion_from_imus  # noqa: E402
from analysis.core.options import AXES, MethodOptions  # noqa: E402
from analysis.core.sensors.imu import ImuSeries  # noqa: E402
from analysis.core.sensors.orientation import ORIENTATIONS  # noqa: E402
from analysis.errors import AxisError, InputError  # noqa: E402
from analysis.io.imu import read_imu, read_imu_files, read_imu_folder  # noqa: E402
from analysis.report.tables import write_table  # noqa: E402


def _qmt(realdata: Path) -> dict:
    """The qmt recording's two knees as {name: (thigh, shank)} ImuSeries (100 Hz)."""
    import scipy.io

    f = realdata / "qmt-full-body" / "full_body_example_data.mat"
    if not f.is_file():
        return {}
    m = scipy.io.loadmat(f, squeeze_me=True, struct_as_record=False)
    t = np.asarray(m["t"], float)

    def series(seg):
        s = m[seg]
        return ImuSeries(
            t, np.asarray(s.quat, float), np.asarray(s.gyr, float), np.asarray(s.acc, float)
        )

    return {
        f"qmt {side} knee": (series(f"upper_leg_{side}"), series(f"lower_leg_{side}"))
        for side in ("left", "right")
    }


def knees(realdata: Path) -> dict:
    """Every real knee: {name: (thigh ImuSeries, shank ImuSeries)}."""
    imu = realdata / "opensim-imu"
    out = {}
    x = imu / "xsens"
    if x.is_dir():
        rec = read_imu_files({"thigh": x / "MT_012005D6_031-000_00B4227B.txt",
                              "shank": x / "MT_012005D6_031-000_00B421AF.txt"})  # fmt: skip
        out["OpenSim Xsens pair"] = (rec["thigh"], rec["shank"])
    o = imu / "opensense-example"
    if o.is_dir():
        rec = read_imu_folder(
            o, None, o / "myIMUMappings.xml", ["femur_r", "tibia_r", "femur_l", "tibia_l"]
        )
        out["OpenSense walk right"] = (rec["femur_r"], rec["tibia_r"])
        out["OpenSense walk left"] = (rec["femur_l"], rec["tibia_l"])
    a = imu / "apdm" / "imuData01.csv"
    if a.is_file():
        rec = read_imu(a, ["Upper", "Middle", "Lower"])
        out["APDM pendulum Upper-Middle"] = (rec["Upper"], rec["Middle"])
        out["APDM pendulum Middle-Lower"] = (rec["Middle"], rec["Lower"])
    out.update(_qmt(realdata))
    return out


def _row(name, orientation, axis, est, pca) -> dict:
    r = est.result
    x = np.asarray(r.flexion_deg, float)
    lo, hi = np.nanpercentile(x, [2.0, 98.0])
    d = x - pca.result.flexion_deg
    d = d[np.isfinite(d)]
    ang = est.axis_quality.get("pca_axis_angle_deg", {"A": 0.0, "B": 0.0})
    return {
        "knee": name,
        "orientation": orientation,
        "axis": axis,
        "pc1_fraction": float(r.quality),
        "axis_vs_pca_A_deg": ang["A"],
        "axis_vs_pca_B_deg": ang["B"],
        "sign_rule": r.sign_rule,
        "sign_confident": bool(r.sign_confident),
        "motion": "" if r.motion is None else r.motion.summary().removeprefix("motion: "),
        "range_p2_deg": float(lo),
        "range_p98_deg": float(hi),
        "rms0_vs_pca_deg": float(np.sqrt(np.mean((d - d.mean()) ** 2))) if d.size else np.nan,
        "datum_rule": est.datum.rule,
        "onboard_check": _onboard_check(est.orientation_info.get("onboard_check")),
        "error": "",
    }


def _onboard_check(info: dict | None) -> str:
    """The onboard orientation check's verdicts, thigh / shank (``onboard`` rows only)."""
    if not info:
        return ""

    def one(c):
        return c["verdict"] + (
            f" {c['rotation_deg']:.0f} deg" if c["verdict"] == "realigned" else ""
        )

    return f"{one(info['thigh'])} / {one(info['shank'])}"


def rows(realdata: Path) -> list[dict]:
    out = []
    for name, (thigh, shank) in knees(realdata).items():
        for orientation in ORIENTATIONS:
            pca = None
            for axis in AXES:
                try:
                    est = flexion_from_imus(
                        thigh, shank, MethodOptions(axis=axis, orientation=orientation)
                    )
                except (InputError, AxisError) as exc:
                    out.append(
                        {"knee": name, "orientation": orientation, "axis": axis, "error": str(exc)}
                    )
                    continue
                pca = est if axis == "pca" else pca
                if pca is not None:
                    out.append(_row(name, orientation, axis, est, pca))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realdata", type=Path, default=ROOT.parent / "shared" / "realdata")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "bench" / "imu_eval")
    args = ap.parse_args(argv)
    if not args.realdata.is_dir():
        print(f"error: {args.realdata}: folder not found (the real recordings)", file=sys.stderr)
        return 2
    df = pd.DataFrame(rows(args.realdata))
    write_table(df, args.out, float_format="%.2f")
    print(args.out.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
