"""The method checked against an expert's OpenSim IK on real recordings, on both paths.

``bench/realdata_eval.py`` and ``tests/test_realdata_motion.py`` call these functions on the
real marker trials of ``../shared/realdata/addbiomechanics-*`` (listed, with the markers of
each leg's triads, in ``data/realdata/leg_trials.csv``; the reference motion timeline of each
trial, made by :mod:`analysis.opensim.annotation` from the IK, in
``data/realdata/annotation.csv``). For every leg-trial:

* the **marker path**: the file through :func:`analysis.angle.angle_from_markers` with the
  default options, as a user runs it;
* the **IMU path**: the same prepared triads as *virtual IMUs*
  (:func:`analysis.core.sensors.simimu.virtual_imu`: gyroscope, specific force and an onboard
  orientation, Earth Z along the files' stated Y up) through
  :func:`analysis.core.estimate.flexion_from_imus`, the IMU path on real human motion;

and against the IK's knee angle: the sign, zero-mean and absolute RMSE, the datum's rule,
stated uncertainty and error, and the motion classes' agreement with the annotation
(:func:`label_agreement`).

``data/realdata/other_triads.csv`` (:data:`OTHER_TRIADS_CSV`) lists the same leg-trials with
other triads of the same clusters (other markers, or the same markers in another order: another
sensor frame, origin and position on the segment), so that no rule rests on the one triad per
leg that the first table uses.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.angle import angle_from_marker_data, angle_from_markers, prepared_triads
from analysis.core.estimate import flexion_from_imus
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ
from analysis.core.kinematics.rotations import wrap_deg
from analysis.core.motion.features import LABELS, unwrapped
from analysis.core.options import MethodOptions
from analysis.core.sensors.simimu import simulated_imu, virtual_imu
from analysis.io.markers import read_markers
from analysis.io.mot import read_mot
from analysis.opensim.annotation import (
    ANNOTATION_LABELS,
    REQUIRED_COORDINATES,
    annotate_ik,
    annotation_windows,
)

__all__ = [
    "LEG_TRIALS_CSV",
    "OTHER_TRIADS_CSV",
    "ANNOTATION_CSV",
    "CLASS_TO_ANNOTATION",
    "BOUNDARY_S",
    "OPENSIM_UP",
    "read_leg_trials",
    "both_leg_trial_tables",
    "annotation_table",
    "annotation_codes",
    "label_agreement",
    "evaluate_leg_trial",
    "virtual_imus",
    "CYCLES",
    "single_cycles",
    "cropped",
]

LEG_TRIALS_CSV = Path("data/realdata/leg_trials.csv")
#: the same leg-trials with three other triads per leg of expert 1 and two reorderings per
#: leg of the run (module docstring); the same columns
OTHER_TRIADS_CSV = Path("data/realdata/other_triads.csv")
ANNOTATION_CSV = Path("data/realdata/annotation.csv")
#: the files' stated upward axis (OpenSim: Y up; the folder's README)
OPENSIM_UP = (0.0, 1.0, 0.0)
#: the classifier's labels in the annotation's words
CLASS_TO_ANNOTATION = {
    "unknown": "unknown",
    "quiet-standing": "standing",
    "standing": "standing",
    "sitting": "sitting",
    "walking": "walking",
    "running": "running",
    "sit-to-stand": "rising",
    "stand-to-sit": "lowering",
    "squat": "squatting",
    "jump": "jump",
    "turn": "turning",
}
#: samples this close (s) to a change of the annotation's label are not scored: where one
#: motion ends and the next begins is a matter of definition within about this much
BOUNDARY_S = 0.15


#: one cycle of a task, as three consecutive annotation windows: a single rise, a single sit,
#: a single squat (what a lab that records one repetition per file shares)
CYCLES = (
    ("sitting", "rising", "standing"),
    ("standing", "lowering", "sitting"),
    ("standing", "squatting", "standing"),
)


def single_cycles(windows: pd.DataFrame) -> list[tuple[str, float, float]]:
    """Every single cycle of :data:`CYCLES` in one trial's annotation ``windows``
    (:func:`annotation_table` rows, in time order): ``(name, start_s, end_s)``, from the start
    of the first window to the end of the third."""
    lab = windows["label"].tolist()
    a, b = windows["start_s"].tolist(), windows["end_s"].tolist()
    return [
        ("-".join(lab[k : k + 3]), float(a[k]), float(b[k + 2]))
        for k in range(len(lab) - 2)
        if tuple(lab[k : k + 3]) in CYCLES
    ]


def cropped(start_s: float, end_s: float):
    """A markers transform: the frames from ``start_s`` to ``end_s`` (s, the file's clock),
    with their own start time, as a file of that one cycle would be."""

    def transform(md):
        rate, t0 = float(md.rate_hz), float(getattr(md, "start_time_s", 0.0))
        i0 = max(0, int(round((start_s - t0) * rate)))  # a start before the file's first frame
        i1 = int(round((end_s - t0) * rate))
        return replace(md, points_mm=md.points_mm[i0:i1], start_time_s=t0 + i0 / rate)

    return transform


def read_leg_trials(path: str | Path) -> pd.DataFrame:
    """The leg-trials table: ``folder, trial, leg, thigh, shank, static`` (markers
    space-separated, ``static`` a standing trial's file name in the folder or empty)."""
    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    return df


def both_leg_trial_tables(repo_root: str | Path) -> pd.DataFrame:
    """The leg-trials of :data:`LEG_TRIALS_CSV` and then :data:`OTHER_TRIADS_CSV` under
    ``repo_root``, in one table (:func:`read_leg_trials`; the robustness, single-cycle and
    short-run checks run every triad of both)."""
    root = Path(repo_root)
    tables = [read_leg_trials(root / LEG_TRIALS_CSV), read_leg_trials(root / OTHER_TRIADS_CSV)]
    return pd.concat(tables, ignore_index=True)


def annotation_table(shared_root: str | Path, trials: pd.DataFrame) -> pd.DataFrame:
    """The reference timeline of every trial of ``trials`` (one per folder and trial), from
    its ``.mot`` under ``shared_root`` (:func:`analysis.opensim.annotation.annotate_ik`):
    ``folder, trial, start_s, end_s, label``, times to the ms."""
    rows = []
    for (folder, trial), _ in trials.groupby(["folder", "trial"], sort=False):
        mot, _ = read_mot(Path(shared_root) / folder / f"{trial}.mot")
        t = mot["time"].to_numpy(float)
        codes = annotate_ik(t, {c: mot[c].to_numpy(float) for c in REQUIRED_COORDINATES})
        for a, b, lab in annotation_windows(t, codes):
            rows.append((folder, trial, round(a, 3), round(b, 3), lab))
    return pd.DataFrame(rows, columns=["folder", "trial", "start_s", "end_s", "label"])


def annotation_codes(windows: pd.DataFrame, time_s: np.ndarray) -> np.ndarray:
    """(N,) codes into :data:`ANNOTATION_LABELS` at ``time_s`` from one trial's windows
    (``start_s <= t < end_s``); "unknown" outside every window."""
    t = np.asarray(time_s, float)
    out = np.zeros(t.size, np.int8)
    for a, b, lab in windows[["start_s", "end_s", "label"]].itertuples(index=False):
        out[(t >= a - 1e-9) & (t < b - 1e-9)] = ANNOTATION_LABELS.index(lab)
    return out


def label_agreement(
    motion_codes: np.ndarray, reference: np.ndarray, rate_hz: float
) -> tuple[float, int, dict]:
    """Fraction of the scored samples whose motion class (codes into
    :data:`analysis.core.motion.features.LABELS`, :data:`CLASS_TO_ANNOTATION`) equals the
    annotation (``reference``, codes into :data:`ANNOTATION_LABELS`). Scored: annotated
    (not "unknown") and at least :data:`BOUNDARY_S` from a change of the annotation's label.
    Returns ``(fraction, scored samples, {annotation label: {class: samples}})``."""
    mapped = np.array([ANNOTATION_LABELS.index(CLASS_TO_ANNOTATION[lab]) for lab in LABELS])
    got = mapped[np.asarray(motion_codes, int)]
    ref = np.asarray(reference, int)
    w = max(1, int(round(BOUNDARY_S * float(rate_hz))))
    change = np.zeros(ref.size, bool)
    for k in np.nonzero(np.diff(ref) != 0)[0]:
        change[max(0, k + 1 - w) : k + 1 + w] = True
    scored = (ref != 0) & ~change
    n = int(scored.sum())
    confusion: dict = {}
    for r, g in zip(ref[scored], got[scored], strict=True):
        row = confusion.setdefault(ANNOTATION_LABELS[r], {})
        row[ANNOTATION_LABELS[g]] = row.get(ANNOTATION_LABELS[g], 0) + 1
    frac = float(np.mean(got[scored] == ref[scored])) if n else float("nan")
    return frac, n, confusion


def _reference_on(mot: pd.DataFrame, column: str, time_s: np.ndarray) -> np.ndarray:
    t = mot["time"].to_numpy(float)
    x = np.interp(time_s, t, mot[column].to_numpy(float), left=np.nan, right=np.nan)
    return x


def virtual_imus(md, triads) -> list:
    """The thigh's and the shank's triads (``(thigh, shank)``, three (N, 3) trajectories each,
    mm: :func:`analysis.angle.prepared_triads` of ``md``, a
    :class:`~analysis.io.markers.MarkerData`) as virtual IMUs (module docstring)."""
    start = float(getattr(md, "start_time_s", 0.0))
    return [
        virtual_imu(simulated_imu(*tri, float(md.rate_hz)), OPENSIM_UP, start) for tri in triads
    ]


def _imu_path(md, thigh, shank, options: MethodOptions, imu_transform=None):
    imus = virtual_imus(md, prepared_triads(md, thigh, shank, PAPER_LOWPASS_HZ))
    if imu_transform is not None:
        imus = [imu_transform(s, k) for k, s in enumerate(imus)]
    est = flexion_from_imus(imus[0], imus[1], options, where=str(md.source))
    return est.time_s, est.result, est.datum


def evaluate_leg_trial(
    shared_root: str | Path,
    row,
    path: str,
    windows: pd.DataFrame | None = None,
    *,
    markers_transform=None,
    imu_transform=None,
) -> dict:
    """One leg-trial (a row of :func:`read_leg_trials`) on ``path`` ("markers" or "imu") with
    the default options: the record of the module docstring (one flat dict). ``windows``:
    the trial's annotation (:func:`annotation_table` rows), for the label agreement.

    For robustness checks (``bench/realdata_robustness.py``): ``markers_transform`` maps the
    file's ``MarkerData`` before the triads are taken, on either path (e.g. a resampling, a
    crop to one cycle); ``imu_transform(series, k)``, IMU path only, each virtual IMU (k = 0
    thigh, 1 shank; e.g. sensor noise); None = as read.

    The sign is right when the unwrapped estimate correlates positively with the IK, and the
    errors are wrapped to (-180, 180] deg: an output that wraps at +-180 deg (a datum far off,
    stated so) is not counted as a sign error."""
    folder = Path(shared_root) / row.folder
    trc = folder / f"{row.trial}.trc"
    thigh, shank = row.thigh.split(), row.shank.split()
    options = MethodOptions()
    if path == "markers" and imu_transform is not None:
        raise ValueError("imu_transform applies to the IMU path only")
    if path == "markers":
        if markers_transform is None:  # the file, as a user runs it
            time_s, res, info = angle_from_markers(trc, thigh, shank, options)
        else:
            md = markers_transform(read_markers(trc))
            time_s, res, info = angle_from_marker_data(md, thigh, shank, options, source=str(trc))
        datum = info["datum"]
        rule, unc, conf = datum["rule"], datum["uncertainty_deg"], datum["confident"]
    elif path == "imu":
        md = read_markers(trc)
        md = md if markers_transform is None else markers_transform(md)
        time_s, res, d = _imu_path(md, thigh, shank, options, imu_transform)
        rule, unc, conf = d.rule, d.uncertainty_deg, d.confident
    else:
        raise ValueError(f"path must be 'markers' or 'imu', got {path!r}")
    mot, _ = read_mot(folder / f"{row.trial}.mot")
    ref = _reference_on(mot, f"knee_angle_{row.leg}", time_s)
    est = unwrapped(np.asarray(res.flexion_deg, float))
    ok = np.isfinite(est) & np.isfinite(ref)
    err = wrap_deg(est[ok] - ref[ok])
    bias = float(err.mean())
    out = {
        "folder": row.folder,
        "trial": row.trial,
        "leg": row.leg,
        "path": path,
        "n": int(ok.sum()),
        "sign_right": bool(np.corrcoef(est[ok], ref[ok])[0, 1] > 0),
        "sign_rule": res.sign_rule,
        "sign_confident": bool(res.sign_confident),
        "zero_mean_rmse_deg": float(np.sqrt(np.mean((err - bias) ** 2))),
        "abs_rmse_deg": float(np.sqrt(np.mean(err**2))),
        "datum_rule": rule,
        "datum_uncertainty_deg": float(unc) if unc is not None else float("nan"),
        "datum_confident": bool(conf),
        "datum_error_deg": bias,
        "motion": res.motion.summary() if res.motion is not None else "",
    }
    if windows is not None and res.motion is not None:
        rate = float(res.motion.rate_hz)
        frac, n, conf_m = label_agreement(res.motion.codes, annotation_codes(windows, time_s), rate)
        out["label_agreement"] = frac
        out["label_scored"] = n
        out["label_confusion"] = conf_m
    return out
