"""Benchmarks of the methods stage (``make bench`` through bench/run.py; also runnable alone).

* the online axis (:class:`analysis.core.axis.online.OnlineAxis`) on one hour of two-IMU data at
  128 Hz fed in one-minute chunks: samples per second on one core (target >= 10^6, i.e. the
  hour in <= 0.5 s);
* the offline angle pipeline on the same hour, geometry and sign included (orientation
  matrices once, functional knee centre, :func:`analysis.core.flexion.knee_flexion`): target
  <= 0.2 s (0.46 s when the target was set);
* the time per trial of every (estimator, orientation, axis) option of the methods stage on
  a few generated cohort trials (medians).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from analysis.cohort.hinge import hinge_trial  # noqa: E402
from analysis.core.axis.online import OnlineAxis, forgetting_factor  # noqa: E402
from analysis.core.flexion import knee_flexion  # noqa: E402
from analysis.core.kinematics.geometry import geometry_from_poses  # noqa: E402
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix  # noqa: E402
from analysis.core.kinematics.segments import PairedSegments  # noqa: E402

#: the offline figure when the target was set (README benchmarks, this machine)
OFFLINE_BEFORE_S = 0.46


def _hour():
    return hinge_trial(seed=1, duration_s=3600.0, rate_hz=128.0, gyro_noise_rad_s=np.deg2rad(0.5))


def _median(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_online(runs: int, h=None) -> dict:
    """Online axis + angle, 1 h at 128 Hz in one-minute chunks, tau = 30 s."""
    h = _hour() if h is None else h
    chunk = 128 * 60

    def run():
        o = OnlineAxis(forgetting_factor(30.0, 128.0))
        for i in range(0, h.t_s.size, chunk):
            s = slice(i, i + chunk)
            o.update(
                h.q_thigh_wxyz[s], h.q_shank_wxyz[s], h.gyro_thigh_rad_s[s], h.gyro_shank_rad_s[s]
            )

    med = _median(run, runs)
    return {
        "benchmark": "online axis + angle (forgetting, tau 30 s), 1 h at 128 Hz in 1-min chunks",
        "median_s": med,
        "runs": runs,
        "target": ">= 5e6 samples/s (1 h in <= 0.092 s; goal 1e7)",
        "note": f"{h.t_s.size / med / 1e6:.2f} million samples/s",
    }


def bench_offline(runs: int, h=None) -> dict:
    """The offline angle pipeline on the same hour, orientation matrices computed once, every
    sign rule included (``rate_hz`` given: the gait rules run, as in core/estimate.py)."""
    h = _hour() if h is None else h

    def run():
        d_a, d_b = quat_wxyz_to_matrix(h.q_thigh_wxyz), quat_wxyz_to_matrix(h.q_shank_wxyz)
        geom = geometry_from_poses(d_a, h.p_thigh_m, d_b, h.p_shank_m)
        knee_flexion(
            PairedSegments.from_quaternions(
                h.q_thigh_wxyz,
                h.q_shank_wxyz,
                h.gyro_thigh_rad_s,
                h.gyro_shank_rad_s,
                geometry=geom,
                d_g_a=d_a,
                d_g_b=d_b,
                rate_hz=128.0,
            )
        )

    med = _median(run, runs)
    return {
        "benchmark": "offline angle pipeline, 1 h at 128 Hz, geometry + all sign rules (matrices once)",
        "median_s": med,
        "runs": runs,
        "target": "<= 0.2 s",
        "note": f"{OFFLINE_BEFORE_S:g} s when the target was set",
    }


def bench_methods_per_trial(subject: str = "Y1", trials=(6, 7)) -> list[dict]:
    """Time per trial of every option of the methods stage on generated cohort trials."""
    from analysis.cohort.generate import GenerateRun, generate_cohort, load_params
    from analysis.ingest.store import write_ingested
    from analysis.ingest.trial import ingest_trial
    from analysis.io.manifest import read_manifest
    from analysis.layout import PARAMS_DIR, ingest_path
    from analysis.params import load_subject_params
    from analysis.stages import methods
    from analysis.stages.ingest import ingest_options

    cp = load_params(PARAMS_DIR / "cohort.yaml")
    sp = {
        **load_subject_params(PARAMS_DIR / "subjects" / f"{subject}.yaml"),
        "trials": list(trials),
    }
    timing = []
    with tempfile.TemporaryDirectory() as d:
        man_path = Path(d) / "data" / "manifest.csv"
        generate_cohort(
            cp,
            out=Path(d) / "data",
            manifest=man_path,
            subjects=[subject],
            trials=list(trials),
            run=GenerateRun(jobs=1, progress=False, root=ROOT, static=False),
        )
        man = read_manifest(man_path)
        for t in trials:
            write_ingested(
                ingest_path(Path(d) / "build", subject, t),
                ingest_trial(man, subject, t, ingest_options(sp)),
            )
        for t in trials:
            timing += methods.methods_trial(man, Path(d) / "build", sp, t)[1]
    df = pd.DataFrame(timing)
    rows = []
    for (est, orient, axis), g in df.groupby(["estimator", "orientation", "axis"], sort=False):
        rows.append(
            {
                "benchmark": f"methods stage, one trial: {est} {orient} {axis}",
                "median_s": float(g.seconds.median()),
                "runs": len(g),
                "target": "",
                "note": f"{subject} trials {', '.join(map(str, trials))} (generated)",
            }
        )
    return rows


def main() -> int:
    h = _hour()
    rows = [bench_online(5, h), bench_offline(5, h), *bench_methods_per_trial()]
    for r in rows:
        print(
            f"| {r['benchmark']} | {r['median_s']:.3g} | {r['runs']} | {r['target']} | {r['note']} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
