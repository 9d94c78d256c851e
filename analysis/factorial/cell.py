"""One cell of the factorial study: a trial simulated in memory, both estimation paths, and
summaries only (paper sec. 3.3-3.5 measures, against the generator truth).

:func:`run_cell` sets the cell's factor levels on copies of the cohort parameters
(:func:`configure`), simulates the recording with the cohort generator
(:func:`analysis.cohort.recording.simulate_recording`; nothing is written), then

* bounds the trial like the paper (sec. 3.3: the head marker's vertical velocity crossing
  +-300 mm/s, on the exact head trajectory) for the TUG, or the task window of the motion plan
  for level walking and sit-to-stand (no stool-to-stool phases there);
* fills and filters the Vicon markers as the ingest does (gaps <= 10 frames, 30 Hz
  zero-phase, :mod:`analysis.core.kinematics.filtering`), and runs the simulated IMU of the triads
  (:func:`analysis.core.estimate.flexion_from_triads`) and the measured IMUs with every
  orientation source of the design (:func:`analysis.core.estimate.flexion_from_imus`, the
  filters given the whole recording, the method the bounded trial); the IMU clock is the
  generator's true one (no synchronisation error: the study is about the method);
* keeps per estimator: zero-mean and absolute RMSE (eq. 4; the zero-mean one also with the
  flexion sign fixed to the truth's, the waveform error without the sign decision) against the
  generator's exact
  bone-embedded knee flexion (OpenSim IK is not run per cell: the generator truth is exact,
  and the IK-vs-truth difference is the compendium's stage 06), e_axis and the circumferential
  measures of sec. 3.4 (from the filtered markers, as the paper), the flexion-sign decision
  and whether it is right, and the orientation errors of the orientations the method used
  (tilt and heading, per sensor and thigh-vs-shank) against the true housing orientation.

Units in the column names (deg, s); one row per estimator (:data:`COLUMNS`).
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.cohort import world
from analysis.cohort.recording import Recording, TrialOverrides, simulate_recording
from analysis.core.circumferential import axis_error_deg, trial_circumferential
from analysis.core.estimate import flexion_from_imus, flexion_from_triads
from analysis.core.kinematics.filtering import fill_gaps, filter_markers
from analysis.core.kinematics.metrics import rmse
from analysis.core.options import MethodOptions
from analysis.core.sensors.imu import ImuSeries
from analysis.errors import AxisError, InputError
from analysis.factorial.design import FACTORS, Cell, Design, cell_seed

__all__ = ["COLUMNS", "configure", "run_cell", "orientation_errors", "trial_bounds_s"]

#: the columns of a cell's rows, with their Parquet types (str, int, float, bool)
COLUMNS: dict[str, str] = {
    "cell_index": "int",
    "block": "str",
    "replicate": "int",
    "subject": "str",
    **{f: ("str" if f in ("motion", "bias_scope") else "float") for f in FACTORS},
    "estimator": "str",
    "orientation": "str",
    "rmse0_deg": "float",
    "rmse0_fixed_deg": "float",
    "rmse_abs_deg": "float",
    "offset_deg": "float",
    "n_frames": "int",
    "duration_s": "float",
    "e_axis_deg": "float",
    "alpha_T_mean": "float",
    "alpha_T_sd": "float",
    "alpha_S_mean": "float",
    "alpha_S_sd": "float",
    "wl_thigh_actual": "float",
    "quality": "float",
    "sign_rule": "str",
    "sign_confident": "bool",
    "sign_correct": "bool",
    "tilt_thigh_rms_deg": "float",
    "tilt_shank_rms_deg": "float",
    "heading_thigh_sd_deg": "float",
    "heading_shank_sd_deg": "float",
    "rel_tilt_rms_deg": "float",
    "rel_heading_rms_deg": "float",
    "error": "str",
}

MARKER_RATE_HZ = 100.0
HEAD_BOUND_MM_S = 300.0


def configure(cell: Cell, design: Design, cohort: dict, world_params: dict):
    """Copies of the cohort's instrument and world parameters with the cell's levels and seed.

    Returns ``(params, world_params)``; both seeds are :func:`cell_seed`. Factor meanings:
    :data:`analysis.factorial.design.FACTORS`.
    """
    p, wp = copy.deepcopy(cohort), copy.deepcopy(world_params)
    p["seed"] = wp["seed"] = cell_seed(design, cell.index)
    lv = dict(cell.levels)
    st = wp["soft_tissue"]
    st["thigh"]["gain"] = float(st["thigh"].get("gain", 1.0)) * float(lv["sta_scale"])
    st["shank"]["gain"] = (
        float(st["shank"].get("gain", 1.0)) * float(lv["sta_scale"]) * float(lv["shank_sta_gain"])
    )
    if lv["thigh_ml_rot_deg"] is not None:
        st["thigh"]["ml_rot_per_flex_deg"] = float(lv["thigh_ml_rot_deg"]) / 60.0
    if lv["thigh_anterior_gain"] is not None:
        st["thigh"]["anterior_gain"] = float(lv["thigh_anterior_gain"])
    p["magfield"]["disturbance_scale"] = float(lv["mag_scale"])
    if lv["tau_acc_s"] is not None:
        p["fusion"]["options"] = {**p["fusion"]["options"], "tauAcc": float(lv["tau_acc_s"])}
    if lv["gyro_bias_sd_deg_s"] is not None:
        p["imu"]["gyro_turn_on_bias_sd_deg_s"] = float(lv["gyro_bias_sd_deg_s"])
    if lv["bias_scope"] is not None:
        p["imu"]["bias_scope"] = str(lv["bias_scope"])
    if lv["warmup_s"] is not None:
        p["imu"]["filter_warmup_s"] = float(lv["warmup_s"])
    return p, wp


def _subject_and_placement(cell: Cell, design: Design, wp: dict, world_params: dict):
    """Subject ``Y<replicate>`` of the design's cohort (world seed ``design_seed``, the same
    person in every cell), with the designed W/L, and the trial's placement with the designed
    circumferential angles."""
    subject = f"Y{cell.replicate}"
    wps = copy.deepcopy(world_params)
    wps["seed"] = design.design_seed
    spec = world.draw_subject(subject, world.world_rng(wps, subject), wps)
    lv = dict(cell.levels)
    if lv["wl_thigh"] is not None:
        spec = replace(spec, thigh_width_m=float(lv["wl_thigh"]) * spec.thigh_length_m)
    rng = world.world_rng(wp, subject, design.trial, "placement")
    plc = world.draw_placement(spec, design.trial, rng, wp)
    if lv["alpha_T_deg"] is not None:
        plc = replace(plc, thigh_circ_deg=float(lv["alpha_T_deg"]))
    if lv["alpha_S_deg"] is not None:
        plc = replace(plc, shank_circ_deg=float(lv["alpha_S_deg"]))
    return subject, spec, plc


def trial_bounds_s(rec: Recording) -> tuple[float, float]:
    """Analysed span of the trial (s, lab clock): for the TUG the paper's head-velocity bounds
    (sec. 3.3, +-300 mm/s on the exact head trajectory), else the motion's task window."""
    m = rec.motion
    if rec.kind != "tug":
        return tuple(float(v) for v in m.windows["task"])
    vz = np.gradient(m.markers_m["HEAD"][:, 2] * 1e3, m.t_s)
    up = np.flatnonzero(vz >= HEAD_BOUND_MM_S)
    down = np.flatnonzero(vz <= -HEAD_BOUND_MM_S)
    return float(m.t_s[up[0]]), float(m.t_s[down[-1]])


def _markers(rec: Recording, frames: np.ndarray) -> dict:
    pts, _ = fill_gaps(rec.points_mm, rec.labels, MARKER_RATE_HZ)
    pts = filter_markers(pts, MARKER_RATE_HZ)
    return {lab: pts[frames, i, :] for i, lab in enumerate(rec.labels)}


def orientation_errors(q_thigh, q_shank, r_thigh: Rotation, r_shank: Rotation) -> dict:
    """Orientation errors (deg) of two estimated orientations (N, 4) against the truth.

    Per sensor: the tilt error (angle between the estimated and true "up" in the sensor frame)
    RMS, and the SD of the heading error (the error rotation's twist about the vertical; the
    SD, since a 6D frame's heading is arbitrary); thigh-vs-shank: the relative error rotation
    ``E_T^-1 E_S`` (what the knee angle sees, eq. 3) split into its tilt (RMS) and its twist
    about the vertical (RMS, offset included).
    """
    out, err = {}, {}
    for seg, q, r in (("thigh", q_thigh, r_thigh), ("shank", q_shank, r_shank)):
        est = Rotation.from_quat(q, scalar_first=True)
        e = est * r.inv()
        err[seg] = e
        cos_t = np.sum(est.inv().apply([0, 0, 1]) * r.inv().apply([0, 0, 1]), axis=1)
        out[f"tilt_{seg}_rms_deg"] = _rms(np.degrees(np.arccos(np.clip(cos_t, -1, 1))))
        out[f"heading_{seg}_sd_deg"] = float(np.std(np.unwrap(_twist_rad(e))) * 180 / np.pi)
    rel = err["thigh"].inv() * err["shank"]
    z = rel.apply([0.0, 0.0, 1.0])
    out["rel_tilt_rms_deg"] = _rms(np.degrees(np.arccos(np.clip(z[:, 2], -1, 1))))
    out["rel_heading_rms_deg"] = _rms(np.degrees(_twist_rad(rel)))
    return out


def _twist_rad(r: Rotation) -> np.ndarray:
    q = r.as_quat(scalar_first=True)
    return np.angle(np.exp(2j * np.arctan2(q[:, 3], q[:, 0])))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else float("nan")


def _score(truth: np.ndarray, est: np.ndarray, result) -> dict:
    """Eq. 4 against the truth, plus the sign decision and whether it is right; and the
    zero-mean RMSE of the estimate with its sign fixed to the truth's (the waveform error
    without the sign decision: ``rmse0_fixed_deg``)."""
    m = rmse(truth, est)
    ok = np.isfinite(truth) & np.isfinite(est)
    corr = np.corrcoef(truth[ok], est[ok])[0, 1] if ok.sum() > 10 else np.nan
    fixed = m.zero_mean if corr > 0 else rmse(truth, -est).zero_mean
    return {
        "rmse0_deg": m.zero_mean,
        "rmse0_fixed_deg": fixed,
        "rmse_abs_deg": m.absolute,
        "offset_deg": m.mean_offset,
        "n_frames": m.n,
        "quality": float(result.quality),
        "sign_rule": str(result.sign_rule),
        "sign_confident": bool(result.sign_confident),
        "sign_correct": bool(corr > 0),
    }


def _simimu_row(rec, mk: dict, truth: np.ndarray) -> dict:
    s = rec.motion.side
    th = [mk[f"{s}TH{i}"] for i in (1, 2, 3)]
    sh = [mk[f"{s}SH{i}"] for i in (1, 2, 3)]
    tf = flexion_from_triads(th, sh, MARKER_RATE_HZ, MethodOptions(frame="B"), where="cell")
    row = _score(truth, tf.result.flexion_deg, tf.result)
    row["e_axis_deg"] = axis_error_deg(
        tf.result.axis_B, tf.shank.d_lab_s, mk[f"{s}KNE"], mk[f"{s}KNM"]
    )
    return row


def _imu_row(rec, orientation: str, span: tuple, t_frames: np.ndarray, truth: np.ndarray):
    t_lab = rec.truth["thigh"]["t_lab_s"]
    series = {
        plc: ImuSeries(t_lab, d["quat_wxyz"], d["gyro_rad_s"], d["acc_m_s2"], d["mag_ut"])
        for plc, d in rec.sensors.items()
    }
    fi = flexion_from_imus(
        series["thigh"],
        series["shank"],
        MethodOptions(orientation=orientation),
        span_s=span,
        where="cell",
    )
    est = np.interp(t_frames, fi.time_s, fi.result.flexion_deg, left=np.nan, right=np.nan)
    row = _score(truth, est, fi.result)
    idx = np.clip(np.searchsorted(t_lab, fi.time_s - 1e-9), 0, t_lab.size - 1)
    row.update(
        orientation_errors(
            fi.thigh.quat_wxyz,
            fi.shank.quat_wxyz,
            rec.truth["thigh"]["rot_enu"][idx],
            rec.truth["shank"]["rot_enu"][idx],
        )
    )
    return row


def _base_row(cell: Cell, subject: str, spec) -> dict:
    row = {
        c: (np.nan if t == "float" else "" if t == "str" else False if t == "bool" else -1)
        for c, t in COLUMNS.items()
    }
    row.update(cell_index=cell.index, block=cell.block, replicate=cell.replicate, subject=subject)
    for f, v in cell.levels:
        row[f] = (
            ("" if v is None else str(v))
            if COLUMNS[f] == "str"
            else (np.nan if v is None else float(v))
        )
    row["wl_thigh_actual"] = spec.thigh_width_m / spec.thigh_length_m
    return row


def _guarded(base: dict, fn, *args) -> dict:
    """Run one estimator; a failure of the method becomes the row's ``error`` (never skipped)."""
    row = dict(base)
    try:
        row.update(fn(*args))
    except (InputError, AxisError) as exc:
        row["error"] = str(exc)
    return row


def run_cell(cell: Cell, design: Design, cohort: dict, world_params: dict) -> list[dict]:
    """Simulate and evaluate one cell; returns one row (:data:`COLUMNS`) per estimator:
    the simulated IMU, then the measured IMUs with each orientation source of the design."""
    p, wp = configure(cell, design, cohort, world_params)
    subject, spec, plc = _subject_and_placement(cell, design, wp, world_params)
    overrides = TrialOverrides(spec, plc, str(cell.level("motion")), "xcorr", with_imu=True)
    rec = simulate_recording(p, wp, subject, design.trial, overrides=overrides)
    t0, t1 = trial_bounds_s(rec)
    frames = np.flatnonzero((rec.t_frames_s >= t0) & (rec.t_frames_s <= t1))
    t_frames = rec.t_frames_s[frames]
    truth = np.interp(t_frames, rec.motion.t_s, rec.motion.knee_truth_deg[:, 0])
    mk = _markers(rec, frames)
    base = _base_row(cell, subject, spec)
    base["duration_s"] = t1 - t0
    try:
        c = trial_circumferential(mk, rec.motion.side, source="cell")
        base.update({k: c[k] for k in ("alpha_T_mean", "alpha_T_sd", "alpha_S_mean", "alpha_S_sd")})
    except InputError as exc:
        base["error"] = str(exc)
    sim = _guarded({**base, "estimator": "simIMU"}, _simimu_row, rec, mk, truth)
    rows = [sim]
    for o in design.orientations_of(cell.block):
        row = _guarded(
            {**base, "estimator": "IMU", "orientation": o},
            _imu_row,
            rec,
            o,
            (t0, t1),
            t_frames,
            truth,
        )
        row["e_axis_deg"] = sim["e_axis_deg"]
        rows.append(row)
    return rows
