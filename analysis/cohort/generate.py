"""Orchestration of the synthetic TUG cohort: world → instruments → files → manifest.

Paper sections 3.1–3.3: 15 subjects, each with a static trial and 15 TUG trials (1–5
practice, 6–15 analysed), recorded by a 100 Hz Vicon (C3D) and two 128 Hz Opal IMUs (HDF5,
raw signals plus the onboard orientation), four analysed trials with missing/incomplete IMU
data and three with diverging onboard orientation.

The physical world (subjects, TUG motion at 1000 Hz, markers, housing poses with soft
tissue) comes from :mod:`analysis.cohort.world`; this module adds the instruments
(:mod:`.vicon`, :mod:`.imu`, :mod:`.magfield`, :mod:`.fusion`, :mod:`.faults`), the clocks, and
writes the files of docs/architecture.md "Data layout" plus ``generator_log.csv`` (generator
truth, never read by the pipeline) and the manifest.

Randomness: one root ``seed`` (params/cohort.yaml; it replaces the world file's own seed).
The world draws from :func:`analysis.cohort.world.world_rng` streams (subject, placement,
motion: ``SeedSequence(seed, spawn_key=(subject index, trial + 1, stream))``), the
instruments from the "instruments" stream of the same trial (:func:`instrument_seed`; its
four children are documented in :mod:`analysis.cohort.recording`), the fault draw from
``SeedSequence(seed, spawn_key=(10000,))``, the fixed calibration errors of Opal j from
``(20000, j)`` and its per-session turn-on biases from ``(20001, subject index, j)``; so a
subset run produces the same files for its trials as the full run, and the result does not
depend on ``jobs``. The simulation of one trial in memory is
:func:`analysis.cohort.recording.simulate_recording`; this module writes it.
Clocks: the IMU clock runs ``drift_ppm`` fast; its first sample is ``lead_s`` before the
Vicon start (lab clock 0); Opal ``Time`` is µs since the Unix epoch from a fixed fictional
session start per subject (no wall clock).
"""

from __future__ import annotations

import csv
import io
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from analysis import __version__
from analysis.cohort import faults as faults_mod
from analysis.cohort import world
from analysis.cohort.recording import PELVIS, PLACEMENTS, instrument_seed, simulate_recording
from analysis.errors import InputError
from analysis.io.c3d import write_c3d
from analysis.io.manifest import build_manifest, manifest_root, write_manifest
from analysis.io.mot import write_mot
from analysis.io.opal import write_opal
from analysis.layout import (
    BUILD_DIR,
    MANIFEST_PATH,
    ROOT,
    cohort_dir,
    cohort_file,
    generator_log_path,
    params_path,
    subjects_path,
)
from analysis.params import check as check_params
from analysis.progress import progress_bar

ANALYSED_TRIALS = list(range(6, 16))
#: the command line's defaults: the repository's parameters file and the cohort's build folder
DEFAULT_PARAMS = params_path("cohort")
DEFAULT_OUT = cohort_dir(BUILD_DIR)
__all__ = [
    "PELVIS",
    "PLACEMENTS",
    "instrument_seed",
    "GenerateRun",
    "generate_cohort",
    "generate_trial",
]

# --- parameters -----------------------------------------------------------------------


def load_params(path: str | Path = DEFAULT_PARAMS) -> dict:
    """Read and validate params/cohort.yaml (instrument knobs, seed, world parameters file).

    Unknown keys, missing keys and wrong types raise a one-line :class:`InputError` naming
    ``file:section.key`` (:func:`analysis.params.check`, ``params/schema/cohort.schema.json``;
    every key is described in docs/parameters.md). Section 3.2–3.3 quantities (rates, ranges)
    are documented in the file.
    """
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise InputError(p, "file not found") from None
    except yaml.YAMLError as e:
        raise InputError(p, f"not valid YAML: {e}") from None
    # one validation mechanism for every parameters file: params/schema/cohort.schema.json
    return check_params(raw, "cohort", p)


# --- seeds and cohort layout -------------------------------------------------------------


def subject_ids(n: int) -> list[str]:
    """Subject identifiers "Y1".."Yn" (docs/architecture.md conventions)."""
    return [f"Y{i}" for i in range(1, n + 1)]


def fault_table(params: dict) -> dict:
    """The injected faults of the whole cohort (generator truth), drawn from the seed."""
    ss = np.random.SeedSequence(int(params["seed"]), spawn_key=(10000,))
    return faults_mod.draw_faults(
        ss,
        subject_ids(params["subjects"]),
        [t for t in ANALYSED_TRIALS if t <= params["trials"]],
        params["faults"],
    )


@dataclass
class Context:
    """Everything a worker needs to generate one trial (picklable)."""

    params: dict
    world_params: dict
    out: Path
    faults: dict


def _world():

    return world


def _subject_spec(ctx: Context, subject: str):
    world = _world()
    return world.draw_subject(subject, world.world_rng(ctx.world_params, subject), ctx.world_params)


def _label(side: str, placement: str) -> str:
    return f"{'Right' if side == 'R' else 'Left'} {placement.capitalize()}"


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")


# --- one trial --------------------------------------------------------------------------


def generate_trial(ctx: Context, subject: str, trial: int) -> dict:
    """Simulate (:func:`analysis.cohort.recording.simulate_recording`) and write one trial
    (0 = static); returns its log row and files.

    Files (docs/architecture.md): ``<subject>/<stem>.c3d`` always; for TUG trials also
    ``<stem>_opal.h5`` (unless the fault ``file_absent``) and ``<stem>_truth.mot``; for the
    static trial ``<stem>_opal.h5`` (kind ``static_imu_h5``, i.e. ``Y1_static_opal.h5``) when
    ``imu.static_recording`` is true. Returns {"log": dict, "files": [(path, kind, rate_hz)]}.
    """
    fault = ctx.faults.get((subject, trial))
    rec = simulate_recording(ctx.params, ctx.world_params, subject, trial, fault=fault)
    vp = ctx.params["vicon"]
    (ctx.out / subject).mkdir(parents=True, exist_ok=True)
    files: list[tuple[Path, str, float | None]] = []
    static = rec.kind == "static"
    c3d_path = cohort_file(ctx.out, subject, trial, ".c3d")
    write_c3d(
        c3d_path,
        rec.labels,
        rec.points_mm,
        vp["rate_hz"],
        {"Trigger": rec.analog_v},
        vp["analog_rate_hz"],
    )
    files.append((c3d_path, "static_c3d" if static else "markers_c3d", vp["rate_hz"]))
    h5 = cohort_file(ctx.out, subject, trial, "_opal.h5")
    if rec.sensors:
        t_imu = rec.truth["thigh"]["t_lab_s"]
        kept = faults_mod.apply_file_fault(fault, rec.sensors, t_imu, float(rec.t_frames_s[-1]))
        if kept is not None:
            labels = {_label(rec.spec.side, plc): d for plc, d in kept.items()}
            write_opal(h5, labels, annotations=rec.annotations)
            files.append(
                (h5, "static_imu_h5" if static else "imu_h5", ctx.params["imu"]["rate_hz"])
            )
        elif h5.exists():  # a stale file of an earlier run must not survive a file_absent fault
            h5.unlink()
    if static:
        return {"log": rec.log, "files": files}
    # generator truth at the C3D frames
    t_s = np.asarray(rec.motion.t_s, dtype=float)
    truth = np.asarray(rec.motion.knee_truth_deg, dtype=float)
    t_fr = rec.t_frames_s
    tr = np.column_stack([np.interp(t_fr, t_s, truth[:, c]) for c in range(3)])
    mot = cohort_file(ctx.out, subject, trial, "_truth.mot")
    _write_truth_mot(mot, t_fr, tr)
    files.append((mot, "truth_mot", vp["rate_hz"]))
    return {"log": rec.log, "files": files}


TRUTH_COLUMNS = ["knee_flexion", "knee_adduction", "knee_rotation"]
TRUTH_COMMENT = (
    "generator truth: the generator's exact bone-embedded knee kinematics "
    "(degrees), not a measurement"
)


def _write_truth_mot(path: Path, t_s: np.ndarray, truth_deg: np.ndarray) -> None:
    """Write the truth table through :func:`analysis.io.mot.write_mot` (atomic, deterministic;
    docs/architecture.md "Generator truth")."""
    import pandas as pd

    table = pd.DataFrame({"time": t_s, **{c: truth_deg[:, i] for i, c in enumerate(TRUTH_COLUMNS)}})
    write_mot(path, table, name="generator_truth", in_degrees=True, comments=[TRUTH_COMMENT])


def _run_task(args) -> dict:
    ctx, subject, trial = args
    return generate_trial(ctx, subject, trial)


# --- the cohort --------------------------------------------------------------------------

SUBJECT_COLUMNS = [
    "subject",
    "sex",
    "age_yr",
    "height_m",
    "mass_kg",
    "thigh_length_m",
    "shank_length_m",
    "thigh_width_m",
    "side",
    "sync",
    "imu_thigh_label",
    "imu_shank_label",
]
LOG_COLUMNS = [
    "subject",
    "trial",
    "kind",
    "sync",
    "vicon_frames",
    "vicon_duration_s",
    "marker_gaps",
    "trigger_s",
    "trigger_time_us",
    "imu_first_time_us",
    "imu_time_at_vicon_start_us",
    "lead_s",
    "tail_s",
    "drift_ppm",
    "imu_samples",
    "fault_category",
    "fault_kind",
    "fault_detail",
    "onboard_err_thigh_p95_deg",
    "onboard_err_shank_p95_deg",
]
LOG_HEADER = (
    "# generator_log.csv: generator truth, not read by the pipeline "
    "(true clock offsets and injected faults, for tests only)\n"
)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp(path)
    with open(tmp, "w", newline="") as f:
        f.write(text)
    os.replace(tmp, path)


def _csv_text(columns: list[str], rows: list[dict], header: str = "") -> str:
    buf = io.StringIO()
    buf.write(header)
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({c: _fmt(r.get(c, "")) for c in columns})
    return buf.getvalue()


@dataclass(frozen=True)
class GenerateRun:
    """How :func:`generate_cohort` runs: ``jobs`` worker processes (None: the parameters'
    ``jobs``), ``progress`` lines, ``root`` against which a relative world parameters file
    resolves (default: the repository root), ``static=False`` skips the static trials (quick
    tests only). None of them changes a file written."""

    jobs: int | None = None
    progress: bool = True
    root: str | Path = ROOT
    static: bool = True


def generate_cohort(
    params: dict,
    out: str | Path = DEFAULT_OUT,
    manifest: str | Path | None = MANIFEST_PATH,
    subjects: list[str] | None = None,
    trials: list[int] | None = None,
    run: GenerateRun = GenerateRun(),
) -> dict:
    """Generate the cohort (paper 3.1–3.3) into ``out``; returns a summary dict.

    ``subjects`` / ``trials`` restrict the run (the static trial is included whenever a
    subject is); files of the trials generated are identical to the full run's.
    ``manifest`` (None: none) lists every file written, paths relative to the manifest
    folder's parent (absolute if outside it). ``run`` (:class:`GenerateRun`): workers,
    progress lines, the root of a relative world parameters file, whether the static trials
    are written.
    """
    jobs, progress, root, static = run.jobs, run.progress, run.root, run.static

    all_subjects = subject_ids(params["subjects"])
    subjects = list(subjects or all_subjects)
    for s in subjects:
        if s not in all_subjects:
            raise InputError(
                "--subjects", f"unknown subject {s!r} (expected Y1..Y{len(all_subjects)})"
            )
    all_trials = list(range(1, params["trials"] + 1))
    trials = list(all_trials if trials is None else trials)
    for t in trials:
        if t not in all_trials:
            raise InputError("--trials", f"trial {t} outside 1..{params['trials']}")
    world_path = Path(params["world_params"])
    if not world_path.is_absolute():
        world_path = Path(root) / world_path
    world_params = _world().load_world_params(str(world_path))
    world_params["seed"] = int(params["seed"])  # one root seed for world and instruments
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(params=params, world_params=world_params, out=out, faults=fault_table(params))
    tasks = [(ctx, s, t) for s in subjects for t in ([0] if static else []) + trials]
    jobs = int(jobs or params["jobs"])
    results = _map(tasks, jobs, progress)

    # subjects.csv
    rows = []
    for s in subjects:
        spec = _subject_spec(ctx, s)
        rows.append(
            {
                **{c: getattr(spec, c) for c in SUBJECT_COLUMNS[:9]},
                "sync": "trigger" if s in params["vicon"]["trigger_subjects"] else "xcorr",
                "imu_thigh_label": _label(spec.side, "thigh"),
                "imu_shank_label": _label(spec.side, "shank"),
            }
        )
    subj_path = subjects_path(out)
    _write_text(subj_path, _csv_text(SUBJECT_COLUMNS, rows))
    log_path = generator_log_path(out)
    _write_text(log_path, _csv_text(LOG_COLUMNS, [r["log"] for r in results], LOG_HEADER))

    entries = [(subj_path, "subjects", "", "", None)]
    for r in results:
        for path, kind, rate in r["files"]:
            trial = "" if kind in ("static_c3d", "static_imu_h5") else r["log"]["trial"]
            entries.append((path, kind, r["log"]["subject"], trial, rate))
    provenance = f"generator analysis.cohort {__version__} seed={params['seed']}"
    if manifest is not None:
        _write_manifest(Path(manifest), entries, provenance)
    return {
        "n_trials": len(results),
        "n_files": len(entries),
        "out": str(out),
        "faults": ctx.faults,
        "provenance": provenance,
    }


def _map(tasks: list, jobs: int, progress: bool) -> list[dict]:
    bar = progress_bar(len(tasks), "cohort", "trial", enabled=progress)
    results: list[dict] = []
    try:
        if jobs <= 1:
            for t in tasks:
                results.append(_run_task(t))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=jobs) as ex:
                for r in ex.map(_run_task, tasks, chunksize=1):
                    results.append(r)
                    bar.update()
    finally:
        bar.close()
    return results


def _write_manifest(manifest: Path, entries: list, provenance: str) -> None:
    """Write the data manifest through :mod:`analysis.io.manifest` (docs/architecture.md):
    paths relative to the manifest folder's parent (absolute when outside it)."""

    rows = [
        {
            "path": str(Path(path).resolve()),
            "kind": kind,
            "subject": subject,
            "trial": trial,
            "rate_hz": rate,
            "provenance": provenance,
        }
        for path, kind, subject, trial, rate in entries
    ]
    write_manifest(build_manifest(rows, manifest_root(manifest)), manifest)
