"""Benchmarks of the compendium (``make bench``): medians of repeated runs on this machine.

Figures to watch, not pass/fail tests. Every number is measured here, in one run of this
script, and written to ``<out>/benchmarks.csv`` and ``<out>/benchmarks.md``:

* the angle pipeline on one hour of two-IMU data at 128 Hz (functional knee centre + PCA
  method, :func:`analysis.core.flexion.knee_flexion`), single thread;
* the same hour through the offline pipeline with the orientation matrices computed once, and
  through the online axis (:mod:`bench.methods_eval`: samples per second);
* the knee axis by PCA against the Seel et al. (2014) estimator on the same trials (ratio);
* the time per trial of every option of the methods stage (:mod:`bench.methods_eval`);
* cohort generation (``python -m analysis.cohort``, the whole cohort);
* OpenSim scaling + IK of one subject's 10 trials, and the whole cohort's IK extrapolated to
  the Makefile's two parallel jobs (stated as an extrapolation);
* the factorial study (:mod:`bench.factorial_eval`): the cost of one cell per design and its
  projected wall time on N workers, and the scaling from 1 to 2 local Dask workers;
* the command end to end against the recording's length (:mod:`bench.cost_vs_length`: 1 h,
  4 h and 24 h two-sensor Opal files, wall time, peak resident memory, x calib, the log-log
  slope), its own table and plot (``cost_vs_length.md``, ``.png``; ``--no-lengths`` skips it);
* with ``--full``: a cold ``make all`` into a temporary folder, wall time and the peak
  resident memory of the largest process.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# one thread for the numerical libraries: the machine has 2 cores and make runs 2 jobs
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.core.axis.pca import estimate_axis, relative_angular_velocity  # noqa: E402
from analysis.core.flexion import knee_flexion  # noqa: E402
from analysis.core.kinematics.geometry import geometry_from_poses  # noqa: E402
from analysis.core.kinematics.segments import PairedSegments  # noqa: E402
from analysis.files import write_result  # noqa: E402
from analysis.layout import scaled_model_path  # noqa: E402
from analysis.stages.ingest import ingest_subject  # noqa: E402


def _median_time(fn, runs: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def bench_throughput(runs: int) -> dict:
    """One hour of two-IMU data at 128 Hz through the marker/IMU angle pipeline."""
    from analysis.cohort.hinge import hinge_trial
    from analysis.core.kinematics.rotations import quat_wxyz_to_matrix

    h = hinge_trial(seed=1, duration_s=3600.0, rate_hz=128.0, gyro_noise_rad_s=np.deg2rad(0.5))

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
            )
        )

    med, times = _median_time(run, runs)
    return {
        "benchmark": "angle pipeline, 1 h of 2 IMUs at 128 Hz (460,800 samples)",
        "median_s": med,
        "runs": len(times),
        "target": "<= 1 s on one core",
        "note": "",
    }


def bench_pca_vs_seel(runs: int) -> list[dict]:
    """Axis estimation time, PCA vs Seel, on the same 10 synthetic trials (15 s, 100 Hz)."""
    from analysis.cohort.hinge import hinge_trial
    from analysis.core.axis.seel import seel_axis
    from analysis.core.kinematics.rotations import quat_wxyz_to_matrix

    trials = [
        hinge_trial(seed=s, duration_s=15.0, rate_hz=100.0, gyro_noise_rad_s=np.deg2rad(1.0))
        for s in range(10)
    ]
    mats = [
        (quat_wxyz_to_matrix(h.q_thigh_wxyz), quat_wxyz_to_matrix(h.q_shank_wxyz)) for h in trials
    ]

    def pca():
        for h, (a, b) in zip(trials, mats, strict=True):
            estimate_axis(
                relative_angular_velocity(a, b, h.gyro_thigh_rad_s, h.gyro_shank_rad_s, "B")
            )

    def seel():
        for h in trials:
            seel_axis(
                h.gyro_thigh_rad_s,
                h.gyro_shank_rad_s,
                quat_thigh_wxyz=h.q_thigh_wxyz,
                quat_shank_wxyz=h.q_shank_wxyz,
            )

    t_pca, _ = _median_time(pca, runs)
    t_seel, _ = _median_time(seel, runs)
    return [
        {
            "benchmark": "knee axis by PCA, 10 trials x 1500 samples",
            "median_s": t_pca,
            "runs": runs,
            "target": "",
            "note": "",
        },
        {
            "benchmark": "knee axis by Seel (multi-start Gauss-Newton), same trials",
            "median_s": t_seel,
            "runs": runs,
            "target": "",
            "note": f"Seel / PCA time ratio = {t_seel / t_pca:.0f}",
        },
    ]


def bench_generation(runs: int) -> dict:
    def run():
        with tempfile.TemporaryDirectory() as d:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "analysis.cohort",
                    "--out",
                    f"{d}/data",
                    "--manifest",
                    f"{d}/manifest.csv",
                    "--no-progress",
                ],
                cwd=ROOT,
                check=True,
                capture_output=True,
            )

    med, times = _median_time(run, runs)
    return {
        "benchmark": "cohort generation (15 subjects x 16 trials, all files + manifest)",
        "median_s": med,
        "runs": runs,
        "target": "<= 60 s",
        "note": "",
    }


def bench_ik(runs: int) -> dict:
    """Scale + IK of subject Y1's 10 analysed trials, one process, as the Makefile runs it.

    The IK window is each trial's ingest bounds +- 0.5 s (the truth is compared only there), so
    the ingest runs first (not timed). The whole cohort's IK is extrapolated to two jobs.
    """
    from analysis.params import load_subject_params

    with tempfile.TemporaryDirectory() as d:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "analysis.cohort",
                "--out",
                f"{d}/build/data",
                "--manifest",
                f"{d}/data/manifest.csv",
                "--subjects",
                "Y1",
                "--no-progress",
            ],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        params = load_subject_params(ROOT / "params" / "subjects" / "Y1.yaml")
        inventory, _, _ = ingest_subject(f"{d}/data/manifest.csv", f"{d}/build", params)
        inv = Path(d) / "inventory.csv"
        write_result(inventory, inv)

        def run():
            build = Path(d) / "osim-build"
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "analysis.opensim.stage_scale",
                    "--manifest",
                    f"{d}/data/manifest.csv",
                    "--subject",
                    "Y1",
                    "--build-dir",
                    str(build),
                ],
                cwd=ROOT,
                check=True,
                capture_output=True,
            )
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "analysis.opensim.stage_ik",
                    "--manifest",
                    f"{d}/data/manifest.csv",
                    "--subject",
                    "Y1",
                    "--trials",
                    "6,7,8,9,10,11,12,13,14,15",
                    "--model",
                    str(scaled_model_path(build, "Y1")),
                    "--build-dir",
                    str(build),
                    "--inventory",
                    str(inv),
                ],
                cwd=ROOT,
                check=True,
                capture_output=True,
            )

        med, _ = _median_time(run, runs)
    return {
        "benchmark": "OpenSim scale + IK, one subject (10 trials, inside the trial bounds), one process",
        "median_s": med,
        "runs": runs,
        "target": "",
        "note": f"whole cohort on 2 parallel jobs, extrapolated: {15 * med / 2:.0f} s (target <= 300 s)",
    }


def bench_full() -> dict:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [
                "make",
                "all",
                f"BUILD={d}/build",
                f"FIGURES={d}/figures",
                f"TABLES={d}/tables",
                f"MANIFEST={d}/data/manifest.csv",
                "GENERATE=1",
            ],
            cwd=ROOT,
            check=True,
            capture_output=True,
            env={**os.environ, "MAKEFLAGS": ""},
        )
        wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {
        "benchmark": "cold make all (fresh build folder, .venv present)",
        "median_s": wall,
        "runs": 1,
        "target": "<= 900 s; peak memory < 2 GB",
        "note": f"peak RSS of the largest process {peak_mb:.0f} MB",
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--runs", type=int, default=5, help="repeats of the fast benchmarks")
    ap.add_argument("--slow-runs", type=int, default=2, help="repeats of generation and IK")
    ap.add_argument("--full", action="store_true", help="also time a cold make all (about 15 min)")
    ap.add_argument(
        "--no-lengths", action="store_true", help="skip the 1 h / 4 h / 24 h command table"
    )
    args = ap.parse_args(argv)
    from bench.factorial_eval import bench_factorial_cells, bench_factorial_scaling
    from bench.methods_eval import bench_methods_per_trial, bench_offline, bench_online

    rows = [
        bench_throughput(args.runs),
        bench_offline(args.runs),
        bench_online(args.runs),
        *bench_pca_vs_seel(args.runs),
        *bench_methods_per_trial(),
        bench_generation(args.slow_runs),
        bench_ik(args.slow_runs),
        *bench_factorial_cells(),
        bench_factorial_scaling(),
    ]
    if args.full:
        rows.append(bench_full())
    df = pd.DataFrame(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "benchmarks.csv", index=False, float_format="%.4g")
    lines = ["| benchmark | median (s) | runs | target | note |", "| --- | --- | --- | --- | --- |"]
    lines += [
        f"| {r.benchmark} | {r.median_s:.3g} | {r.runs} | {r.target} | {r.note} |"
        for r in df.itertuples()
    ]
    (out / "benchmarks.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if not args.no_lengths:
        from bench.cost_vs_length import main as lengths

        print("\nangle --imu end to end against the recording's length:")
        lengths(["--runs", str(args.slow_runs), "--out", str(out)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
