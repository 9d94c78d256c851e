"""Per-trial ingest: filter, gap fill, trial bounds, synchronisation, fault detection
(McGrath et al. 2018, sections 3.2-3.3).

:func:`ingest_trial` runs these steps (thresholds in
:data:`analysis.ingest.detectors.DEFAULT_PARAMS`):

1. read the markers; fill short gaps and record every gap
   (:func:`analysis.core.kinematics.filtering.fill_gaps`); low-pass at 30 Hz, zero-phase, effective 6th
   order (:func:`analysis.core.kinematics.filtering.filter_markers`). Gaps are filled on the raw data
   *before* filtering; unfilled gaps stay NaN and each valid run is filtered on its own.
2. bound the trial by the HEAD marker's vertical velocity
   (:func:`analysis.ingest.detectors.trial_bounds`).
3. read the trial's IMU recording in whichever form the manifest lists it (an Opal file, any
   other file :func:`analysis.io.imu.read_imu` reads, or one Xsens export per sensor;
   :mod:`analysis.ingest.recording`), check the required sensors, the timestamps and the
   signals the subject's ``imu_orientation`` needs (an onboard orientation for ``onboard``, a
   magnetometer for ``vqf-offline``). The reader's notes go into the inventory (``imu_notes``,
   with ``imu_format`` and ``imu_clock``).
4. synchronise (:mod:`analysis.core.sensors.sync`; ``t_vicon = t_imu_s - lag_s`` with ``t_imu_s`` the
   IMU clock: the Opal epoch, else the reader's clock): IMU channels of the trial's own C3D
   are on the markers' clock (``sync_method`` ``"same file"``, lag 0); otherwise by the
   trigger for ``sync == "trigger"`` subjects (the Opal ``Trigger`` annotation against the
   C3D ``Trigger`` channel), by the two files' ``acq_time`` for ``sync == "acq_time"`` (a
   BIDS-Motion study, :func:`_acq_time_sync`, docs/bids.md), by |omega| vs |gyro|
   cross-correlation for the others; the cross-correlation is computed in every case and its difference from the lag used is
   reported (``sync_check_s``).
5. detect incomplete data and diverging onboard orientation (:mod:`analysis.ingest.detectors`).
   The orientation checks are checks of the onboard filter the method uses: with
   ``imu_orientation`` other than ``onboard`` they do not run, and ``orientation_checks`` says
   so; the tilt check needs an accelerometer and says so when there is none.

The first failing check gives the exclusion ``reason``; a trial is never dropped silently, and
its markers are always kept. :func:`ingest_subject` verifies a subject's files against the
manifest, ingests every analysed trial and writes them (:mod:`analysis.ingest.store`);
:func:`accounting` is the paper's 150 -> 143 table.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.kinematics.filtering import fill_gaps, filter_markers
from analysis.core.kinematics.rotations import slerp_wxyz
from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.core.sensors.simimu import simulated_imu
from analysis.core.sensors.sync import (
    XcorrSettings,
    trigger_edge_time,
    trigger_offset,
    xcorr_offset,
)
from analysis.errors import InputError
from analysis.ingest.detectors import (
    DEFAULT_PARAMS,
    coverage_problem,
    quat_gyro_inconsistency,
    saturation_problem,
    tilt_inconsistency,
    timestamp_problem,
    triad_reference_check,
    trial_bounds,
)
from analysis.ingest.recording import SEGMENTS, Recording, read_recording
from analysis.ingest.store import IngestedTrial, write_ingested
from analysis.io.bids import motion_acq_time
from analysis.io.manifest import (
    imu_files,
    read_manifest,
    require_file,
    subject_info,
    verify_manifest,
)
from analysis.io.markers import read_markers

__all__ = ["ingest_markers", "ingest_trial", "ingest_subject", "accounting"]

#: the ``sync`` of a subject (subjects.csv / parameters; module docstring, step 4)
SYNC_METHODS = ("trigger", "xcorr", "acq_time")


def _params(params: dict | None) -> dict:
    p = copy.deepcopy(DEFAULT_PARAMS)
    if params:
        unknown = set(params) - set(p)
        if unknown:
            raise InputError("params", f"unknown ingest parameter(s): {', '.join(sorted(unknown))}")
        p.update(params)
    if p["imu_orientation"] not in ORIENTATIONS:
        raise InputError(
            "params:imu_orientation",
            f"{p['imu_orientation']!r} is not one of {', '.join(ORIENTATIONS)}",
        )
    return p


def ingest_markers(marker_data, params: dict | None = None) -> tuple[np.ndarray, pd.DataFrame]:
    """Marker part of the ingest: fill short gaps then zero-phase low-pass (section 3.3).

    Works at the file's own rate (100 Hz cohort, 250 Hz real Vicon files). Returns the
    (N, M, 3) filtered, gap-filled positions (mm) and the gap table.
    """
    p = _params(params)
    filled, gaps = fill_gaps(
        marker_data.points_mm,
        marker_data.labels,
        marker_data.rate_hz,
        int(p["gap_fill_max_frames"]),
        p["gap_fill_method"],
    )
    out = filter_markers(
        filled,
        marker_data.rate_hz,
        p["lowpass_hz"],
        int(p["filter_order_single_pass"]),
        bool(p["filter_correct_cutoff"]),
        int(p["filter_min_run"]),
    )
    return out, gaps


def _subject_settings(manifest: pd.DataFrame, subject: str, p: dict) -> dict:
    """The subject's row of the subjects table, with the parameters' overrides, checked."""
    info, path = subject_info(manifest, subject)
    for k in ("side", "sync", "imu_thigh_label", "imu_shank_label"):
        if p[k] is not None:
            info[k] = str(p[k])
        elif not info.get(k):
            raise InputError(f"{path}:{k}", f"missing for subject {subject}")
    if info["sync"] not in SYNC_METHODS:
        raise InputError(
            f"subjects:{subject}:sync",
            f"must be one of {', '.join(SYNC_METHODS)}, got {info['sync']!r}",
        )
    if info["side"] not in ("R", "L"):
        raise InputError(f"subjects:{subject}:side", f"must be R or L, got {info['side']!r}")
    side = info["side"]
    info["thigh_triad"] = list(p["thigh_triad"] or [f"{side}TH{i}" for i in (1, 2, 3)])
    info["shank_triad"] = list(p["shank_triad"] or [f"{side}SH{i}" for i in (1, 2, 3)])
    return info


def _bounds(res: IngestedTrial, markers: np.ndarray, md, p: dict) -> str:
    """Step 2: trial bounds from the head marker; sets ``res.start_s/end_s``, returns a reason."""
    hl = md.find_label(p["head_label"])  # exact, space-insensitive or a unique "<prefix>:HEAD"
    if hl is None:
        return f"trial bounds: head marker {p['head_label']} missing"
    z = markers[:, md.labels.index(hl), 2]
    start, end, why = trial_bounds(z, res.marker_rate_hz, p["bound_up_mm_s"], p["bound_down_mm_s"])
    if not why:
        res.start_s, res.end_s = start, end
    return why


def _read_sensors(
    manifest: pd.DataFrame, subject: str, trial: int, info: dict, p: dict
) -> tuple[Recording | None, list[str], list[str]]:
    """Step 3: the trial's two IMUs (:func:`analysis.ingest.recording.read_recording`) and the
    problems found (``reasons`` now, ``late`` after the orientation checks: a knock that clips
    the accelerometer usually shows as divergence first)."""
    late: list[str] = []
    files = imu_files(manifest, subject, trial)
    if files is None:
        return None, [f"missing IMU data: no IMU row in the manifest ({_FORMS})"], late
    for f in files.paths.values():
        if not f.is_file():
            return None, [f"missing IMU data: file absent {f}"], late
    labels = {seg: info[f"imu_{seg}_label"] for seg in SEGMENTS}
    rec = read_recording(
        manifest, subject, trial, labels, trigger=p["trigger_annotation"], files=files
    )
    reasons = [f"missing IMU data: {why}" for why in rec.missing.values()]
    for s in rec.sensors.values():
        why = timestamp_problem(
            s.time_us, [s.acc_m_s2, s.gyro_rad_s, s.mag_ut, s.quat_wxyz], s.name
        )
        if why:
            reasons.append(why)
        why = saturation_problem(s.gyro_rad_s, s.acc_m_s2, s.name, p)
        if why:
            late.append(why)
        reasons += _signal_problems(s, rec.format, p["imu_orientation"])
    return rec, reasons, late


#: the manifest's IMU forms of a trial, for the "no IMU row" reason
_FORMS = "imu_h5, imu, or imu_thigh and imu_shank"


def _signal_problems(s, fmt: str, orientation: str) -> list[str]:
    """The signals a sensor lacks for the method with orientation source ``orientation``
    (:data:`analysis.core.sensors.orientation.ORIENTATIONS`), as "missing IMU data" reasons."""
    out = []
    if s.gyro_rad_s is None:
        out.append(f"missing IMU data: {s.name} has no gyroscope and no orientation")
    if orientation == "onboard" and s.quat_wxyz is None:
        hint = (
            ""
            if fmt == "apdm-h5"
            else f" (a {fmt} file: set imu_orientation: vqf6d-heading or vqf-offline)"
        )
        out.append(f"missing IMU data: {s.name} has no onboard orientation{hint}")
    if orientation != "onboard" and s.acc_m_s2 is None:
        out.append(f"missing IMU data: {s.name} has no accelerometer ({orientation} needs one)")
    if orientation == "vqf-offline" and s.mag_ut is None:
        out.append(
            f"missing IMU data: {s.name} has no magnetometer (vqf-offline needs one; "
            "vqf6d-heading does not)"
        )
    return out


def _triad_imus(md, markers: np.ndarray, info: dict) -> dict:
    """Simulated IMUs of the two triads (section 3.3), for the segments whose markers exist."""
    sims = {}
    for seg in ("thigh", "shank"):
        found = [md.find_label(lab) for lab in info[f"{seg}_triad"]]
        if None not in found and len(set(found)) == 3:
            pts = [markers[:, md.labels.index(lab), :] for lab in found]
            sims[seg] = simulated_imu(*pts, md.rate_hz)
    return sims


def _xcorr(res: IngestedTrial, md, sims: dict, sensors: dict, p: dict) -> float:
    """The |omega| vs |gyro| cross-correlation offset (s, ``t_vicon = t_imu_s - offset``);
    sets ``res.sync_quality``; NaN without a triad."""
    omegas = [
        sims[seg].gyro_rad_s if seg in sims else np.full((md.n_frames, 3), np.nan)
        for seg in SEGMENTS
    ]
    off_x, xq = np.nan, np.nan
    if any(np.isfinite(o).any() for o in omegas):
        off_x, xr = xcorr_offset(
            omegas,
            md.rate_hz,
            [sensors[s].gyro_rad_s for s in SEGMENTS],
            [sensors[s].time_us for s in SEGMENTS],
            XcorrSettings(
                tuple(p["xcorr_lag_window_s"]),
                int(p["xcorr_min_overlap_frac"] * md.n_frames),
                p["xcorr_lowpass_hz"],
                p["dropout_max_s"],
            ),
        )
        xq = xr.quality
    res.sync_quality = float(xq)
    return float(off_x)


def _synchronise(
    res: IngestedTrial, md, sims: dict, rec: Recording, info: dict, p: dict
) -> list[str]:
    """Step 4: the lag between the IMU and Vicon clocks (``t_vicon = t_imu_s - lag_s``): 0 for
    the IMU channels of the markers' own C3D (``"same file"``), else by trigger or |omega|
    cross-correlation; sets ``res.sync_*``; returns reasons."""
    reasons = []
    off_x = _xcorr(res, md, sims, rec.sensors, p)
    off_t = np.nan
    if rec.same_clock:  # one file, one clock: hardware-synchronised
        res.sync_method, res.lag_s = "same file", 0.0
        res.sync_check_s = 0.0 - off_x
    elif info["sync"] == "trigger":
        edge = None
        if "Trigger" in md.analog and md.analog_rate_hz:
            edge = trigger_edge_time(
                md.analog["Trigger"], md.analog_rate_hz, p["trigger_min_step_v"]
            )
        if rec.format != "apdm-h5":
            reasons.append(
                f"sync failed: sync 'trigger' needs the Opal {p['trigger_annotation']!r} "
                f"annotation, which a {rec.format} file does not have (set sync: xcorr)"
            )
        elif edge is None or rec.trigger_time_us is None:
            reasons.append("sync failed: trigger subject without a trigger edge/annotation")
        else:
            off_t = trigger_offset(edge, rec.trigger_time_us)
            res.sync_method, res.lag_s = "trigger", off_t
            res.sync_check_s = off_t - off_x if np.isfinite(off_x) else np.nan
    elif info["sync"] == "acq_time":
        reasons += _acq_time_sync(res, md, rec, off_x)
    else:
        xq = res.sync_quality
        res.sync_method, res.lag_s = "xcorr", off_x
        if not (np.isfinite(xq) and xq >= p["xcorr_min_quality"]):
            reasons.append(
                f"sync failed: peak |omega|-|gyro| correlation {xq:.2f} < {p['xcorr_min_quality']:g}"
            )
    res.diagnostics["xcorr_offset_s"] = off_x
    res.diagnostics["trigger_offset_s"] = float(off_t)
    return reasons


def _acq_time_sync(res: IngestedTrial, md, rec: Recording, off_x: float) -> list[str]:
    """The ``acq_time`` rule of BIDS-Motion (docs/bids.md): both files' first samples on one
    wall clock (``scans.tsv``), so a sample ``t`` s after the IMU file's first is at
    ``t - (acq_markers - acq_imu)`` on the markers' clock: ``lag_s = acq_markers - acq_imu``
    (s, ``t_vicon = t_imu_s - lag_s``, with ``t_imu_s`` the BIDS reader's time since the IMU
    file's first sample). Sets ``res.sync_*``; returns the reason when a time is not given."""
    imu_path = rec.files.paths[""] if rec.files.form != "imu_pair" else None
    t_m = motion_acq_time(md.source)
    t_i = None if imu_path is None or rec.format != "bids-motion" else motion_acq_time(imu_path)
    if t_m is None or t_i is None:
        return [
            "sync failed: sync 'acq_time' needs the scans.tsv acq_time of both BIDS-Motion files "
            "(markers and IMUs) of the trial"
        ]
    lag = (t_m - t_i).total_seconds()
    res.sync_method, res.lag_s = "acq_time", lag
    res.sync_check_s = lag - off_x if np.isfinite(off_x) else np.nan
    return []


def _vicon_times(sensors: dict, lag_s: float) -> dict:
    """Each sensor's sample times on the Vicon clock, s (``t_vicon = t_imu_s - lag_s``,
    :meth:`analysis.ingest.recording.RecordedSensor.vicon_time_s`)."""
    return {seg: s.vicon_time_s(lag_s) for seg, s in sensors.items()}


def _imu_inside_bounds(res: IngestedTrial, sensors: dict, tv: dict) -> None:
    """The IMU samples from the last one at/before the start bound to the first at/after the
    end bound, on the Vicon clock (``res.imu``)."""
    for seg, s in sensors.items():
        t = tv[seg]
        i0 = max(int(np.searchsorted(t, res.start_s, side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(t, res.end_s, side="left")) + 1, t.size)
        res.imu[seg] = {"time_s": t[i0:i1]}
        for key, arr in (
            ("quat_wxyz", s.quat_wxyz),
            ("gyro_rad_s", s.gyro_rad_s),
            ("acc_m_s2", s.acc_m_s2),
            ("mag_ut", s.mag_ut),
        ):
            if arr is not None:  # a signal the file lacks stays absent (IngestedTrial.imu)
                res.imu[seg][key] = np.asarray(arr, float)[i0:i1]


def _orientation_checks(
    res: IngestedTrial, sensors: dict, sims: dict, tv: dict, t_all: np.ndarray, p: dict
) -> list[str]:
    """Step 5b: diverging onboard orientation, over the whole Vicon recording (it includes the
    quasi-static sitting outside the bounds): tilt vs gravity, orientation rate vs gyroscope,
    and each IMU against its marker triad on the Vicon grid. Not run (``orientation_checks``
    says why) when the method does not use the onboard orientation (``imu_orientation``)."""
    if p["imu_orientation"] != "onboard":
        res.diagnostics["orientation_checks"] = (
            f"not run: imu_orientation {p['imu_orientation']} (the method does not use the "
            "onboard orientation)"
        )
        return []
    reasons = []
    span = {}
    for seg, s in sensors.items():
        m = (tv[seg] >= t_all[0]) & (tv[seg] <= t_all[-1])
        span[seg] = {"time_s": tv[seg][m]}
        for key in ("quat_wxyz", "gyro_rad_s", "acc_m_s2"):
            x = getattr(s, key)
            span[seg][key] = None if x is None else np.asarray(x, float)[m]
    for seg, s in sensors.items():
        reasons += _own_consistency(res, seg, span[seg], s.rate_hz, p)
    ref = {}
    for seg in sims:
        d = span[seg]
        inside = (t_all >= d["time_s"][0]) & (t_all <= d["time_s"][-1])
        q = np.full((t_all.size, 4), np.nan)
        q[inside] = slerp_wxyz(d["time_s"], d["quat_wxyz"], t_all[inside])
        g = np.stack(
            [
                np.interp(t_all, d["time_s"], d["gyro_rad_s"][:, j], np.nan, np.nan)
                for j in range(3)
            ],
            axis=1,
        )
        ref[seg] = {
            "quat_wxyz": q,
            "gyro_rad_s": g,
            "d_lab_tri": sims[seg].d_lab_s,
            "omega_tri_rad_s": sims[seg].gyro_rad_s,
        }
    why, figs = triad_reference_check(ref, p)
    res.diagnostics.update(figs)
    if why:
        reasons.append(why)
    return reasons


def _own_consistency(res: IngestedTrial, seg: str, d: dict, rate_hz: float, p: dict) -> list:
    """The two checks of one sensor's onboard orientation against its own signals: tilt vs
    the accelerometer (not run without one, said in ``orientation_checks``) and the
    orientation's rate vs the gyroscope."""
    reasons = []
    if d["acc_m_s2"] is None:
        res.diagnostics["orientation_checks"] = f"tilt check not run: {seg} has no accelerometer"
        res.diagnostics[f"tilt_{seg}_deg"] = np.nan
    else:
        why, worst = tilt_inconsistency(d["quat_wxyz"], d["acc_m_s2"], d["gyro_rad_s"], rate_hz, p)
        res.diagnostics[f"tilt_{seg}_deg"] = worst
        if why:
            reasons.append(why.replace("onboard", f"{seg} onboard"))
    why, worst = quat_gyro_inconsistency(d["quat_wxyz"], d["gyro_rad_s"], rate_hz, p)
    res.diagnostics[f"quat_gyro_{seg}_rad_s"] = worst
    if why:
        reasons.append(why.replace("onboard", f"{seg} onboard"))
    return reasons


def _imu_steps(
    res: IngestedTrial, md, markers, rec: Recording, info: dict, t_all, p: dict, clean: bool
) -> list[str]:
    """Steps 4-5 for a trial whose IMU recording was read (``clean``: no problem so far, so the
    clocks are synchronised): the lag, then coverage and the orientation checks on the Vicon
    clock; records the recording's format, clock and notes; returns the reasons."""
    res.diagnostics.update(
        {"imu_format": rec.format, "imu_clock": rec.clock, "imu_notes": "; ".join(rec.notes)}
    )
    sensors, reasons, sims = rec.sensors, [], {}
    if len(sensors) == 2 and clean:
        sims = _triad_imus(md, markers, info)
        reasons += _synchronise(res, md, sims, rec, info, p)
    if sensors and np.isfinite(res.lag_s) and np.isfinite(res.start_s):
        tv = _vicon_times(sensors, res.lag_s)
        for seg in SEGMENTS:
            why = coverage_problem(tv[seg], res.start_s, res.end_s, seg, p)
            if why:
                reasons.append(why)
        _imu_inside_bounds(res, sensors, tv)
        if not any(r.startswith("incomplete") for r in reasons):
            reasons += _orientation_checks(res, sensors, sims, tv, t_all, p)
    return reasons


def ingest_trial(
    manifest: pd.DataFrame, subject: str, trial: int, params: dict | None = None
) -> IngestedTrial:
    """Ingest one TUG trial (paper sections 3.2-3.3); the module docstring lists the steps.

    ``manifest`` is the table of :func:`analysis.io.manifest.read_manifest`. Never raises for a
    faulty *trial* (that becomes ``included=False`` with a reason, the first failing check);
    raises InputError only for unreadable or inconsistent input files.
    """
    p = _params(params)
    info = _subject_settings(manifest, subject, p)
    md = read_markers(require_file(manifest, "markers_c3d", subject, trial))
    markers, gaps = ingest_markers(md, p)
    t_all = md.time_s - md.start_time_s
    res = IngestedTrial(
        subject, int(trial), t_all, list(md.labels), markers, marker_rate_hz=md.rate_hz, gaps=gaps
    )
    why = _bounds(res, markers, md, p)
    reasons = [why] if why else []
    res.diagnostics["marker_notes"] = "; ".join(md.notes)
    rec, found, late = _read_sensors(manifest, subject, trial, info, p)
    reasons += found
    if rec is not None:
        reasons += _imu_steps(res, md, markers, rec, info, t_all, p, clean=not reasons)
    if np.isfinite(res.start_s):
        keep = (t_all >= res.start_s) & (t_all <= res.end_s)
        res.time_s = t_all[keep]
        res.markers_mm = markers[keep]
    reasons += late
    if any(r.startswith("missing") for r in reasons):
        res.imu = {}
    res.included = not reasons
    res.reason = reasons[0] if reasons else ""
    res.diagnostics["all_reasons"] = "; ".join(reasons)
    return res


def ingest_subject(
    manifest_path: str | Path,
    subject: str,
    params: dict | None = None,
    out_dir: str | Path | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Verify, ingest and write every analysed trial of one subject (sections 3.2-3.3).

    Every manifest row of the subject (and the subjects table) is checked against its sha256
    and size first (:func:`analysis.io.manifest.verify_manifest`); a mismatch stops with a
    one-line InputError naming the file. Then each analysed trial is ingested and written to
    ``out_dir/<S>/<S>_TUG<tt>.h5`` (default ``build/ingest`` next to the manifest's root).

    Returns
    -------
    inventory : one row per trial (subject, trial, included, reason, start_s, end_s,
        sync_method, lag_s, sync_quality, sync_check_s, n_frames, detector figures, path).
    exclusions : (subject, trial, category, reason) for the excluded trials.
    gaps : all gap rows with subject and trial columns.
    """

    p = _params(params)
    manifest_path = Path(manifest_path)
    manifest = read_manifest(manifest_path)
    root = Path(manifest.attrs["root"])
    sel = (manifest["subject"].astype(str) == subject) | (
        manifest["kind"].astype(str) == "subjects"
    )
    if not (manifest["subject"].astype(str) == subject).any():
        raise InputError(manifest_path, f"subject {subject} has no rows")
    verify_manifest(manifest[sel], root)
    out = Path(out_dir) if out_dir is not None else root / "build" / "ingest"
    inv, exc, gaps = [], [], []
    for t in p["analysed_trials"]:
        tr = ingest_trial(manifest, subject, int(t), p)
        fpath = write_ingested(out / subject / f"{subject}_TUG{int(t):02d}.h5", tr)
        row = {
            "subject": subject,
            "trial": int(t),
            "included": tr.included,
            "reason": tr.reason,
            "start_s": tr.start_s,
            "end_s": tr.end_s,
            "sync_method": tr.sync_method,
            "lag_s": tr.lag_s,
            "sync_quality": tr.sync_quality,
            "sync_check_s": tr.sync_check_s,
            "n_frames": int(tr.time_s.size),
            "path": str(fpath),
        }
        row.update({k: v for k, v in tr.diagnostics.items()})
        inv.append(row)
        if not tr.included:
            exc.append(
                {
                    "subject": subject,
                    "trial": int(t),
                    "category": tr.reason.split(":")[0],
                    "reason": tr.reason,
                }
            )
        g = tr.gaps.copy()
        g.insert(0, "trial", int(t))
        g.insert(0, "subject", subject)
        gaps.append(g)
    return (
        pd.DataFrame(inv),
        pd.DataFrame(exc, columns=["subject", "trial", "category", "reason"]),
        pd.concat(gaps, ignore_index=True),
    )


def accounting(
    exclusions_all: pd.DataFrame, n_subjects: int = 15, n_trials: int = 10
) -> pd.DataFrame:
    """The paper's trial accounting (section 3.2: 150 recorded -> 143 analysed).

    Rows: ``recorded`` (n_subjects x n_trials), one ``excluded: <category>`` row per
    exclusion category present, ``analysed`` (recorded minus all exclusions). Columns
    ``item``, ``n_trials``.
    """
    rec = int(n_subjects * n_trials)
    rows = [{"item": "recorded", "n_trials": rec}]
    if len(exclusions_all):
        cats = exclusions_all["category"].value_counts().sort_index()
        rows += [{"item": f"excluded: {c}", "n_trials": int(n)} for c, n in cats.items()]
    rows.append({"item": "analysed", "n_trials": rec - int(len(exclusions_all))})
    return pd.DataFrame(rows, columns=["item", "n_trials"])
