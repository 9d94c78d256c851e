"""Tests of the ingest stage: filtering, gap filling, trial bounds, fault detectors, the tidy
per-trial file, accounting and (with the project's file writers) a whole synthetic trial."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.filtering import (
    butter_zero_phase_sos,
    fill_gaps,
    filter_markers,
    zero_phase_response,
)
from analysis.core.kinematics.rotations import body_angular_velocity
from analysis.ingest.detectors import (
    DEFAULT_PARAMS,
    G_M_S2,
    coverage_problem,
    hinge_axis_drift,
    mounting_from_rates,
    quat_gyro_inconsistency,
    tilt_inconsistency,
    timestamp_problem,
    triad_reference_check,
    trial_bounds,
)
from analysis.ingest.store import IngestedTrial, read_ingested, write_ingested
from analysis.ingest.trial import _params, accounting, ingest_subject, ingest_trial

P = DEFAULT_PARAMS


# ----------------------------------------------------------------------------- filter


@pytest.mark.parametrize("rate", [100.0, 250.0])
def test_filter_minus_3db_at_30hz_and_sixth_order_rolloff(rate):
    sos = butter_zero_phase_sos(30.0, rate, order=3)
    g = zero_phase_response(sos, np.array([5.0, 30.0, 40.0]), rate)
    assert 20 * np.log10(g[1]) == pytest.approx(-3.0103, abs=0.01)
    assert g[0] > 0.999  # pass band flat
    # effective 6th order: |H|^2 of a 3rd-order Butterworth; check against the analog formula
    # on the pre-warped frequency axis, with the corrected cutoff
    w = np.tan(np.pi * np.array([40.0]) / rate)
    wc = np.tan(np.pi * 30.0 / rate) / (np.sqrt(2) - 1) ** (1 / 6)
    assert g[2] == pytest.approx(1 / np.sqrt(1 + (w[0] / wc) ** 6) ** 2, rel=1e-6)
    # uncorrected design is -6 dB at 30 Hz (what a naive filtfilt gives)
    g_naive = zero_phase_response(butter_zero_phase_sos(30.0, rate, 3, False), [30.0], rate)
    assert 20 * np.log10(g_naive[0]) == pytest.approx(-6.02, abs=0.02)


def test_filter_zero_phase_lag_and_amplitude_on_sinusoid():
    rate, f = 100.0, 10.0
    t = np.arange(2000) / rate
    x = np.sin(2 * np.pi * f * t)
    pts = np.stack([x, 2 * x, -x], axis=1)[:, None, :] * 100.0
    y = filter_markers(pts, rate)[:, 0, 0] / 100.0
    mid = slice(200, 1800)
    gain = zero_phase_response(butter_zero_phase_sos(30.0, rate), [f], rate)[0]
    # no phase lag: the filtered signal is the input scaled by the gain
    np.testing.assert_allclose(y[mid], gain * x[mid], atol=1e-6)
    lag = np.angle(np.sum(y[mid] * np.exp(-2j * np.pi * f * t[mid])))
    assert abs(lag - np.angle(np.sum(x[mid] * np.exp(-2j * np.pi * f * t[mid])))) < 1e-4


def test_filter_runs_separately_no_nan_propagation_and_short_runs():
    rng = np.random.default_rng(0)
    n = 400
    pts = np.cumsum(rng.normal(size=(n, 2, 3)), axis=0)
    pts[100:150, 0, :] = np.nan
    pts[300, 0, 1] = np.nan  # one coordinate missing = marker missing
    pts[10:12, 1, :] = np.nan
    pts[0:2, 1, :] = np.nan  # leaves ... a 8-sample run 2..9 shorter than the padding
    y = filter_markers(pts, 100.0)
    miss = np.isnan(pts).any(axis=2)
    assert np.array_equal(np.isnan(y).any(axis=2), miss)
    assert np.isnan(y[300, 0]).all()
    # each run equals filtering that run alone
    sos = butter_zero_phase_sos(30.0, 100.0)
    from scipy.signal import sosfiltfilt

    np.testing.assert_allclose(y[150:300, 0], sosfiltfilt(sos, pts[150:300, 0], axis=0), atol=1e-9)
    assert np.isfinite(y[2:10, 1]).all()


# ----------------------------------------------------------------------------- gaps


def test_gap_fill_short_accurate_long_left_and_recorded():
    rate = 100.0
    t = np.arange(600) / rate
    truth = np.stack(
        [1000 * np.sin(2 * np.pi * 0.5 * t), 300 * np.cos(2 * np.pi * 0.8 * t), 900 + 50 * t],
        axis=1,
    )
    pts = np.stack([truth, truth + 10.0], axis=1)
    pts[100:108, 0] = np.nan  # 8 frames: filled
    pts[200:210, 0] = np.nan  # 10 frames: filled (<= max)
    pts[300:340, 0] = np.nan  # 40 frames: left
    pts[0:5, 1] = np.nan  # at the start: left (no extrapolation)
    for method in ("cubic", "pchip"):
        out, gaps = fill_gaps(pts, ["A", "B"], rate, max_gap_frames=10, method=method)
        err = np.abs(out[100:108, 0] - truth[100:108]).max()
        assert err < (0.05 if method == "cubic" else 2.0), (method, err)
        assert np.isfinite(out[200:210, 0]).all()
        assert np.isnan(out[300:340, 0]).all() and np.isnan(out[0:5, 1]).all()
        assert np.array_equal(out[~np.isnan(pts)], pts[~np.isnan(pts)])
    assert list(gaps["label"]) == ["A", "A", "A", "B"]
    assert list(gaps["start_frame"]) == [100, 200, 300, 0]
    assert list(gaps["length_frames"]) == [8, 10, 40, 5]
    assert list(gaps["filled"]) == [True, True, False, False]
    assert gaps["note"].iloc[2].startswith("longer") and gaps["note"].iloc[3] == "at recording edge"


# ----------------------------------------------------------------------------- bounds


def test_trial_bounds_known_crossings():
    rate = 100.0
    t = np.arange(1500) / rate
    # head height: sit 1.0 s, rise with peak velocity 600 mm/s, walk, sit down at ~11 s
    z = 1200 + 250 * (np.tanh((t - 1.5) / 0.2) - np.tanh((t - 11.0) / 0.2)) / 2
    z = z + 10 * np.sin(2 * np.pi * 2 * t) * ((t > 2.5) & (t < 10))  # gait bob, < 300 mm/s
    v = 250 / 2 / 0.2  # peak |dz/dt| = 625 mm/s at t = 1.5 and 11.0
    # analytic crossing: 625 sech^2((t - 1.5)/0.2) = 300
    dt = 0.2 * np.arccosh(np.sqrt(v / 300.0))
    start, end, why = trial_bounds(z, rate)
    assert why == ""
    assert start == pytest.approx(1.5 - dt, abs=2e-3)
    assert end == pytest.approx(11.0 + dt, abs=2e-3)
    # never crossing
    _, _, why = trial_bounds(np.full(500, 1200.0), rate)
    assert why.startswith("trial bounds:") and "+300" in why
    _, _, why = trial_bounds(np.full(500, np.nan), rate)
    assert why == "trial bounds: head marker missing"


# ----------------------------------------------------------------------------- detectors


def _leg(rate=128.0, dur=14.0, seed=0):
    """Clean synthetic thigh+shank Opal-like data: still 2 s, walking/turning, still 2 s.

    The knee is a hinge about the segments' y axis; sensors are mounted with constant
    rotations; gyro = exact body rate of the orientation; acc = gravity (+ motion noise).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(dur * rate)) / rate
    move = np.clip((t - 2) / 0.5, 0, 1) * np.clip((dur - 2 - t) / 0.5, 0, 1)
    hip = np.radians(25) * np.sin(2 * np.pi * 0.9 * t) * move
    knee = np.radians(30) * (1 - np.cos(2 * np.pi * 0.9 * t - 0.8)) * move
    yaw = np.pi * np.clip((t - 6) / 2, 0, 1)  # a 180 deg turn
    r_thigh = Rotation.from_euler("ZY", np.stack([yaw, hip], 1))
    r_shank = r_thigh * Rotation.from_euler("Y", -knee[:, None])
    m_t = Rotation.from_rotvec([0.3, -0.2, 1.0])
    m_s = Rotation.from_rotvec([-0.1, 0.4, -2.0])
    out = {}
    for seg, r in (("thigh", r_thigh * m_t), ("shank", r_shank * m_s)):
        q = r.as_quat(scalar_first=True)
        gyro = body_angular_velocity(r.as_matrix(), rate)
        up = r.inv().apply([0.0, 0.0, G_M_S2])
        acc = up + rng.normal(0, 0.05, up.shape) + move[:, None] * rng.normal(0, 2.0, up.shape)
        out[seg] = {"t": t, "quat": q, "gyro": gyro, "acc": acc}
    return out


def test_detectors_silent_on_clean_data():
    leg = _leg()
    for seg in ("thigh", "shank"):
        d = leg[seg]
        why, worst = tilt_inconsistency(d["quat"], d["acc"], d["gyro"], 128.0, P)
        assert why == "" and worst < 1.0
        why, worst = quat_gyro_inconsistency(d["quat"], d["gyro"], 128.0, P)
        assert why == "" and worst < 0.01
    th, sh = leg["thigh"], leg["shank"]
    why, worst = hinge_axis_drift(th["quat"], th["gyro"], sh["quat"], sh["gyro"], 128.0, P)
    assert why == "" and worst < 5.0


def test_tilt_detector_fires_on_tilt_drift():
    d = _leg()["shank"]
    t = d["t"]
    drift = Rotation.from_rotvec(np.radians(25) * (t / t[-1])[:, None] * np.array([1.0, 0, 0]))
    q_bad = (drift * Rotation.from_quat(d["quat"], scalar_first=True)).as_quat(scalar_first=True)
    why, worst = tilt_inconsistency(q_bad, d["acc"], d["gyro"], 128.0, P)
    assert why.startswith("diverging orientation:") and worst > 20


def test_quat_gyro_detector_fires_on_disagreement():
    d = _leg()["thigh"]
    g_bad = d["gyro"].copy()
    g_bad[800:1200] += np.array([0.0, 0.5, 0.2])  # 3 s of a gyro the filter did not follow
    why, worst = quat_gyro_inconsistency(d["quat"], g_bad, 128.0, P)
    assert why.startswith("diverging orientation:") and worst > 0.5


def test_hinge_axis_diagnostic_fires_on_relative_heading_drift():
    leg = _leg()
    th, sh = leg["thigh"], leg["shank"]
    t = sh["t"]
    psi = np.radians(70) * np.clip((t - 3) / 8, 0, 1)
    r_bad = Rotation.from_euler("Z", psi[:, None]) * Rotation.from_quat(
        sh["quat"], scalar_first=True
    )
    why, worst = hinge_axis_drift(
        th["quat"], th["gyro"], r_bad.as_quat(scalar_first=True), sh["gyro"], 128.0, P
    )
    assert why.startswith("diverging orientation:") and worst > 40


def _reference(rate=100.0, dur=14.0):
    """Triad frames, simulated-IMU rates and a consistent onboard IMU for thigh and shank."""
    t = np.arange(int(dur * rate)) / rate
    poses, _ = _poses(t, dur)
    e0 = Rotation.from_euler("ZX", [1.1, 0.02])  # lab -> Earth (arbitrary heading)
    mounts = {
        "thigh": Rotation.from_rotvec([0.3, -0.2, 1.0]),
        "shank": Rotation.from_rotvec([-0.1, 0.4, -2.0]),
    }
    out = {}
    for seg, (r_tri, _pos) in poses.items():
        a = mounts[seg].inv()  # triad -> sensor coordinates
        r_imu = e0 * r_tri * a.inv()  # sensor -> Earth
        w_tri = body_angular_velocity(r_tri.as_matrix(), rate)
        out[seg] = {
            "quat_wxyz": r_imu.as_quat(scalar_first=True),
            "gyro_rad_s": a.apply(w_tri),
            "d_lab_tri": r_tri.as_matrix(),
            "omega_tri_rad_s": w_tri,
            "t": t,
        }
    return out


def test_triad_reference_check_clean_and_faults():
    ref = _reference()
    why, figs = triad_reference_check(ref, P)
    assert why == ""
    assert figs["ref_drift_thigh_deg"] < 0.1 and figs["ref_drift_shank_deg"] < 0.1
    assert figs["ref_relative_deg"] < 0.1
    # the recovered mounting is the true one
    a = mounting_from_rates(ref["thigh"]["omega_tri_rad_s"], ref["thigh"]["gyro_rad_s"])
    a_true = Rotation.from_rotvec([0.3, -0.2, 1.0]).inv().as_matrix()
    np.testing.assert_allclose(a, a_true, atol=1e-6)
    # a constant heading offset of one filter (magnetised sensor): relative check fires
    bad = {k: dict(v) for k, v in ref.items()}
    r = Rotation.from_quat(ref["shank"]["quat_wxyz"], scalar_first=True)
    bad["shank"]["quat_wxyz"] = (Rotation.from_euler("Z", 2.5) * r).as_quat(scalar_first=True)
    why, figs = triad_reference_check(bad, P)
    assert why.startswith("diverging orientation:") and "disagree" in why
    assert figs["ref_relative_deg"] == pytest.approx(np.degrees(2.5), abs=0.5)
    assert figs["ref_drift_shank_deg"] < 0.1  # a constant offset is not a drift
    # a growing error (gyro-bias step after a knock): drift check fires
    t = ref["thigh"]["t"]
    ramp = Rotation.from_rotvec(
        np.radians(6.0) * np.clip(t - 7, 0, None)[:, None] * [0.3, 0.2, 0.93]
    )
    r = Rotation.from_quat(ref["thigh"]["quat_wxyz"], scalar_first=True)
    bad = {k: dict(v) for k, v in ref.items()}
    bad["thigh"]["quat_wxyz"] = (ramp * r).as_quat(scalar_first=True)
    why, figs = triad_reference_check(bad, P)
    assert why.startswith("diverging orientation: thigh onboard orientation drifts"), why
    assert figs["ref_drift_thigh_deg"] > 25


def test_timestamp_and_coverage_detectors():
    t_us = 1_700_000_000_000_000 + np.round(np.arange(1000) / 128 * 1e6).astype(np.int64)
    a = np.zeros((1000, 3))
    assert timestamp_problem(t_us, [a], "Right Thigh") == ""
    bad = t_us.copy()
    bad[500] = bad[499]
    assert "not strictly increasing" in timestamp_problem(bad, [a], "Right Thigh")
    a2 = a.copy()
    a2[10, 1] = np.nan
    assert "NaN samples" in timestamp_problem(t_us, [a2], "Right Thigh")
    tv = np.arange(1000) / 128.0
    assert coverage_problem(tv, 0.5, 7.0, "thigh", P) == ""
    why = coverage_problem(tv, 0.5, 9.0, "thigh", P)
    assert why.startswith("incomplete IMU data:") and "covers" in why
    tdrop = np.concatenate([tv[:400], tv[700:]])  # 2.3 s wireless dropout
    why = coverage_problem(tdrop, 0.5, 7.0, "thigh", P)
    assert "dropout of 2.35 s" in why
    # a dropout outside the bounded trial does not matter
    assert coverage_problem(tdrop, 5.6, 7.0, "thigh", P) == ""


def test_unknown_param_is_input_error():
    from analysis.errors import InputError

    with pytest.raises(InputError, match="unknown ingest parameter"):
        _params({"lowpas_hz": 30})


# ----------------------------------------------------------------------------- file, accounting


def _trial():
    rng = np.random.default_rng(1)
    n = 50
    gaps = pd.DataFrame(
        {
            "label": ["HEAD"],
            "start_frame": [3],
            "length_frames": [4],
            "start_s": [0.03],
            "length_s": [0.04],
            "filled": [True],
            "note": [""],
        }
    )
    imu = {
        seg: {
            "time_s": np.arange(64) / 128.0,
            "quat_wxyz": np.tile([1.0, 0, 0, 0], (64, 1)),
            "gyro_rad_s": rng.normal(size=(64, 3)),
            "acc_m_s2": rng.normal(size=(64, 3)),
            "mag_ut": rng.normal(size=(64, 3)),
        }
        for seg in ("thigh", "shank")
    }
    return IngestedTrial(
        subject="Y3",
        trial=6,
        time_s=np.arange(n) / 100.0,
        labels=["HEAD", "RKNE"],
        markers_mm=rng.normal(size=(n, 2, 3)),
        imu=imu,
        start_s=0.0,
        end_s=0.49,
        sync_method="xcorr",
        lag_s=1_700_000_001.25,
        sync_quality=0.97,
        included=True,
        gaps=gaps,
    )


def test_write_read_roundtrip_deterministic(tmp_path):
    tr = _trial()
    p1 = write_ingested(tmp_path / "a" / "Y3_TUG06.h5", tr)
    p2 = write_ingested(tmp_path / "b" / "Y3_TUG06.h5", tr)
    assert p1.read_bytes() == p2.read_bytes()
    back = read_ingested(p1)
    assert back.subject == "Y3" and back.trial == 6 and back.included
    assert back.labels == ["HEAD", "RKNE"] and back.lag_s == tr.lag_s
    np.testing.assert_array_equal(back.markers_mm, tr.markers_mm)
    np.testing.assert_array_equal(back.imu["shank"]["gyro_rad_s"], tr.imu["shank"]["gyro_rad_s"])
    assert back.gaps.to_dict("list") == tr.gaps.to_dict("list")


def test_accounting_150_to_143():
    exc = pd.DataFrame(
        {
            "subject": ["Y1", "Y2", "Y3", "Y4", "Y5", "Y6", "Y7"],
            "trial": [6, 7, 8, 9, 10, 11, 12],
            "category": ["missing IMU data"] * 2
            + ["incomplete IMU data"] * 2
            + ["diverging orientation"] * 3,
            "reason": ["x"] * 7,
        }
    )
    acc = accounting(exc)
    d = dict(zip(acc["item"], acc["n_trials"], strict=True))
    assert d["recorded"] == 150 and d["analysed"] == 143
    assert d["excluded: diverging orientation"] == 3
    assert d["excluded: missing IMU data"] + d["excluded: incomplete IMU data"] == 4


# ----------------------------------------------------------------------------- whole trial

EPOCH0_US = 1_700_000_000_000_000
TRIAD_OFFSETS_MM = np.array([[-20.0, -15.0, 0.0], [20.0, -15.0, 0.0], [0.0, 25.0, 0.0]])


def _poses(t, dur):
    """Thigh/shank sensor orientations and positions (mm) of a sit-walk-turn-walk-sit leg."""
    move = np.clip((t - 2) / 0.5, 0, 1) * np.clip((dur - 2 - t) / 0.5, 0, 1)
    hip = np.radians(25) * np.sin(2 * np.pi * 0.9 * t) * move
    knee = np.radians(30) * (1 - np.cos(2 * np.pi * 0.9 * t - 0.8)) * move
    yaw = np.pi * np.clip((t - 6) / 2, 0, 1)
    r_thigh = Rotation.from_euler("ZY", np.stack([yaw, hip], 1))
    r_shank = r_thigh * Rotation.from_euler("Y", -knee[:, None])
    pos_t = np.stack([300 * t, np.zeros_like(t), np.full_like(t, 700.0)], 1)
    pos_s = pos_t + r_thigh.apply([0.0, 0.0, -400.0])
    return {"thigh": (r_thigh, pos_t), "shank": (r_shank, pos_s)}, move


def make_trial(tmp_path, *, trigger=True, fault=None, lead_s=2.3456, dur=14.0):
    """Write one synthetic trial (C3D + Opal + subjects.csv) and return the manifest frame."""
    from analysis.io.c3d import write_c3d
    from analysis.io.opal import write_opal

    rate_v, rate_i = 100.0, 128.0
    tv = np.arange(int(dur * rate_v)) / rate_v
    poses_v, move = _poses(tv, dur)
    labels, pts = [], []
    for seg, pre in (("thigh", "RTH"), ("shank", "RSH")):
        r, o = poses_v[seg]
        for i in range(3):
            labels.append(f"{pre}{i + 1}")
            pts.append(o + r.apply(TRIAD_OFFSETS_MM[i]))
    head = 1200 + 250 * (np.tanh((tv - 1.5) / 0.2) - np.tanh((tv - dur + 1.5) / 0.2)) / 2
    labels.append("HEAD")
    pts.append(np.stack([300 * tv, np.zeros_like(tv), head], 1))
    labels.append("RKNE")
    pts.append(poses_v["shank"][1] + np.array([0.0, -50.0, 0.0]))
    pts = np.stack(pts, axis=1)
    pts[400:405, labels.index("RKNE")] = np.nan  # short gap: filled
    pts[600:660, labels.index("RKNE")] = np.nan  # long gap: kept
    trig_s = 0.731
    trig = np.zeros(len(tv) * 10)
    if trigger:
        trig[int(np.ceil(trig_s * 1000)) :] = 5.0
    c3d = write_c3d(tmp_path / "S_TUG06.c3d", labels, pts, rate_v, {"Trigger": trig}, 1000.0)
    # IMU: starts lead_s before the Vicon zero, lasts 3 s longer than the Vicon trial
    ti = np.arange(int((dur + lead_s + 3.0) * rate_i)) / rate_i - lead_s  # Vicon clock
    poses_i, _ = _poses(np.clip(ti, 0, dur), dur)
    mount = {
        "thigh": Rotation.from_rotvec([0.3, -0.2, 1.0]),
        "shank": Rotation.from_rotvec([-0.1, 0.4, -2.0]),
    }
    rng = np.random.default_rng(5)
    sensors = {}
    for k, seg in enumerate(("thigh", "shank")):
        r = poses_i[seg][0] * mount[seg]
        q = r.as_quat(scalar_first=True)
        gyro = body_angular_velocity(r.as_matrix(), rate_i) + rng.normal(0, 0.005, (len(ti), 3))
        acc = r.inv().apply([0.0, 0.0, G_M_S2]) + rng.normal(0, 0.05, (len(ti), 3))
        mag = r.inv().apply([0.0, 20.0, -40.0])
        t_us = EPOCH0_US + np.round((ti + lead_s) * 1e6).astype(np.int64)
        if fault == "heading" and seg == "shank":
            psi = np.radians(80) * np.clip((ti - 4) / 6, 0, 1)
            q = (Rotation.from_euler("Z", psi[:, None]) * r).as_quat(scalar_first=True)
        if fault == "stops" and seg == "thigh":
            keep = ti < 8.0
            t_us, q, gyro, acc, mag = t_us[keep], q[keep], gyro[keep], acc[keep], mag[keep]
        sensors[f"Right {seg.capitalize()}"] = dict(
            sensor_id=str(1000 + k),
            time_us=t_us.astype(np.uint64),
            quat_wxyz=q,
            gyro_rad_s=gyro,
            acc_m_s2=acc,
            mag_ut=mag,
            rate_hz=rate_i,
        )
    if fault == "no_shank":
        sensors.pop("Right Shank")
    ann = [(EPOCH0_US + int(round((trig_s + lead_s) * 1e6)), 1000, "Trigger")] if trigger else []
    opal = write_opal(tmp_path / "S_TUG06_opal.h5", sensors, ann)
    subj = tmp_path / "subjects.csv"
    subj.write_text(
        "subject,sex,age_yr,height_m,mass_kg,thigh_length_m,shank_length_m,thigh_width_m,side,"
        "sync,imu_thigh_label,imu_shank_label\n"
        f"Y1,F,25,1.7,60,0.4,0.4,0.15,R,{'trigger' if trigger else 'xcorr'},Right Thigh,Right Shank\n"
    )
    rows = [
        {"path": str(subj), "subject": "", "trial": "", "kind": "subjects"},
        {"path": str(c3d), "subject": "Y1", "trial": 6, "kind": "markers_c3d"},
    ]
    if fault != "file_absent":
        rows.append({"path": str(opal), "subject": "Y1", "trial": 6, "kind": "imu_h5"})
    return pd.DataFrame(rows), EPOCH0_US / 1e6 + lead_s


@pytest.mark.parametrize("trigger", [True, False])
def test_ingest_trial_clean_synthetic(tmp_path, trigger):
    man, offset_true = make_trial(tmp_path, trigger=trigger)
    tr = ingest_trial(man, "Y1", 6)
    assert tr.included, tr.diagnostics["all_reasons"]
    assert tr.reason == ""
    assert tr.sync_method == ("trigger" if trigger else "xcorr")
    if trigger:
        # half-step interpolation of a one-sample 0 -> 5 V step: within half an analog sample
        assert abs(tr.lag_s - offset_true) <= 0.5e-3 + 1e-6  # float64 at 1.7e9 s: 0.24 us
        assert abs(tr.sync_check_s) < 5e-3  # trigger vs xcorr agree
    else:
        assert abs(tr.lag_s - offset_true) < 3e-3  # sub-sample at 100 Hz
    assert tr.sync_quality > 0.95
    # bounds by the head velocity: analytic crossings of the tanh rise and fall
    dt = 0.2 * np.arccosh(np.sqrt(625.0 / 300.0))
    assert tr.start_s == pytest.approx(1.5 - dt, abs=0.01)
    assert tr.end_s == pytest.approx(12.5 + dt, abs=0.01)
    assert tr.time_s[0] >= tr.start_s and tr.time_s[-1] <= tr.end_s
    # IMU on the Vicon clock covers the bounded trial
    for seg in ("thigh", "shank"):
        t = tr.imu[seg]["time_s"]
        assert t[0] <= tr.start_s and t[-1] >= tr.end_s
    g = tr.gaps[tr.gaps["label"] == "RKNE"]
    assert list(g["length_frames"]) == [5, 60] and list(g["filled"]) == [True, False]


@pytest.mark.parametrize(
    "fault, category",
    [
        ("file_absent", "missing IMU data"),
        ("no_shank", "missing IMU data"),
        ("stops", "incomplete IMU data"),
        ("heading", "diverging orientation"),
    ],
)
def test_ingest_trial_detects_injected_faults(tmp_path, fault, category):
    man, _ = make_trial(tmp_path, trigger=False, fault=fault)
    tr = ingest_trial(man, "Y1", 6)
    assert not tr.included
    assert tr.reason.startswith(category + ":"), tr.reason
    assert tr.markers_mm.shape[0] == tr.time_s.size > 0  # markers kept for the sim-IMU path


def test_ingest_subject_manifest_mismatch_one_line_error(tmp_path):
    from analysis.errors import InputError
    from analysis.io.manifest import build_manifest, write_manifest

    data = tmp_path / "data"
    data.mkdir()
    man, _ = make_trial(data, trigger=True)
    rows = [dict(r) for r in man.to_dict("records")]
    for r in rows:
        r["trial"] = None if r["trial"] == "" else r["trial"]
    mpath = write_manifest(build_manifest(rows, tmp_path), tmp_path / "data-manifest.csv")
    inv, exc, gaps = ingest_subject(
        mpath, "Y1", {"analysed_trials": [6]}, out_dir=tmp_path / "ingest"
    )
    assert list(inv["included"]) == [True] and exc.empty
    assert (tmp_path / "ingest" / "Y1" / "Y1_TUG06.h5").is_file()
    assert set(gaps["label"]) >= {"RKNE"}
    back = read_ingested(tmp_path / "ingest" / "Y1" / "Y1_TUG06.h5")
    assert back.sync_method == "trigger" and back.included
    # corrupt one byte of the C3D: the subject stops with one line naming that file
    c3d = data / "S_TUG06.c3d"
    b = bytearray(c3d.read_bytes())
    b[-10] ^= 0xFF
    c3d.write_bytes(bytes(b))
    with pytest.raises(InputError) as ei:
        ingest_subject(mpath, "Y1", {"analysed_trials": [6]}, out_dir=tmp_path / "i2")
    msg = str(ei.value)
    assert "\n" not in msg and "S_TUG06.c3d" in msg
