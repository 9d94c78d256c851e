"""The decimated motion classifier against the full-rate one (issue 26).

    .venv/bin/python bench/motion_decimation.py [--out build/bench/motion_decimation]

:func:`analysis.core.motion.decimate.classify_motion_decimated` and
:func:`analysis.core.motion.classify.classify_motion` (the same rules at the input's rate, what
the method runs) on every recording at hand, each through the whole method (sign, datum) once with each:

* the synthetic motions of ``tests/synthetic.py`` (both placements), marker and IMU paths;
* cohort trials simulated in memory (Y1 and Y2, trials 6-10), IMU path;
* the real recordings of ``../shared/realdata`` when present: the AddBiomechanics marker
  trials (both legs) through the marker path, the OpenSim Xsens pair and qmt's two knees
  through the IMU path.

Per recording: the fraction of samples with the same label, whether the flexion sign and its
deciding rule are the same, and the largest difference of the two outputs (deg: the datums'
difference when the signs agree). Written as ``<out>.csv`` / ``<out>.md``; the last line
gives the worst of each, against the issue's bar (>= 99 % of samples, identical signs,
datums within 0.2 deg).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import analysis.core.flexion as flexion_mod  # noqa: E402
from analysis.core.motion.decimate import classify_motion_decimated  # noqa: E402
from analysis.core.options import MethodOptions  # noqa: E402

REALDATA = ROOT.parent / "shared" / "realdata"
#: the README's triads of the AddBiomechanics trials (thigh, shank) per leg
EXPERT1 = {
    "right": ("r_thigh1,r_thigh2,r_thigh3", "r_sh2,r_sh3,r_sh4"),
    "left": ("L_thigh1,L_thigh2,L_thigh3", "L_sh2,L_sh3,L_shank_antsup"),
}
EXPERT2 = {
    "right": ("RTHLP,RTHLD,RTHAP", "RTIAP,RTIAD,RTILAT"),
    "left": ("LTHLP,LTHLD,LTHAP", "LTIAP,LTIAD,LTILAT"),
}
#: the issue's bar
MIN_AGREEMENT, MAX_DATUM_DEG = 0.99, 0.2


@contextlib.contextmanager
def decimated():
    """The method (:func:`analysis.core.flexion.knee_flexion`, which runs the full-rate
    classifier) with the decimated classifier in its place."""
    saved = flexion_mod.classify_motion
    flexion_mod.classify_motion = classify_motion_decimated
    try:
        yield
    finally:
        flexion_mod.classify_motion = saved


def compare(name: str, path: str, run) -> dict:
    """``run()`` -> FlexionResult, once at the full rate and once decimated."""
    full = run()
    with decimated():
        dec = run()
    x, y = np.asarray(dec.flexion_deg, float), np.asarray(full.flexion_deg, float)
    ok = np.isfinite(x) & np.isfinite(y)
    agree = float(np.mean(dec.motion.codes == full.motion.codes)) if dec.motion else float("nan")
    return {
        "recording": name,
        "path": path,
        "samples": int(x.size),
        "label_agreement": agree,
        "same_sign": bool(dec.sign_factor == full.sign_factor),
        "same_rule": bool(dec.sign_rule == full.sign_rule),
        "sign_rule_full": full.sign_rule,
        "sign_rule_decimated": dec.sign_rule,
        "max_output_diff_deg": float(np.max(np.abs(x[ok] - y[ok]))) if ok.any() else float("nan"),
    }


def synthetic_rows() -> list[dict]:
    from analysis.core.estimate import flexion_from_imus, flexion_from_triads
    from tests.synthetic import MOTIONS, make_motion

    rows = []
    for kind in MOTIONS:
        for placement in ("lateral", "anterior-both"):
            h = make_motion(kind, placement, seed=3)
            t = h["triads"]
            rows.append(compare(f"synthetic {kind} {placement}", "markers", lambda t=t, h=h: (
                flexion_from_triads(t["thigh"], t["shank"], h["rate_hz"], MethodOptions()).result
            )))  # fmt: skip
            i = h["imu"]
            rows.append(compare(f"synthetic {kind} {placement}", "imu", lambda i=i: (
                flexion_from_imus(i["thigh"], i["shank"], MethodOptions()).result
            )))  # fmt: skip
    return rows


def cohort_rows(subjects=("Y1", "Y2"), trials=(6, 7, 8, 9, 10)) -> list[dict]:
    from analysis.cohort.generate import load_params
    from analysis.cohort.recording import simulate_recording
    from analysis.cohort.world import load_world_params
    from analysis.core.estimate import flexion_from_imus
    from analysis.core.sensors.imu import ImuSeries
    from analysis.layout import PARAMS_DIR

    params = load_params(PARAMS_DIR / "cohort.yaml")
    wp = {**load_world_params(ROOT / params["world_params"]), "seed": int(params["seed"])}
    rows = []
    for s in subjects:
        for tr in trials:
            rec = simulate_recording(params, wp, s, tr)
            se = {
                p: ImuSeries(
                    np.asarray(d["time_us"], float) * 1e-6,
                    d["quat_wxyz"],
                    d["gyro_rad_s"],
                    d["acc_m_s2"],
                    d["mag_ut"],
                )  # fmt: skip
                for p, d in rec.sensors.items()
            }
            rows.append(compare(f"cohort {s} TUG{tr:02d}", "imu", lambda se=se: (
                flexion_from_imus(se["thigh"], se["shank"], MethodOptions()).result
            )))  # fmt: skip
    return rows


def real_rows(realdata: Path = REALDATA) -> list[dict]:
    from analysis.angle import angle_from_markers
    from analysis.core.estimate import flexion_from_imus

    rows = []
    for folder, triads in (
        ("addbiomechanics-expert1", EXPERT1),
        ("addbiomechanics-expert2", EXPERT2),
    ):
        for trc in sorted((realdata / folder).glob("*.trc")):
            if trc.stem.startswith("static"):
                continue
            for leg, (th, sh) in triads.items():
                rows.append(compare(f"{folder} {trc.stem} {leg}", "markers", lambda trc=trc, th=th, sh=sh: (
                    angle_from_markers(trc, th.split(","), sh.split(","))[1]
                )))  # fmt: skip
    sys.path.insert(0, str(ROOT / "bench"))
    from imu_eval import knees

    for name, (a, b) in knees(realdata).items():
        if name.startswith(("OpenSense", "APDM")):  # no gyroscope / a pendulum: no motion classes
            continue
        rows.append(compare(name, "imu", lambda a=a, b=b: flexion_from_imus(a, b).result))
    return rows


def summary(df: pd.DataFrame) -> str:
    worst = df.label_agreement.min()
    diff = df.loc[df.same_sign, "max_output_diff_deg"].max()
    return (
        f"{len(df)} recordings: label agreement min {100 * worst:.2f} % (median "
        f"{100 * df.label_agreement.median():.2f} %; bar >= {100 * MIN_AGREEMENT:g} %), "
        f"{int((~df.same_sign).sum())} sign verdicts differ, {int((~df.same_rule).sum())} deciding "
        f"rules differ, largest output difference {diff:.3f} deg (bar {MAX_DATUM_DEG} deg)"
    )


def main(argv=None) -> int:
    from analysis.report.tables import write_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "bench" / "motion_decimation")
    args = ap.parse_args(argv)
    rows = synthetic_rows() + cohort_rows()
    if REALDATA.is_dir():
        rows += real_rows()
    df = pd.DataFrame(rows)
    write_table(df, args.out, float_format="%.4f")
    line = summary(df)
    md = args.out.with_suffix(".md")
    md.write_text(md.read_text() + "\n" + line + "\n")
    print(df.to_string())
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
