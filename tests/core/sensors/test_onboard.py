"""Tests of analysis.core.sensors.onboard: the file's orientation checked against its raw signals.

Each fault is built from the noise-free synthetic hinge of tests/synthetic.py by changing only
the stored quaternions, the way an exporter would (a segment frame, another Earth axis
convention, a filter that has lost the gyroscope); the right answer is the hinge's own sensor
orientation.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.estimate import flexion_from_imus, pair_imu_clocks
from analysis.core.kinematics.rotations import (
    body_angular_velocity,
    frame_alignment,
    matrix_to_quat_wxyz,
    quat_wxyz_to_matrix,
)
from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.onboard import (
    FIT_BLOCK_SAMPLES,
    FIT_MAX_SAMPLES,
    MAX_RESIDUAL_FRACTION,
    _frame_fit,
    _global_up,
    check_frame,
    check_onboard,
    fit_blocks,
)
from analysis.io.imu import read_imu
from tests.synthetic import RATE_HZ, raw_hinge


@pytest.fixture(scope="module")
def hinge():
    _, imu, _ = raw_hinge(duration_s=20.0)
    return imu["thigh"], imu["shank"]


def _angle_deg(q1, q2) -> np.ndarray:
    """Per-sample angle (deg) between two orientation series."""
    r = Rotation.from_quat(q1, scalar_first=True).inv() * Rotation.from_quat(q2, scalar_first=True)
    return np.degrees(r.magnitude())


def _segment_frame(s, c_o_s):
    """The series with its orientation of the frame O = C S (``D_G_O = D_G_S C^T``), its raw
    signals unchanged: a segment orientation stored beside the sensor's gyroscope."""
    d = quat_wxyz_to_matrix(s.quat_wxyz) @ c_o_s.T
    return replace(s, quat_wxyz=matrix_to_quat_wxyz(d))


def test_frame_alignment_recovers_a_mounting_rotation():
    rng = np.random.default_rng(5)
    r = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_matrix()
    v = rng.standard_normal((200, 3))
    w = v @ r.T + rng.normal(0, 1e-3, v.shape)
    np.testing.assert_allclose(frame_alignment(v, w), r, atol=1e-3)
    with pytest.raises(ValueError, match="finite vector pairs"):
        frame_alignment(np.full((5, 3), np.nan), w[:5])


def test_a_consistent_file_is_left_bit_for_bit(hinge):
    a, b = hinge
    chk = check_onboard(a, b, RATE_HZ)
    assert (chk.thigh.verdict, chk.shank.verdict) == ("same frame", "same frame")
    assert chk.thigh.residual_fraction < 0.05 and chk.thigh.rotation_deg < 0.5
    assert chk.notes == () and chk.warnings == ()
    assert np.array_equal(chk.q_thigh_wxyz, a.quat_wxyz)
    assert np.array_equal(chk.q_shank_wxyz, b.quat_wxyz)
    assert chk.up["up_tilt_deg"] < 2.0 and chk.up["ups_apart_deg"] < 2.0


@pytest.mark.parametrize("rotvec_deg", [(0, 0, 90), (120, -40, 30), (10, 170, 0)])
def test_a_segment_frame_is_realigned_to_the_sensor(hinge, rotvec_deg):
    a, b = hinge
    c = Rotation.from_rotvec(rotvec_deg, degrees=True).as_matrix()
    fa = _segment_frame(a, c)
    chk = check_onboard(fa, b, RATE_HZ)
    assert chk.thigh.verdict == "realigned" and chk.shank.verdict == "same frame"
    assert chk.thigh.rotation_deg == pytest.approx(np.linalg.norm(rotvec_deg), abs=0.5)
    assert chk.thigh.residual_fraction > MAX_RESIDUAL_FRACTION
    assert chk.thigh.aligned_fraction < 0.05
    assert np.percentile(_angle_deg(chk.q_thigh_wxyz, a.quat_wxyz), 99) < 0.5
    assert any("thigh sensor's onboard orientation is of a frame" in n for n in chk.notes)


def test_the_realigned_angle_is_the_angle_of_the_sensor_frames(hinge):
    """Through the one estimation path: the knee angle from the segment-frame file equals the
    angle from the sensor-frame file, and the sidecar's warnings say what was done."""
    a, b = hinge
    ref = flexion_from_imus(a, b)
    c_a = Rotation.from_rotvec([0.4, 1.9, -0.7]).as_matrix()
    c_b = Rotation.from_rotvec([-2.2, 0.3, 0.9]).as_matrix()
    got = flexion_from_imus(_segment_frame(a, c_a), _segment_frame(b, c_b))
    assert np.abs(got.result.flexion_deg - ref.result.flexion_deg).max() < 0.5
    assert got.orientation_info["onboard_check"]["thigh"]["verdict"] == "realigned"
    assert sum("is of a frame" in w for w in got.warnings) == 2
    assert ref.orientation_info["onboard_check"]["shank"]["verdict"] == "same frame"


@pytest.mark.parametrize(
    "name, e",
    [
        ("NED (-Z up)", np.diag([1.0, -1.0, -1.0])),
        ("Y up", Rotation.from_euler("x", -90, degrees=True).as_matrix()),
        ("X up", Rotation.from_euler("y", 90, degrees=True).as_matrix()),
    ],
)
def test_another_earth_axis_convention_is_turned_to_z_up(hinge, name, e):
    a, b = hinge
    moved = [
        replace(s, quat_wxyz=matrix_to_quat_wxyz(e @ quat_wxyz_to_matrix(s.quat_wxyz)))
        for s in (a, b)
    ]
    chk = check_onboard(*moved, RATE_HZ)
    assert chk.up["up_tilt_deg"] == pytest.approx(90.0 if name != "NED (-Z up)" else 180.0, abs=3)
    assert np.percentile(_angle_deg(chk.q_thigh_wxyz, a.quat_wxyz), 99) < 1e-6
    assert np.percentile(_angle_deg(chk.q_shank_wxyz, b.quat_wxyz), 99) < 1e-6
    assert any("Z is up" in n for n in chk.notes), name


def test_an_up_between_axes_is_a_warning_not_a_correction(hinge):
    a, b = hinge
    e = Rotation.from_euler("x", 60, degrees=True).as_matrix()
    moved = [
        replace(s, quat_wxyz=matrix_to_quat_wxyz(e @ quat_wxyz_to_matrix(s.quat_wxyz)))
        for s in (a, b)
    ]
    chk = check_onboard(*moved, RATE_HZ)
    assert any("along no axis" in w for w in chk.warnings)
    assert np.array_equal(chk.q_thigh_wxyz, moved[0].quat_wxyz)


def test_an_orientation_that_does_not_follow_its_gyroscope_is_a_warning(hinge):
    a, b = hinge
    t = b.time_s - b.time_s[0]
    drift = Rotation.from_rotvec(np.outer(np.sin(2 * np.pi * 0.7 * t), [0.0, 0.0, 1.5]))
    lost = replace(b, quat_wxyz=(drift * Rotation.from_quat(b.quat_wxyz, scalar_first=True))
                   .as_quat(scalar_first=True))  # fmt: skip
    chk = check_onboard(a, lost, RATE_HZ)
    assert chk.shank.verdict == "does not follow the gyroscope"
    assert chk.shank.aligned_fraction > MAX_RESIDUAL_FRACTION
    assert any("shank sensor's onboard orientation does not follow" in w for w in chk.warnings)
    assert np.array_equal(chk.q_shank_wxyz, lost.quat_wxyz)


def test_a_dropout_is_not_taken_for_a_frame_problem(hinge):
    a, b = hinge
    keep = np.r_[0:600, 900 : a.n_samples]  # 3 s missing: Time jumps
    chk = check_onboard(a.take(keep), b.take(keep), RATE_HZ)
    assert (chk.thigh.verdict, chk.shank.verdict) == ("same frame", "same frame")
    assert chk.warnings == ()


def test_rotation_about_one_axis_does_not_determine_the_frame():
    """A pendulum's gyroscope turns about one axis: a frame rotated about that axis cannot be
    found from it, so the check says undetermined rather than guessing."""
    n = 2000
    t = np.arange(n) / RATE_HZ
    ang = 0.8 * np.sin(2 * np.pi * 0.9 * t)
    rot = Rotation.from_rotvec(np.outer(ang, [0.0, 1.0, 0.0]))
    gyro = np.outer(0.8 * 2 * np.pi * 0.9 * np.cos(2 * np.pi * 0.9 * t), [0.0, 1.0, 0.0])
    c = Rotation.from_rotvec([1.2, 0.0, 0.3]).as_matrix()
    q = matrix_to_quat_wxyz(rot.as_matrix() @ c.T)
    fc = check_frame(t, q, gyro, RATE_HZ)
    assert fc.verdict == "undetermined" and fc.spread < 1e-6
    np.testing.assert_array_equal(fc.c_o_s, np.eye(3))


def test_too_little_rotation_is_not_checked(hinge):
    a, _ = hinge
    fc = check_frame(a.time_s, a.quat_wxyz, 1e-3 * a.gyro_rad_s, RATE_HZ)
    assert fc.verdict == "not checked"


# ------------------------------------------------------------------ real recordings
SHARED = Path(__file__).resolve().parents[4] / "shared" / "realdata"
QMT_SHA = "2f684b790b716dc8e23d31676c6ec09605554955ced1abb747dc1c5c1141b41b"  # its README


def _qmt_leg(side: str):
    """qmt's full-body example, one leg's thigh and shank as stored (quaternions and raw
    signals on one 100 Hz clock), read with scipy as bench/imu_eval.py does."""
    import scipy.io

    f = SHARED / "qmt-full-body" / "full_body_example_data.mat"
    if not f.is_file():
        pytest.skip(f"real data file {f} is absent")
    assert hashlib.sha256(f.read_bytes()).hexdigest() == QMT_SHA, f"{f} differs"
    m = scipy.io.loadmat(f, squeeze_me=True, struct_as_record=False)
    t = np.asarray(m["t"], float)
    return [
        ImuSeries(t, m[seg].quat, m[seg].gyr, m[seg].acc)
        for seg in (f"upper_leg_{side}", f"lower_leg_{side}")
    ]


@pytest.mark.realdata
@pytest.mark.parametrize("side", ["left", "right"])
def test_realdata_qmt_segment_quaternions_are_realigned(side):
    """The stored quaternions' rates equal the gyroscopes' only after a large constant
    rotation (a segment frame). Realigned, the accelerometers independently put the global
    up within 2 deg of +Z (the gyroscope fit did not use them); as stored, they do not."""
    a, b = _qmt_leg(side)
    chk = check_onboard(a, b, 100.0)
    for fc in (chk.thigh, chk.shank):
        assert fc.verdict == "realigned"
        assert fc.rotation_deg > 45 and fc.residual_fraction > 1.0 and fc.aligned_fraction < 0.15
    assert chk.up["up_tilt_deg"] < 2.0 and chk.up["ups_apart_deg"] < 2.0
    stored = [_global_up(quat_wxyz_to_matrix(s.quat_wxyz), s.acc_m_s2) for s in (a, b)]
    # as stored, neither sensor's mean specific force is g along +Z (smeared or tilted)
    for u in stored:
        tilt = np.degrees(np.arccos(u[2] / np.linalg.norm(u)))
        assert tilt > 15 or not 0.8 < np.linalg.norm(u) < 1.2


@pytest.mark.realdata
def test_realdata_opensim_files_are_one_frame():
    """OpenSim's Xsens pair and APDM pendulum: orientation and gyroscope of one frame, used
    bit for bit."""
    root = SHARED / "opensim-imu"
    if not root.is_dir():
        pytest.skip(f"real data folder {root} is absent")
    xs = root / "xsens"
    pairs = [
        [read_imu(xs / f"MT_012005D6_031-000_{i}.txt") for i in ("00B4227B", "00B421AF")],
        [read_imu(root / "apdm" / "imuData01.csv", [n]) for n in ("Upper", "Middle")],
    ]
    for recs in pairs:
        a, b = (r[r.names[0]] for r in recs)
        rate, pa, pb = pair_imu_clocks(a, b)
        chk = check_onboard(pa, pb, float(rate))
        assert (chk.thigh.verdict, chk.shank.verdict) == ("same frame", "same frame")
        assert chk.notes == () and chk.warnings == ()
        assert np.array_equal(chk.q_thigh_wxyz, pa.quat_wxyz)


def test_a_small_segment_rotation_is_realigned(hinge):
    a, b = hinge
    fa = _segment_frame(a, Rotation.from_rotvec([0.0, 0.0, np.radians(10.0)]).as_matrix())
    chk = check_onboard(fa, b, RATE_HZ)
    assert chk.thigh.verdict == "realigned"
    assert chk.thigh.rotation_deg == pytest.approx(10.0, abs=0.5)
    assert np.percentile(_angle_deg(chk.q_thigh_wxyz, a.quat_wxyz), 99) < 0.5


def test_a_rotation_that_gains_nothing_is_not_taken_for_a_frame(monkeypatch):
    """Motion about one axis (Y) with gyroscope noise: a fitted rotation about that axis
    changes nothing the data can see (here forced to 30 deg, as a degenerate fit may return),
    so a consistent file stays as it is rather than being "realigned" by it."""
    import analysis.core.sensors.onboard as onboard

    rng = np.random.default_rng(2)
    n = 4000
    t = np.arange(n) / RATE_HZ
    rot = Rotation.from_rotvec(np.outer(0.8 * np.sin(2 * np.pi * 0.9 * t), [0.0, 1.0, 0.0]))
    gyro = body_angular_velocity(rot.as_matrix(), RATE_HZ) + rng.normal(0, 0.3, (n, 3))
    about_y = Rotation.from_rotvec([0.0, np.radians(30.0), 0.0]).as_matrix()
    monkeypatch.setattr(onboard, "frame_alignment", lambda v_from, v_to: about_y)
    fc = check_frame(t, rot.as_quat(scalar_first=True), gyro, RATE_HZ)
    assert fc.rotation_deg == pytest.approx(30.0)
    assert fc.spread > onboard.MIN_SPREAD and fc.residual_fraction < MAX_RESIDUAL_FRACTION
    assert fc.verdict == "same frame"
    np.testing.assert_array_equal(fc.c_o_s, np.eye(3))


def test_the_sidecar_figures_are_strict_json(hinge):
    """A check that was not made gives None, not NaN (strict JSON has no NaN)."""
    import json

    a, b = hinge
    still = replace(a, gyro_rad_s=1e-3 * a.gyro_rad_s)
    info = check_onboard(still, b, RATE_HZ).info()
    assert info["thigh"]["verdict"] == "not checked" and info["thigh"]["rotation_deg"] is None
    json.dumps(info, allow_nan=False)


def test_no_gyroscope_is_not_checked(hinge):
    a, _ = hinge
    assert check_frame(a.time_s, a.quat_wxyz, None, RATE_HZ).verdict == "not checked"


def test_a_long_recording_is_fitted_on_an_even_subsample():
    """Longer than FIT_MAX_SAMPLES: the frame fit runs on blocks spread over the recording
    (issue 26) and finds the same segment rotation, residuals and verdicts as on every sample."""
    _, imu, _ = raw_hinge(duration_s=400.0)  # 40,000 samples at 100 Hz
    a, b = imu["thigh"], imu["shank"]
    n = a.time_s.size
    assert n > FIT_MAX_SAMPLES
    blocks = fit_blocks(n)
    assert blocks.size == (FIT_MAX_SAMPLES // FIT_BLOCK_SAMPLES) * (FIT_BLOCK_SAMPLES + 2)
    assert blocks.min() == 0 and blocks.max() == n - 1
    c = Rotation.from_rotvec([30.0, -20.0, 10.0], degrees=True).as_matrix()
    fa = _segment_frame(a, c)
    sub = check_frame(fa.time_s, fa.quat_wxyz, fa.gyro_rad_s, RATE_HZ)
    full = _frame_fit(fa.time_s, quat_wxyz_to_matrix(fa.quat_wxyz), fa.gyro_rad_s, RATE_HZ)
    assert sub.verdict == full.verdict == "realigned"
    assert np.degrees(Rotation.from_matrix(sub.c_o_s.T @ full.c_o_s).magnitude()) < 0.2
    assert sub.residual_fraction == pytest.approx(full.residual_fraction, rel=0.1)
    assert sub.aligned_fraction < 0.05
    assert check_frame(b.time_s, b.quat_wxyz, b.gyro_rad_s, RATE_HZ).verdict == "same frame"
