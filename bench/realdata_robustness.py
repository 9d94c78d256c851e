"""The real trials when the sensors or the files are not the markers' ideal ones (issue 23).

    .venv/bin/python bench/realdata_robustness.py [--shared ../shared/realdata]

The leg-trials of ``data/realdata/leg_trials.csv`` and ``other_triads.csv`` (both tables of
``bench/realdata_eval.py``), five ways, each summarised by the bounds of
``tests/test_realdata_motion.py`` (IMU path only but for the resamplings and the cycles):

* **shank axes**: the angle between the joint geometry's shank long axis and the mean
  vertical of the slow samples (:func:`analysis.core.motion.features.segment_long_axes`,
  :func:`~analysis.core.motion.features.mean_vertical_axes`, the classes' ``slow``), on the
  marker path's functional centre and on the virtual IMUs' accelerometer joint centre, and
  the IMU geometry's angle from the marker one's (the check behind ``SHANK_REST_MAX_DEG``);
* **60 Hz** and **200 Hz**: the markers resampled (``scipy.signal.resample_poly``), then
  both paths (the marker path on the resampled trajectories, the IMU path's virtual IMUs made
  from them);
* **sensor errors** (seeds 1 and 2): white noise (gyroscope 0.5 deg/s, accelerometer 0.05
  m/s^2 per sample), a constant bias per sensor (gyroscope 1 deg/s, accelerometer 0.1 m/s^2,
  one-sigma) and an onboard orientation that drifts (tilt 2 deg, heading 5 deg over the trial);

and, on **both paths**, the **single cycles**: every sit-to-stand and squat trial cut to each
of its single rises, sits and squats (:func:`analysis.evaluate.single_cycles`, from the
annotation: a file of one repetition, 1.5-3.9 s, as many labs record them).

Prints the summaries and writes ``build/bench/realdata_robustness.csv`` (one row per check and
leg-trial). Not a published table: a clone without ``../shared`` cannot rebuild it.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scipy.signal import resample_poly  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from analysis.angle import prepared_triads  # noqa: E402
from analysis.core.estimate import flexion_from_imus, flexion_from_triads  # noqa: E402
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ  # noqa: E402
from analysis.core.kinematics.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix  # noqa: E402
from analysis.core.kinematics.segments import PairedSegments  # noqa: E402
from analysis.core.motion.classify import motion_inputs_from_orientations  # noqa: E402
from analysis.core.motion.features import (  # noqa: E402
    mean_vertical_axes,
    segment_long_axes,
    stillness,
    unwrapped,
)
from analysis.errors import InputError, exit_status  # noqa: E402
from analysis.evaluate import (  # noqa: E402
    ANNOTATION_CSV,
    OPENSIM_UP,
    both_leg_trial_tables,
    cropped,
    single_cycles,
    virtual_imus,
)
from analysis.io.markers import read_markers  # noqa: E402
from bench.realdata_eval import evaluate_all, evaluate_record, summary  # noqa: E402


def _angle_deg(u, v) -> float:
    if u is None or v is None:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(np.dot(u, v), -1.0, 1.0))))


def _shank_axes(est, rate: float, up_g) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(the geometry's shank long axis, the mean vertical of the slow samples) of an estimate."""
    r, a, b = est.result, est.thigh, est.shank
    d_a, d_b = (
        quat_wxyz_to_matrix(s.quat_wxyz) if getattr(s, "d_lab_s", None) is None else s.d_lab_s
        for s in (a, b)
    )
    seg = PairedSegments(d_a, d_b, a.gyro_rad_s, b.gyro_rad_s, geometry=est.geometry, up_g=up_g)
    inputs = motion_inputs_from_orientations(seg, r.axis_A, r.axis_B, r.flexion_deg)
    _, slow = stillness(inputs, rate, unwrapped(r.flexion_deg))
    _, lb = segment_long_axes(inputs.axis_a, inputs.axis_b, inputs.u_a, inputs.u_b)
    rb = mean_vertical_axes(inputs, slow)[1] if slow.any() else None
    return lb, rb


def shank_axes(shared: Path, rows) -> pd.DataFrame:
    out = []
    for row in rows:
        md = read_markers(shared / row.folder / f"{row.trial}.trc")
        th, sh, rate = row.thigh.split(), row.shank.split(), float(md.rate_hz)
        tri_t, tri_s = prepared_triads(md, th, sh, PAPER_LOWPASS_HZ)
        imus = virtual_imus(md, (tri_t, tri_s))
        em = flexion_from_triads(tri_t, tri_s, rate)
        ei = flexion_from_imus(imus[0], imus[1])
        lm, rm = _shank_axes(em, rate, OPENSIM_UP)
        li, ri = _shank_axes(ei, rate, (0.0, 0.0, 1.0))
        out.append({
            "trial": row.trial, "leg": row.leg, "thigh": row.thigh, "shank": row.shank,
            "markers_geometry_vs_rest_deg": _angle_deg(lm, rm),
            "imu_geometry_vs_rest_deg": _angle_deg(li, ri),
            "imu_geometry_vs_markers_deg": _angle_deg(li, lm),
        })  # fmt: skip
    return pd.DataFrame(out)


def resampled(up: int, down: int):
    """A markers transform: every trajectory resampled by ``up / down`` (missing samples
    bridged by zeros for the filter, missing again wherever they touched the result)."""

    def transform(md):
        pts = np.asarray(md.points_mm, float)
        bad = ~np.isfinite(pts)
        q = resample_poly(np.where(bad, 0.0, pts), up, down, axis=0, padtype="line")
        q[resample_poly(bad.astype(float), up, down, axis=0) > 0.01] = np.nan
        return replace(md, points_mm=q, rate_hz=float(md.rate_hz) * up / down)

    return transform


def sensor_errors(seed: int):
    """An IMU transform: white noise, a constant bias and a drifting onboard orientation
    (module docstring), drawn from one generator in the order the sensors come."""
    rng = np.random.default_rng(seed)

    def transform(s, k):
        n = s.time_s.size
        gyro = s.gyro_rad_s + np.deg2rad(rng.normal(0.0, 1.0, 3))
        gyro = gyro + np.deg2rad(0.5) * rng.normal(size=(n, 3))
        acc = s.acc_m_s2 + rng.normal(0.0, 0.1, 3) + 0.05 * rng.normal(size=(n, 3))
        t = s.time_s - s.time_s[0]
        drift = np.stack(
            [
                np.deg2rad(2.0) * np.sin(0.3 * t),
                np.deg2rad(2.0) * np.cos(0.2 * t),
                np.deg2rad(5.0) * t / max(float(t[-1]), 1.0),
            ],
            axis=1,
        )
        d = Rotation.from_rotvec(drift).as_matrix() @ quat_wxyz_to_matrix(s.quat_wxyz)
        return replace(s, gyro_rad_s=gyro, acc_m_s2=acc, quat_wxyz=matrix_to_quat_wxyz(d))

    return transform


def cycles_table(shared: Path, rows, windows: pd.DataFrame) -> pd.DataFrame:
    """One record per single cycle, leg-trial and path (module docstring)."""
    out = []
    for row in rows:
        w = windows[(windows.folder == row.folder) & (windows.trial == row.trial)]
        for name, a, b in single_cycles(w):
            for path in ("markers", "imu"):
                rec = evaluate_record(shared, row, path, w, markers_transform=cropped(a, b))
                rec.update(cycle=name, start_s=a, end_s=b)
                out.append(rec)
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "realdata")
    ap.add_argument(
        "--out", type=Path, default=ROOT / "build" / "bench" / "realdata_robustness.csv"
    )
    args = ap.parse_args(argv)

    def body() -> None:
        if not args.shared.is_dir():
            raise InputError(str(args.shared), "real-data folder not found (../shared/realdata)")
        table = both_leg_trial_tables(ROOT)
        rows = list(table.itertuples(index=False))
        windows = pd.read_csv(ROOT / ANNOTATION_CSV)
        ax = shank_axes(args.shared, rows)
        wrong = ax["imu_geometry_vs_markers_deg"] >= 20.0
        print(f"shank axes over {len(ax)} leg-trials:")
        print(
            "  marker functional centre vs the mean vertical at rest: max "
            f"{ax['markers_geometry_vs_rest_deg'].max():.1f} deg"
        )
        print(
            f"  accelerometer joint centre 20 deg or more from the marker one: {int(wrong.sum())}, "
            f"{ax.loc[wrong, 'imu_geometry_vs_rest_deg'].min():.1f}-"
            f"{ax.loc[wrong, 'imu_geometry_vs_rest_deg'].max():.1f} deg from the mean vertical "
            f"at rest (the others: up to {ax.loc[~wrong, 'imu_geometry_vs_rest_deg'].max():.1f})"
        )
        frames = [ax.assign(check="shank axes")]
        checks = {
            "60 Hz": {"markers_transform": resampled(3, 5)},
            "200 Hz": {"markers_transform": resampled(2, 1)},
            "sensor errors, seed 1": {"imu_transform": sensor_errors(1)},
            "sensor errors, seed 2": {"imu_transform": sensor_errors(2)},
        }
        for name, tf in checks.items():
            # a resampling applies to the marker file, so to both paths
            paths = ("markers", "imu") if "markers_transform" in tf else ("imu",)
            df = evaluate_all(args.shared, table, windows, paths=paths, **tf)
            print(f"{name} ({' and '.join(paths)} path, {len(df)} leg-trial paths):")
            print("\n".join(f"  {ln}" for ln in summary(df)))
            low = df[df["label_agreement"] < 0.9]
            for r in low.itertuples():
                print(
                    f"    labels {r.label_agreement:.2f}: {r.trial} {r.leg} ({r.thigh} / {r.shank})"
                )
            frames.append(df.assign(check=name))
        cyc = cycles_table(args.shared, rows, windows)
        for path, df in cyc.groupby("path", sort=False):
            print(f"single cycles ({path} path, {len(df)} cycles x leg-trials):")
            print("\n".join(f"  {ln}" for ln in summary(df)))
            wrong = df[~df["sign_right"].astype(bool)]
            print(
                f"  sign wrong: {len(wrong)}, of which stated confident: "
                f"{int(wrong['sign_confident'].astype(bool).sum())}"
            )
        frames.append(cyc.assign(check="single cycles"))
        args.out.parent.mkdir(parents=True, exist_ok=True)
        pd.concat(frames, ignore_index=True).to_csv(args.out, index=False, float_format="%.4f")
        print(f"wrote {args.out}")

    return exit_status(body)


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
