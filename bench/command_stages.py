"""Where the time of ``angle --imu FILE`` goes, stage by stage (issue 26).

    .venv/bin/python bench/command_stages.py [--hours 1] [--runs 3]

On a periodic day-long Opal file of :mod:`bench.long_recording` (written into ``build/bench/``
when absent), the stages of :func:`analysis.core.estimate.flexion_from_imus` and of the command
timed one by one in this process (medians of ``--runs``): read, pair clocks, onboard check,
orientation matrices, PCA, angle (eqs. 2-3), joint geometry, motion classes (full rate and
decimated), sign, datum, write (CSV + sidecar); the imports (``import analysis.cli`` in a
fresh interpreter) and the whole command (a child process) for comparison.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from long_recording import LABELS, write_long_opal  # noqa: E402


def _med(fn, runs):
    ts, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def stages(path: Path, runs: int) -> list[tuple[str, float]]:
    from dataclasses import replace

    from analysis.angle import write_outputs
    from analysis.core.axis.pca import flexion_from_axes, pca_axes
    from analysis.core.estimate import _imu_datum, pair_imu_clocks
    from analysis.core.kinematics.geometry import geometry_from_accelerometers
    from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
    from analysis.core.kinematics.segments import PairedSegments
    from analysis.core.motion.classify import classify_motion, motion_inputs_from_orientations
    from analysis.core.motion.decimate import classify_motion_decimated
    from analysis.core.options import MethodOptions
    from analysis.core.sensors.onboard import check_onboard
    from analysis.core.sign.decide import flexion_sign
    from analysis.io.imu import read_imu

    out = []
    names = [LABELS["thigh"], LABELS["shank"]]
    t, rec = _med(lambda: read_imu(path, names), runs)
    out.append(("read (h5py, checks)", t))
    t, (rate, a, b) = _med(lambda: pair_imu_clocks(rec[names[0]], rec[names[1]]), runs)
    out.append(("pair clocks", t))
    t, _ = _med(lambda: check_onboard(a, b, float(rate)), runs)
    out.append(("onboard check", t))
    t, (d_a, d_b) = _med(
        lambda: (quat_wxyz_to_matrix(a.quat_wxyz), quat_wxyz_to_matrix(b.quat_wxyz)), runs
    )
    out.append(("orientation matrices", t))
    t, ax = _med(lambda: pca_axes(d_a, d_b, a.gyro_rad_s, b.gyro_rad_s, "B"), runs)
    out.append(("PCA (eq. 1)", t))
    t, (theta, _, _) = _med(lambda: flexion_from_axes(d_a, d_b, ax.axis_a, ax.axis_b), runs)
    out.append(("angle (eqs. 2-3)", t))
    seg = PairedSegments.from_quaternions(
        a.quat_wxyz, b.quat_wxyz, a.gyro_rad_s, b.gyro_rad_s, d_g_a=d_a, d_g_b=d_b,
        rate_hz=float(rate), acc_thigh_m_s2=a.acc_m_s2, acc_shank_m_s2=b.acc_m_s2,
    )  # fmt: skip
    t, geom = _med(lambda: geometry_from_accelerometers(seg), runs)
    out.append(("joint geometry (accelerometers)", t))
    seg = replace(seg, geometry=geom)
    inputs = motion_inputs_from_orientations(seg, ax.axis_a, ax.axis_b, theta)
    t, motion = _med(lambda: classify_motion(inputs, float(rate)), runs)
    out.append(("motion classes, full rate (what the method runs)", t))
    t, _ = _med(lambda: classify_motion_decimated(inputs, float(rate)), runs)
    out.append(("motion classes, decimated (not switched on)", t))
    from analysis.core.kinematics.geometry import straight_leg_angle

    def sign():
        theta0 = straight_leg_angle(geom, *flexion_from_axes(d_a, d_b, ax.axis_a, ax.axis_b)[1:])
        return flexion_sign(seg, theta, theta0, ax.axis_b, ax.axis_b_g, motion)

    t, _ = _med(sign, runs)
    out.append(("sign (every rule; includes a second eq. 2-3)", t))
    from analysis.core.estimate import flexion_from_imus

    est = flexion_from_imus(a, b)
    t, _ = _med(lambda: _imu_datum(est.result, seg, a.time_s, MethodOptions(), "bench", None), runs)
    out.append(("datum", t))
    from analysis.angle import angle_from_imu

    time_s, res, info = angle_from_imu(path, names[0], names[1])
    with tempfile.TemporaryDirectory() as d:
        t, _ = _med(lambda: write_outputs(Path(d) / "k.csv", time_s, res, info), runs)
    out.append(("write (CSV + sidecar)", t))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    path = ROOT / "build" / "bench" / f"day_{args.hours:g}h.h5"
    if not path.exists():
        write_long_opal(path, args.hours)
    py = sys.executable

    def child(code):
        return lambda: subprocess.run([py, "-c", code], cwd=ROOT, check=True)

    t_imp, _ = _med(child("import analysis.cli"), args.runs)
    with tempfile.TemporaryDirectory() as d:
        cmd = [py, "-m", "analysis", "angle", "--imu", str(path), "--thigh", LABELS["thigh"],
               "--shank", LABELS["shank"], "--out", f"{d}/k.csv"]  # fmt: skip
        t_cmd, _ = _med(
            lambda: subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True), args.runs
        )
    rows = [("imports (import analysis.cli, fresh interpreter)", t_imp)] + stages(path, args.runs)
    print(f"| stage, {args.hours:g} h two-sensor Opal at 128 Hz | median (s) |")
    print("| --- | --- |")
    for name, t in rows:
        print(f"| {name} | {t:.3f} |")
    print(f"| **the command end to end** (child process) | {t_cmd:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
