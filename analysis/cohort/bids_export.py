"""The synthetic cohort as a BIDS-Motion dataset (``make data-bids``; docs/bids.md).

``python -m analysis.cohort.bids_export --manifest data-manifest.csv --out build/bids/cohort``
reads the generated cohort through its data manifest (the C3D and Opal files, paper sections
3.2-3.3) and writes, per subject and recording:

* ``sub-<S>/motion/sub-<S>_task-TUG_tracksys-optical_run-<tt>_motion.tsv`` (+ channels, json):
  every Vicon marker as three ``POS`` channels in mm (``tracked_point`` = the marker label),
  100 Hz, every value exactly (the C3D's float32 as the shortest float64 repr);
* ``..._tracksys-imu_run-<tt>_motion.tsv``: a ``LATENCY`` channel (the Opal ``Time``, s since
  the first sample) and per sensor (``tracked_point`` ``RightThigh``, ``RightShank``) ``ACCEL``
  (m/s^2), ``GYRO`` (rad/s), ``MAGN`` (uT) and ``ORNT`` ``quat_w..quat_z`` (the onboard
  orientation, sensor -> Earth), every float64 value exactly (shortest round-trip repr);
* ``..._tracksys-optical_run-<tt>_events.tsv``: the TUG phases of the trial (``rise``,
  ``walk``, ``turn``, ``sit`` with their onsets and durations on the optical clock, the
  generator's own motion plan, :func:`analysis.cohort.tug.plan_trial`);
* the practice trials 1-5 as ``task-TUGpractice``, the analysed trials 6-15 as ``task-TUG``
  (the run is the trial number), the static trial as ``task-static`` (no run);
* ``sub-<S>_scans.tsv`` with each file's ``acq_time`` (the first sample, µs): the IMU's from the
  Opal ``Time``; the optical system's from the trigger for trigger subjects (the Opal
  ``Trigger`` annotation minus the C3D trigger edge), else the generator's true clock offset
  (``generator_log.csv``, ``imu_time_at_vicon_start_us``), which a lab's synchronised clocks
  would give and the pipeline's cross-correlation estimates;
* ``participants.tsv`` (+ json) from ``subjects.csv``, with ``sync`` ``acq_time`` for the
  trigger subjects (the dataset holds their trigger only as the ``acq_time`` it gave);
  ``dataset_description.json``, README.

A trial whose Opal file the generator left out (the ``file_absent`` fault) has no IMU
recording, as in the manifest.
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pandas as pd

from analysis import __version__
from analysis.core.sensors.sync import trigger_edge_time
from analysis.errors import exit_status
from analysis.files import atomic_write_text
from analysis.io.bids import motion_stem, write_dataset_description, write_motion
from analysis.io.c3d import read_c3d
from analysis.io.manifest import read_manifest, resolve_path, subjects_table
from analysis.io.opal import read_annotations, read_opal
from analysis.layout import generator_log_path

__all__ = ["export_cohort", "main"]

_EPOCH = datetime(1970, 1, 1)
TUG_TASK = "TUG"
PRACTICE_TASK = "TUGpractice"
STATIC_TASK = "static"
#: trials 1-5 are practice, 6-15 analysed (paper section 3.1; analysis/cohort/generate.py)
LAST_PRACTICE_TRIAL = 5


def _task(trial: int | None) -> str:
    """The BIDS task of a cohort recording: ``static``, ``TUGpractice`` (trials 1-5) or
    ``TUG`` (the analysed trials 6-15), so that a study read from the dataset analyses the
    runs of task ``TUG`` as the cohort's parameters analyse trials 6-15."""
    if trial is None:
        return STATIC_TASK
    return PRACTICE_TASK if trial <= LAST_PRACTICE_TRIAL else TUG_TASK


def _acq_time(epoch_us: int) -> str:
    """A BIDS date-time (``YYYY-MM-DDThh:mm:ss.ffffff``) of µs since the Unix epoch."""
    return (_EPOCH + timedelta(microseconds=int(epoch_us))).strftime("%Y-%m-%dT%H:%M:%S.%f")


def _marker_channels(labels: list[str]) -> pd.DataFrame:
    rows = [(f"{lab}_{c}", c, "POS", lab, "mm") for lab in labels for c in ("x", "y", "z")]
    return pd.DataFrame(rows, columns=["name", "component", "type", "tracked_point", "units"])


def _imu_channels(sensors: dict) -> pd.DataFrame:
    rows = [("latency", "n/a", "LATENCY", "n/a", "s", "n/a")]
    for label in sensors:
        point = label.replace(" ", "")
        for kind, unit, comps in (
            ("ACCEL", "m/s^2", "xyz"),
            ("GYRO", "rad/s", "xyz"),
            ("MAGN", "uT", "xyz"),
        ):
            rows += [
                (f"{point}_{kind.lower()}_{c}", c, kind, point, unit, label.lower()) for c in comps
            ]
        rows += [
            (f"{point}_{q}", q, "ORNT", point, "n/a", label.lower())
            for q in ("quat_w", "quat_x", "quat_y", "quat_z")
        ]
    cols = ["name", "component", "type", "tracked_point", "units", "placement"]
    return pd.DataFrame(rows, columns=cols)


def _phases(world_params: dict, subject: str, trial: int) -> pd.DataFrame:
    """The TUG phases of one trial from the generator's motion plan (lab clock = optical)."""
    from analysis.cohort import world
    from analysis.cohort.tug import plan_trial

    spec = world.draw_subject(subject, world.world_rng(world_params, subject), world_params)
    rng = world.world_rng(world_params, subject, trial, "motion")
    plan = plan_trial(spec, trial, rng, world_params, spec.hip_centre_local_m, "tug")
    rows = []
    for name in ("rise", "walk", "sit"):
        t0, t1 = plan.windows[name]
        rows.append((float(t0), float(t1) - float(t0), name))
    for t in plan.events["turn_s"]:
        rows.append((float(t), 0.0, "turn"))
    df = pd.DataFrame(rows, columns=["onset", "duration", "trial_type"]).sort_values("onset")
    return df.round(6)


_TASK_DESCRIPTION = {
    TUG_TASK: "Timed Up and Go",
    PRACTICE_TASK: "Timed Up and Go, practice trial (not analysed)",
    STATIC_TASK: "quiet standing",
}


def _sidecar(task: str, rate_hz: float, name: str, counts: dict, extra: dict) -> dict:
    return {
        "TaskName": task,
        "SamplingFrequency": float(rate_hz),
        "TrackingSystemName": name,
        "TaskDescription": _TASK_DESCRIPTION[task],
        "MotionChannelCount": int(sum(counts.values())),
        **{f"{k}ChannelCount": int(v) for k, v in counts.items()},
        **extra,
    }


def export_cohort(manifest_path: str | Path, out: str | Path, world_params: dict | None) -> dict:
    """Write the cohort of ``manifest_path`` as a BIDS-Motion dataset into ``out`` (module
    docstring); ``world_params``: the generator's world parameters (seed set) for the TUG
    phase events, None for none. Returns a summary {"subjects", "recordings", "out"}."""
    manifest_path = Path(manifest_path)
    man = read_manifest(manifest_path)
    subjects, subj_path = subjects_table(man)
    log_path = generator_log_path(subj_path.parent)
    log = pd.read_csv(log_path, dtype=str, comment="#") if log_path.is_file() else None
    out = Path(out)
    n_rec = 0
    for _, srow in subjects.iterrows():
        s = str(srow["subject"])
        rows = man[man["subject"] == s]
        scans = []
        for kind_m, kind_i in (("static_c3d", "static_imu_h5"), ("markers_c3d", "imu_h5")):
            for _, mrow in rows[rows["kind"] == kind_m].iterrows():
                trial = None if kind_m == "static_c3d" else int(mrow["trial"])
                task = _task(trial)
                ent = {"sub": s, "task": task, "run": None if trial is None else f"{trial:02d}"}
                folder = out / f"sub-{s}" / "motion"
                md = read_c3d(resolve_path(man, mrow["path"], manifest_path.parent))
                pts = md.points_mm.reshape(md.n_frames, -1)
                ch = _marker_channels(md.labels)
                meta = _sidecar(
                    task,
                    md.rate_hz,
                    "Vicon (simulated)",
                    {"POS": len(ch)},
                    {
                        "Manufacturer": "synthetic (analysis.cohort)",
                        "TrackedPointsCount": len(md.labels),
                        "SpatialAxes": "FLU",
                    },
                )
                opt = write_motion(folder, {**ent, "tracksys": "optical"}, ch, pts, meta)
                n_rec += 1
                imu_rows = rows[rows["kind"] == kind_i]
                if trial is not None:
                    imu_rows = imu_rows[imu_rows["trial"] == trial]
                    if world_params is not None:
                        ev = _phases(world_params, s, trial)
                        stem = motion_stem({**ent, "tracksys": "optical"})
                        atomic_write_text(
                            folder / f"{stem}_events.tsv",
                            ev.to_csv(sep="\t", index=False, lineterminator="\n"),
                        )
                t_opt_us = None
                if imu_rows.empty:
                    scans.append((f"motion/{opt.name}", None))
                    continue
                h5 = resolve_path(man, imu_rows["path"].iat[0], manifest_path.parent)
                sensors = read_opal(h5)
                first_us = min(int(o.time_us[0]) for o in sensors.values())
                t_opt_us = _optical_start_us(md, h5, log, s, trial)
                scans.append((f"motion/{opt.name}", t_opt_us))
                imu = _write_imu(folder, ent, task, sensors, first_us)
                scans.append((f"motion/{imu.name}", first_us))
                n_rec += 1
        scan_df = pd.DataFrame(
            [(f, "n/a" if us is None else _acq_time(us)) for f, us in scans],
            columns=["filename", "acq_time"],
        )
        atomic_write_text(
            out / f"sub-{s}" / f"sub-{s}_scans.tsv",
            scan_df.to_csv(sep="\t", index=False, lineterminator="\n"),
        )
    _participants(out, subjects)
    write_dataset_description(
        out,
        {
            "Name": "Synthetic TUG cohort (McGrath, Fineman & Stirling 2018 reproduction)",
            "DatasetType": "raw",
            "License": "CC0",
            "GeneratedBy": [{"Name": "analysis.cohort", "Version": __version__}],
        },
    )
    atomic_write_text(out / "README", _README)
    return {"subjects": len(subjects), "recordings": n_rec, "out": str(out)}


def _write_imu(folder: Path, ent: dict, task: str, sensors: dict, first_us: int) -> Path:
    """The Opal sensors of one recording as tracksys-imu (module docstring)."""
    by_label = {o.label: o for o in sensors.values()}
    ch = _imu_channels(by_label)
    o0 = next(iter(by_label.values()))
    cols = [(o0.time_us.astype(np.int64) - first_us)[:, None] / 1e6]
    for o in by_label.values():
        cols += [o.acc_m_s2, o.gyro_rad_s, o.mag_ut, o.quat_wxyz]
    n = len(by_label)
    counts = {"ACCEL": 3 * n, "GYRO": 3 * n, "MAGN": 3 * n, "ORNT": 4 * n, "LATENCY": 1}
    extra = {"Manufacturer": "synthetic (analysis.cohort)", "TrackedPointsCount": n}
    meta = _sidecar(task, o0.rate_hz, "APDM Opal (simulated)", counts, extra)
    return write_motion(folder, {**ent, "tracksys": "imu"}, ch, np.column_stack(cols), meta)


def _optical_start_us(md, h5: Path, log, subject: str, trial: int | None) -> int | None:
    """The Opal-epoch µs of the optical system's first frame (module docstring)."""
    ann = read_annotations(h5)
    trig = ann[ann["annotation"] == "Trigger"]
    if trial is not None and not trig.empty and "Trigger" in md.analog:
        edge = trigger_edge_time(md.analog["Trigger"], float(md.analog_rate_hz))
        if edge is not None:
            return int(round(int(trig["time_us"].iat[0]) - edge * 1e6))
    if log is None:
        return None
    row = log[(log["subject"] == subject) & (log["trial"] == str(0 if trial is None else trial))]
    if row.empty or "imu_time_at_vicon_start_us" not in row.columns:
        return None
    return int(round(float(row["imu_time_at_vicon_start_us"].iat[0])))


def _participants(out: Path, subjects: pd.DataFrame) -> None:
    df = subjects.copy()
    df.insert(0, "participant_id", "sub-" + df.pop("subject").astype(str))
    df = df.rename(columns={"age_yr": "age"})
    # the trigger is in the dataset only as the acq_time it gave (module docstring)
    df["sync"] = df["sync"].replace({"trigger": "acq_time"})
    text = df.to_csv(sep="\t", index=False, lineterminator="\n", na_rep="n/a")
    atomic_write_text(out / "participants.tsv", text)
    desc = {
        "age": {"Description": "age", "Units": "year"},
        "height_m": {"Description": "body height", "Units": "m"},
        "mass_kg": {"Description": "body mass", "Units": "kg"},
        "side": {"Description": "instrumented leg", "Levels": {"R": "right", "L": "left"}},
        "sync": {
            "Description": "how the compendium's ingest synchronises IMU and markers",
            "Levels": {
                "acq_time": "the acq_time of the two tracking systems (scans.tsv), here from the "
                "external trigger recorded on both",
                "xcorr": "cross-correlation of the triads' and gyroscopes' angular speeds",
            },
        },
    }
    import json

    atomic_write_text(out / "participants.json", json.dumps(desc, indent=2) + "\n")


_README = """Synthetic TUG cohort, BIDS-Motion export

Written by `python -m analysis.cohort.bids_export` (make data-bids) from the compendium's
synthetic cohort (analysis/cohort). Two tracking systems per recording: `optical` (simulated
Vicon markers, mm) and `imu` (two simulated APDM Opals, raw signals and onboard orientation).
The events files give the TUG phases. See docs/bids.md of the compendium.
"""


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    ap = argparse.ArgumentParser(prog="python -m analysis.cohort.bids_export")
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default=None, help="params/cohort.yaml, for the TUG phases")
    args = ap.parse_args(argv)

    def body() -> int:
        wp = None
        if args.params:
            from analysis.cohort import world
            from analysis.cohort.generate import load_params

            params = load_params(args.params)
            from analysis.layout import ROOT

            world_path = Path(params["world_params"])
            if not world_path.is_absolute():
                world_path = ROOT / world_path
            wp = world.load_world_params(str(world_path))
            wp["seed"] = int(params["seed"])
        s = export_cohort(args.manifest, args.out, wp)
        print(f"{s['subjects']} subjects, {s['recordings']} recordings -> {s['out']}")
        return 0

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
