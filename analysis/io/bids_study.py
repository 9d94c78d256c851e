"""A study given as a BIDS-Motion dataset: its data manifest and parameters files (docs/bids.md).

``make all STUDY=<BIDS root>`` (a folder with ``dataset_description.json``) runs the pipeline on
the dataset: ``python -m analysis.io.bids_study --root ROOT --out ROOT/derivatives/knee-pca``
writes there what a study folder holds (docs/architecture.md, "Data layout"), generated from
the dataset, so that the pipeline keeps its one way of finding inputs (the manifest) and its one
reading path (the manifest's files are read by :func:`analysis.io.markers.read_markers` and
:func:`analysis.io.imu.read_imu`, both of which read a ``_motion.tsv`` through
:mod:`analysis.io.bids`):

* ``subjects.csv`` (kind ``subjects``): one row per ``participants.tsv`` row (``sub-`` removed;
  ``age`` as ``age_yr``; every other column kept), with ``side`` required, ``sync``
  ``acq_time`` unless the participant's row says ``xcorr`` (or ``acq_time``; a BIDS dataset
  has no trigger channel), and ``imu_thigh_label`` / ``imu_shank_label`` the tracked points of
  the two IMUs (the row's, else ``--thigh`` / ``--shank``);
* per subject (and session, when a subject has several: the pipeline's subject is then
  ``<sub>_ses-<ses>``), per run of the task ``--task`` (indexed by pybids,
  :func:`analysis.io.bids.find_motion`'s indexer): the tracking system whose ``_channels.tsv``
  has ``POS`` channels as the trial's ``markers_c3d`` row and the one with IMU channels
  (``ACCEL``, ``GYRO``, ``ANGVEL``, ``MAGN``, ``ORNT``) as its ``imu`` row; the trial number is
  the ``run`` (1 without one); the ``--static-task`` recording as ``static_c3d`` /
  ``static_imu``. A run without a marker system, or with two systems of one kind, is a
  one-line error naming the run;
* ``params/<ID>.yaml``: ``trials`` (every run of the task with markers), ``side``, the triads
  ``<side>TH1-3`` / ``<side>SH1-3``, the two IMU labels and ``sync`` (the rest at the defaults of
  ``params/schema/subject.schema.json``); validated by :mod:`analysis.params`.

The two systems' clocks are paired in the ingest by ``acq_time`` (``sync: acq_time``,
:func:`analysis.ingest.trial._acq_time_sync`). The manifest's paths are absolute; sizes and
SHA-256 are those of the dataset's files at generation (make regenerates when one changes).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import pandas as pd
import yaml

from analysis.errors import InputError, exit_status
from analysis.files import atomic_write_text
from analysis.io.bids import motion_entities
from analysis.io.manifest import build_manifest, write_manifest
from analysis.params import natural_key, validate_subject_params

__all__ = ["IMU_TYPES", "study_from_bids", "main"]

#: channel types that make a tracking system the IMUs of a recording
IMU_TYPES = ("ACCEL", "GYRO", "ANGVEL", "MAGN", "ORNT")
#: folders of a BIDS root that hold no raw recordings (pybids' defaults and derivatives/)
_IGNORE = re.compile(r"^/(code|models|sourcedata|stimuli|derivatives)")


def _participants(root: Path) -> pd.DataFrame:
    path = root / "participants.tsv"
    if not path.is_file():
        raise InputError(path, "missing (a BIDS study's subjects come from participants.tsv)")
    tab = pd.read_csv(path, sep="\t", dtype=str, keep_default_na=False)
    if "participant_id" not in tab.columns:
        raise InputError(f"{path}:participant_id", "column missing")
    tab = tab.apply(lambda c: c.str.strip())
    tab["participant_id"] = tab["participant_id"].str.removeprefix("sub-")
    return tab


def _system(tsv: Path) -> str:
    """``markers`` or ``imu``: what a ``_motion.tsv``'s channel table holds."""
    ch_path = tsv.with_name(tsv.name[: -len("_motion.tsv")] + "_channels.tsv")
    if not ch_path.is_file():
        raise InputError(ch_path, "missing (every _motion.tsv has its _channels.tsv)")
    types = set(pd.read_csv(ch_path, sep="\t", dtype=str, keep_default_na=False)["type"])
    pos, imu = "POS" in types, bool(types & set(IMU_TYPES))
    if pos and imu:
        raise InputError(f"{ch_path}:type", "POS and IMU channels in one tracking system")
    return "markers" if pos else "imu" if imu else ""


def _recordings(files: list, where: str) -> dict[int, dict[str, Path]]:
    """{trial: {"markers": path, "imu": path}} of one subject's files of one task."""
    out: dict[int, dict[str, Path]] = {}
    for f in files:
        p = Path(f.path)
        run = motion_entities(p).get("run")
        trial = int(run) if run is not None else 1
        kind = _system(p)
        if not kind:
            continue
        rec = out.setdefault(trial, {})
        if kind in rec:
            raise InputError(
                where, f"run {trial}: two {kind} tracking systems ({rec[kind].name}, {p.name})"
            )
        rec[kind] = p
    for trial, rec in out.items():
        if "markers" not in rec:
            raise InputError(where, f"run {trial}: no tracking system with POS channels")
    return out


def _rate(tsv: Path) -> float:
    meta = json.loads(tsv.with_name(tsv.name[: -len(".tsv")] + ".json").read_text())
    return float(meta.get("SamplingFrequency", "nan"))


def _subject_row(info: dict, pid: str, thigh: str | None, shank: str | None, where: str) -> dict:
    row = {("age_yr" if k == "age" else k): v for k, v in info.items() if k != "participant_id"}
    if row.get("side", "") not in ("R", "L"):
        raise InputError(f"{where}:side", f"sub-{pid}: R or L required (the instrumented leg)")
    sync = row.get("sync", "") or "acq_time"
    if sync not in ("acq_time", "xcorr"):
        raise InputError(
            f"{where}:sync", f"sub-{pid}: {sync!r}; a BIDS study syncs by acq_time or xcorr"
        )
    row["sync"] = sync
    for seg, default in (("thigh", thigh), ("shank", shank)):
        key = f"imu_{seg}_label"
        row[key] = row.get(key, "") or (default or "")
        if not row[key]:
            raise InputError(
                f"{where}:{key}",
                f"sub-{pid}: the tracked_point of the {seg} IMU (a column, or --{seg})",
            )
    return row


def study_from_bids(
    root: str | Path,
    out: str | Path,
    *,
    task: str = "TUG",
    static_task: str | None = "static",
    thigh: str | None = None,
    shank: str | None = None,
) -> dict:
    """Write a study's ``data-manifest.csv``, ``subjects.csv`` and ``params/<ID>.yaml`` into
    ``out`` from the BIDS dataset at ``root`` (module docstring). Returns a summary
    {"subjects", "trials", "manifest"}. One-line InputError for what the dataset lacks."""
    from bids import BIDSLayout, BIDSLayoutIndexer

    root, out = Path(root).resolve(), Path(out).absolute()  # the manifest is relative to it
    if not (root / "dataset_description.json").is_file():
        raise InputError(root, "not a BIDS dataset (no dataset_description.json)")
    indexer = BIDSLayoutIndexer(ignore=[_IGNORE], index_metadata=False)
    layout = BIDSLayout(root, validate=False, derivatives=False, indexer=indexer)
    parts = _participants(root)
    where = str(root / "participants.tsv")
    rows, subjects, params, n_trials = [], [], {}, 0
    for info in parts.to_dict("records"):
        pid = info["participant_id"]
        row = _subject_row(info, pid, thigh, shank, where)
        sessions = layout.get_sessions(subject=pid) or [None]
        for ses in sessions:
            sid = pid if len(sessions) == 1 else f"{pid}_ses-{ses}"
            got, trials = _session_rows(layout, root, pid, ses, sid, task, static_task)
            rows += got
            subjects.append({"subject": sid, **row})
            params[sid] = _params(sid, trials, row)
            n_trials += len(trials)
    out.mkdir(parents=True, exist_ok=True)
    table = pd.DataFrame(subjects)
    atomic_write_text(out / "subjects.csv", table.to_csv(index=False, lineterminator="\n"))
    rows.append(
        {"path": out / "subjects.csv", "kind": "subjects", "provenance": "BIDS participants.tsv"}
    )
    write_manifest(build_manifest(rows, out), out / "data-manifest.csv")
    pdir = out / "params"
    pdir.mkdir(exist_ok=True)
    for old in pdir.glob("*.yaml"):  # a subject no longer in the dataset
        if old.stem not in params:
            old.unlink()
    for sid in sorted(params, key=natural_key):
        text = (
            "# generated by python -m analysis.io.bids_study from the BIDS dataset; "
            "docs/parameters.md\n" + yaml.safe_dump(params[sid], sort_keys=False)
        )
        atomic_write_text(pdir / f"{sid}.yaml", text)
    return {"subjects": len(params), "trials": n_trials, "manifest": str(out / "data-manifest.csv")}


def _session_rows(
    layout, root: Path, pid: str, ses: str | None, sid: str, task: str, static_task: str | None
) -> tuple[list[dict], list[int]]:
    """The manifest rows of one subject's session (module docstring) and its trials."""
    q = {"subject": pid, "suffix": "motion", "extension": ".tsv"}
    if ses is not None:
        q["session"] = ses
    what = f"{root}:sub-{pid}" + (f"_ses-{ses}" if ses else "")
    trials = _recordings(layout.get(task=task, **q), f"{what}_task-{task}")
    if not trials:
        raise InputError(what, f"no _motion.tsv of task {task!r}")
    rows = []
    for trial, rec in sorted(trials.items()):
        rows += [_row(rec[k], kind, sid, trial) for kind, k in _KINDS["trial"] if k in rec]
    static = {}
    if static_task:
        static = _recordings(layout.get(task=static_task, **q), f"{what}_task-{static_task}")
    if len(static) > 1:
        raise InputError(what, f"{len(static)} runs of task {static_task!r}; one needed")
    for rec in static.values():
        rows += [_row(rec[k], kind, sid, None) for kind, k in _KINDS["static"] if k in rec]
    return rows, sorted(trials)


#: the manifest kinds of a recording's two tracking systems
_KINDS = {
    "trial": (("markers_c3d", "markers"), ("imu", "imu")),
    "static": (("static_c3d", "markers"), ("static_imu", "imu")),
}


def _row(path: Path, kind: str, subject: str, trial: int | None) -> dict:
    return {
        "path": path, "kind": kind, "subject": subject, "trial": trial, "rate_hz": _rate(path),
        "provenance": "BIDS-Motion " + path.name,
    }  # fmt: skip


def _params(sid: str, trials: list[int], row: dict) -> dict:
    side = row["side"]
    raw = {
        "subject": sid,
        "trials": trials,
        "side": side,
        "thigh_triad": [f"{side}TH{i}" for i in (1, 2, 3)],
        "shank_triad": [f"{side}SH{i}" for i in (1, 2, 3)],
        "imu_thigh_label": row["imu_thigh_label"],
        "imu_shank_label": row["imu_shank_label"],
        "sync": row["sync"],
    }
    validate_subject_params(raw, f"params/{sid}.yaml")
    return raw


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    ap = argparse.ArgumentParser(prog="python -m analysis.io.bids_study")
    ap.add_argument("--root", required=True, help="the BIDS dataset")
    ap.add_argument("--out", required=True, help="the study folder to write")
    ap.add_argument("--task", default="TUG", help="the task whose runs are the trials")
    ap.add_argument("--static-task", default="static", help="the static trial's task ('' none)")
    ap.add_argument("--thigh", default=None, help="thigh IMU tracked_point (else participants)")
    ap.add_argument("--shank", default=None, help="shank IMU tracked_point (else participants)")
    args = ap.parse_args(argv)

    def body() -> int:
        s = study_from_bids(
            args.root, args.out, task=args.task, static_task=args.static_task or None,
            thigh=args.thigh, shank=args.shank,
        )  # fmt: skip
        print(f"{s['subjects']} subjects, {s['trials']} trials -> {s['manifest']}")
        return 0

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
