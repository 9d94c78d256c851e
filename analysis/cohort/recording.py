"""One recording of the synthetic cohort, in memory: world -> Vicon -> clocks -> Opal sensors.

Paper sections 3.2-3.3. :func:`simulate_recording` makes everything that the files of one
trial hold (docs/architecture.md "Data layout") plus the generator's truth about them, without
writing anything; :mod:`analysis.cohort.generate` writes the files, the factorial study
(:mod:`analysis.factorial.cell`) keeps summaries only.

Randomness (as documented in :mod:`analysis.cohort.generate`): the world's streams of
:func:`analysis.cohort.world.world_rng`; the instruments' ``SeedSequence(seed, spawn_key=
(subject index, trial + 1, 3))`` spawns four children: Vicon noise and gaps, IMU errors and
noise, clocks and trigger, and the onboard filter's warm-up noise. Fixed calibration errors of
Opal j come from ``(20000, j)``; per-session turn-on biases of Opal j of a subject from
``(20001, subject index, j)``.

The onboard filter (:mod:`analysis.cohort.fusion`) is warmed up on ``imu.filter_warmup_s``
seconds of the housing at rest in its first pose before the recording starts (the Opals run
through the whole session, and between trials the subject sits on the stool), so the filter
starts a trial with its bias and orientation estimates converged, as the onboard filter of a
sensor that has been on since the session started would.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.cohort import faults as faults_mod
from analysis.cohort import fusion, imu, magfield, vicon, world
from analysis.cohort.world import STREAMS

__all__ = [
    "PLACEMENTS",
    "PELVIS",
    "instrument_seed",
    "Recording",
    "sensor_fixed_errors",
    "session_biases",
    "sensor_errors",
    "onboard_error_p95_deg",
    "TrialOverrides",
    "simulate_recording",
]

PLACEMENTS = ("thigh", "shank")
PELVIS = ("RASI", "LASI", "RPSI", "LPSI")


def instrument_seed(seed: int, subject: str, trial: int) -> np.random.SeedSequence:
    """Instruments' seed sequence of one trial (0 = static): the world's "instruments"
    stream ``SeedSequence(seed, spawn_key=(subject index, trial + 1, 3))`` (see
    :func:`analysis.cohort.world.world_rng`)."""

    return np.random.SeedSequence(
        int(seed), spawn_key=(int(subject[1:]), int(trial) + 1, STREAMS["instruments"])
    )


@dataclass
class Recording:
    """One trial as the instruments saw it, plus the generator's truth (units in names).

    ``points_mm`` (N, M, 3) Vicon markers (NaN gaps) at ``t_frames_s`` (lab clock) with
    ``labels``; ``analog_v`` the Trigger channel; ``sensors`` {placement: file content of one
    Opal (``sensor_id``, ``time_us``, ``acc_m_s2``, ``gyro_rad_s``, ``mag_ut``,
    ``quat_wxyz``, ``rate_hz``)} before any file fault; ``truth`` {placement: ``t_lab_s``
    (physical instants of the samples) and ``rot_enu`` (true housing orientation, sensor ->
    ideal ENU, a Rotation)}; ``log`` the generator-log row. ``motion``, ``spec`` and
    ``placement`` are the world's objects.
    """

    subject: str
    trial: int
    kind: str
    spec: object
    placement: object
    motion: object
    labels: list
    points_mm: np.ndarray
    gaps: list
    t_frames_s: np.ndarray
    analog_v: np.ndarray
    trigger_s: float | None
    sensors: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)
    log: dict = field(default_factory=dict)
    annotations: list = field(default_factory=list)


def sensor_fixed_errors(params: dict, j: int) -> imu.SensorErrors:
    """Fixed calibration errors (scale, misalignment, hard iron) of Opal j of the cohort."""
    rng = np.random.default_rng(np.random.SeedSequence(int(params["seed"]), spawn_key=(20000, j)))
    return imu.draw_sensor_errors(rng, params["imu"])


def session_biases(params: dict, subject: str, j: int) -> imu.SensorErrors:
    """Turn-on biases of Opal j for one session (subject): drawn once per power-up, kept by
    every trial of the session (``imu.bias_scope: session``); see :func:`sensor_errors`."""
    ss = np.random.SeedSequence(int(params["seed"]), spawn_key=(20001, int(subject[1:]), j))
    return imu.draw_sensor_errors(np.random.default_rng(ss), params["imu"])


def sensor_errors(params: dict, subject: str, j: int, rng_i: np.random.Generator):
    """Errors of Opal j in one recording: fixed calibration errors, and the turn-on biases of
    the trial (``bias_scope: trial``) or of the session (``session``). Always draws the
    trial's errors from ``rng_i`` so the noise stream stays aligned."""
    ip = params["imu"]
    fixed = sensor_fixed_errors(params, j)
    trial_err = imu.draw_sensor_errors(rng_i, ip)
    turn_on = trial_err
    if ip.get("bias_scope", "trial") == "session":
        turn_on = session_biases(params, subject, j)
    return imu.SensorErrors(
        fixed.gyro_matrix,
        fixed.acc_matrix,
        fixed.mag_matrix,
        turn_on.gyro_bias_rad_s,
        turn_on.acc_bias_m_s2,
        fixed.mag_offset_ut,
    )


def _vicon(rec: Recording, vp: dict, ss_vicon, rng_c, sync: str) -> None:
    m = rec.motion
    t_s = np.asarray(m.t_s, dtype=float)
    rng_v = np.random.default_rng(ss_vicon)
    rec.labels = list(m.markers_m)
    rec.t_frames_s = vicon.frame_times_s(t_s, vp["rate_hz"])
    pts = vicon.sample_markers(t_s, m.markers_m, rec.t_frames_s, rec.labels)
    rec.points_mm, rec.gaps = vicon.add_noise_and_gaps(pts, rec.labels, rng_v, vp)
    lo, hi = vp["trigger_window_s"]
    trig_s = round(float(rng_c.uniform(lo, hi)) * vp["analog_rate_hz"]) / vp["analog_rate_hz"]
    rec.trigger_s = trig_s if (sync == "trigger" and rec.kind == "tug") else None
    rec.analog_v = vicon.trigger_channel(
        len(rec.t_frames_s), vp["rate_hz"], vp["analog_rate_hz"], rec.trigger_s, vp["trigger_volts"]
    )
    rec.log.update(
        vicon_frames=len(rec.t_frames_s),
        vicon_duration_s=round(float(rec.t_frames_s[-1]), 6),
        marker_gaps=len(rec.gaps),
        trigger_s="" if rec.trigger_s is None else f"{rec.trigger_s:.3f}",
    )


def _clock(rec: Recording, ip: dict, rng_c) -> dict:
    """IMU clock of the recording: lead/tail around the Vicon, drift, epoch start (sec. 3.3)."""
    vicon_end_s = float(rec.t_frames_s[-1])
    lead = float(rng_c.uniform(*ip["lead_s"]))
    tail = float(rng_c.uniform(*ip["tail_s"]))
    drift = float(rng_c.normal(0.0, ip["drift_ppm_sd"]))
    si = int(rec.subject[1:])
    start_us = int(
        (
            ip["session_epoch_s"]
            + (si - 1) * ip["session_spacing_s"]
            + rec.trial * ip["trial_spacing_s"]
        )
        * 1_000_000
        + int(rng_c.integers(0, 30_000_000))
    )
    rate = float(ip["rate_hz"])
    n_imu = int(np.ceil((lead + vicon_end_s + tail) * rate))
    t_imu = imu.sample_times_s(-lead, n_imu, rate, drift)
    time_us = (start_us + np.round(np.arange(n_imu) * 1e6 / rate)).astype(np.uint64)
    scale = 1.0 + drift * 1e-6
    rec.log.update(
        imu_first_time_us=start_us,
        imu_time_at_vicon_start_us=f"{start_us + lead * scale * 1e6:.1f}",
        lead_s=f"{lead:.6f}",
        tail_s=f"{tail:.6f}",
        drift_ppm=f"{drift:.3f}",
    )
    return {
        "lead": lead,
        "scale": scale,
        "start_us": start_us,
        "rate": rate,
        "t_imu": t_imu,
        "time_us": time_us,
        "n_imu": n_imu,
    }


def _room(rec: Recording, params: dict) -> magfield.RoomField:
    """Room field with the dipoles placed relative to the stool (seat = pelvis at the start)."""
    m = rec.motion
    pel = [np.asarray(m.markers_m[k])[0] for k in PELVIS if k in m.markers_m]
    seat = np.mean(pel, axis=0) if pel else np.asarray(m.housing_origin_m["thigh"])[0]
    return magfield.build_room(params["magfield"], seat[:2])


def _warmup(raw: dict, err, ip: dict, rate: float, rng_pre, fault, plc: str) -> dict | None:
    """Raw samples of the housing at rest in its first pose for ``filter_warmup_s`` before the
    recording (fed to the filter, never written): gyroscope 0, accelerometer and magnetometer
    the first sample's true values, plus the recording's sensor errors and noise. A
    magnetised object (fault) is already there; a knock happens later, inside the trial."""
    n = int(round(float(ip.get("filter_warmup_s", 0.0)) * rate))
    if n <= 0:
        return None
    still = {
        "gyro_rad_s": np.zeros((n, 3)),
        "acc_m_s2": np.repeat(raw["acc_m_s2"][:1], n, axis=0),
        "mag_ut": np.repeat(raw["mag_ut"][:1], n, axis=0),
    }
    meas = imu.add_sensor_errors(still, err, rate, ip, rng_pre)
    t_pre = (np.arange(n) - n) / rate  # before the recording's first sample
    meas = faults_mod.apply_physical_fault(fault, plc, t_pre, meas, np.inf, rate)
    return imu.saturate_and_quantise(meas, ip)


def _sensor(rec, params, j, plc, clk, room, rngs, fault) -> None:
    """Simulate Opal j on housing ``plc``: raw physics, errors, fault, onboard filter;
    ``rngs`` the sensors' error stream and their warm-up stream."""
    rng_i, rng_pre = rngs
    ip, m = params["imu"], rec.motion
    t_s, fs, t_imu, rate = np.asarray(m.t_s, dtype=float), float(m.fs_hz), clk["t_imu"], clk["rate"]
    tt, rot, org = imu.extend_pose(
        t_s, m.housing_R[plc], m.housing_origin_m[plc], t_imu[0] - 0.05, t_imu[-1] + 0.05, fs
    )
    raw = imu.simulate_raw(tt, rot, org, fs, t_imu, room.along_path, ip["antialias_cutoff_hz"])
    err = sensor_errors(params, rec.subject, j, rng_i)
    meas = imu.add_sensor_errors(raw, err, rate, ip, rng_i)
    vicon_end_s = float(rec.t_frames_s[-1])
    meas = faults_mod.apply_physical_fault(
        fault, plc, t_imu, meas, (fault or {}).get("frac", 0) * vicon_end_s, rate
    )
    meas = imu.saturate_and_quantise(meas, ip)
    pre = _warmup(raw, err, ip, rate, rng_pre, fault, plc)
    est = fusion.onboard_orientation(
        meas["gyro_rad_s"],
        meas["acc_m_s2"],
        meas["mag_ut"],
        rate,
        params["fusion"]["options"],
        warmup=pre,
    )
    idx = np.clip(np.round((t_imu - tt[0]) * fs).astype(int), 0, len(tt) - 1)
    lab_to_enu = Rotation.from_euler("z", 90.0 - params["magfield"]["north_heading_deg"], True)
    rec.truth[plc] = {"t_lab_s": t_imu, "rot_enu": lab_to_enu * rot[idx]}
    rec.log[f"onboard_err_{plc}_p95_deg"] = onboard_error_p95_deg(
        est["quat_wxyz"], tt, rot, t_imu, vicon_end_s, params["magfield"]["north_heading_deg"]
    )
    rec.sensors[plc] = {
        "sensor_id": str(ip["sensor_ids"][j]),
        "time_us": clk["time_us"],
        "acc_m_s2": meas["acc_m_s2"],
        "gyro_rad_s": meas["gyro_rad_s"],
        "mag_ut": meas["mag_ut"],
        "quat_wxyz": est["quat_wxyz"],
        "rate_hz": rate,
    }


def onboard_error_p95_deg(quat_wxyz, t_pose_s, rot, t_imu_s, vicon_end_s, north_deg) -> str:
    """95th percentile (deg) over the Vicon span of the angle between the onboard estimate and
    the true housing orientation mapped into the ideal ENU frame (north = +Y). Generator
    diagnostic for the log only."""
    sel = (t_imu_s >= 0) & (t_imu_s <= vicon_end_s)
    idx = np.clip(
        np.round(
            (t_imu_s[sel] - t_pose_s[0]) * (len(t_pose_s) - 1) / (t_pose_s[-1] - t_pose_s[0])
        ).astype(int),
        0,
        len(t_pose_s) - 1,
    )
    lab_to_enu = Rotation.from_euler("z", 90.0 - north_deg, degrees=True)
    est = Rotation.from_quat(quat_wxyz[sel], scalar_first=True)
    err = np.rad2deg((est * (lab_to_enu * rot[idx]).inv()).magnitude())
    return f"{np.percentile(err, 95):.2f}"


@dataclass(frozen=True)
class TrialOverrides:
    """What :func:`simulate_recording` uses instead of its defaults (the factorial design sets
    them): ``spec`` / ``placement`` a subject or a placement instead of the drawn ones;
    ``kind`` the motion (default "static" for trial 0, "tug" otherwise); ``sync`` "trigger" /
    "xcorr" (default from ``vicon.trigger_subjects``); ``with_imu`` simulate the Opals
    (default: TUG trials, and the static trial when ``imu.static_recording`` is true)."""

    spec: object = None
    placement: object = None
    kind: str | None = None
    sync: str | None = None
    with_imu: bool | None = None


def simulate_recording(
    params: dict,
    world_params: dict,
    subject: str,
    trial: int,
    *,
    fault: dict | None = None,
    overrides: TrialOverrides = TrialOverrides(),
) -> Recording:
    """Simulate one trial (0 = static) in memory (paper sec. 3.2-3.3): world, Vicon, clocks,
    the two Opals with their onboard orientation, and the generator's truth.

    ``params`` / ``world_params``: params/cohort.yaml and its world file (the world's seed
    replaced by ``params["seed"]``). ``fault``: the trial's injected fault (None: clean).
    ``overrides`` (:class:`TrialOverrides`): subject, placement, motion, clock pairing and
    whether to simulate the Opals. The random streams do not depend on these overrides.
    """
    o = overrides
    spec, placement, kind, sync, with_imu = o.spec, o.placement, o.kind, o.sync, o.with_imu
    wp = world_params
    vp, ip = params["vicon"], params["imu"]
    kind = kind or ("static" if trial == 0 else "tug")
    if spec is None:
        spec = world.draw_subject(subject, world.world_rng(wp, subject), wp)
    sync = sync or ("trigger" if subject in vp["trigger_subjects"] else "xcorr")
    ss_vicon, ss_imu, ss_clock, ss_pre = instrument_seed(params["seed"], subject, trial).spawn(4)
    if placement is None:
        placement = world.draw_placement(
            spec, trial, world.world_rng(wp, subject, trial, "placement"), wp
        )
    rng_m = world.world_rng(wp, subject, trial, "motion")
    motion = world.simulate_trial(spec, placement, trial, rng_m, wp, kind=kind)
    rec = Recording(
        subject,
        int(trial),
        kind,
        spec,
        placement,
        motion,
        [],
        np.zeros((0, 0, 3)),
        [],
        np.zeros(0),
        np.zeros(0),
        None,
    )
    rec.log.update(subject=subject, trial=trial, kind=kind, sync=sync)
    rng_c = np.random.default_rng(ss_clock)
    _vicon(rec, vp, ss_vicon, rng_c, sync)
    if with_imu is None:
        with_imu = kind != "static" or bool(ip.get("static_recording", False))
    if not with_imu:
        return rec
    clk = _clock(rec, ip, rng_c)
    room = _room(rec, params)
    rngs = np.random.default_rng(ss_imu), np.random.default_rng(ss_pre)
    for j, plc in enumerate(PLACEMENTS):
        _sensor(rec, params, j, plc, clk, room, rngs, fault)
    if rec.trigger_s is not None:
        trig_us = int(round(clk["start_us"] + (rec.trigger_s + clk["lead"]) * clk["scale"] * 1e6))
        rec.annotations.append((trig_us, int(ip["sensor_ids"][0]), "Trigger"))
        rec.log["trigger_time_us"] = trig_us
    rec.log.update(
        imu_samples=clk["n_imu"],
        fault_category=(fault or {}).get("category", ""),
        fault_kind=(fault or {}).get("kind", ""),
        fault_detail=faults_mod.describe(fault),
    )
    return rec
