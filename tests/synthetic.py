"""The synthetic knees the tests share (one place): built independently of the method.

* :func:`make_hinge` - an exact 1-DOF hinge: thigh bone orientation from z-y-x Euler angles
  with analytic body angular velocity, shank = thigh rotated about a known axis by a known
  knee-angle waveform (:func:`waveform`: gait, sit-to-stand, squat, running), IMUs mounted with
  arbitrary rotations and offsets, accelerometers from the analytic positions plus gravity.
  ``tests/conftest.py`` offers it as the ``synthetic_hinge`` fixture.
* :func:`make_leg` (:mod:`analysis.cohort.motions`, with :func:`make_motion`, the scripted
  motions on both paths that ``bench/motion_eval.py`` also reads) - a physically coordinated
  leg for the sign rules: a sagittal hip angle, a
  knee flexion and a heading drive bone frames ``R_T = Rz(psi) Ry(-phi)``,
  ``R_S = R_T Ry(theta)`` (x forward, y left, z up) along a hip path, evaluated at 1 kHz and
  decimated; placements from lateral to anterior (the anterior offsets bias the geometric
  straight-leg reference toward flexion by ``atan(d_T/h_T) + atan(d_S/h_S)``). Activities:
  level gait, running, a TUG, squats and a sitting-dominated trial.
* :func:`raw_hinge` - :func:`analysis.cohort.hinge.hinge_trial` in a Z-up world with
  artefact-free accelerometers and magnetometers, for the orientation sources.
* :func:`turning_hinge` - gyroscopes and orientations of a hinge whose thigh turns 180 deg half
  way (a TUG turn) with wide pitch and roll, for the axis identification of Seel et al.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.cohort.hinge import hinge_trial
from analysis.cohort.motions import G_M_S2
from analysis.cohort.motions import MOTIONS as MOTIONS
from analysis.cohort.motions import PLACEMENTS as PLACEMENTS
from analysis.cohort.motions import WALK_STRIDE_HZ as WALK_STRIDE_HZ
from analysis.cohort.motions import bump as bump
from analysis.cohort.motions import gait_angles as gait_angles
from analysis.cohort.motions import make_leg as make_leg
from analysis.cohort.motions import make_motion as make_motion
from analysis.cohort.motions import rot_x as _rx
from analysis.cohort.motions import rot_y as _ry
from analysis.cohort.motions import rot_z as _rz
from analysis.cohort.motions import truth_labels as truth_labels
from analysis.core.kinematics.rotations import body_angular_velocity, matrix_to_quat_wxyz
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.sensors.imu import ImuSeries

RATE_HZ = 100.0


def _axis_angle(axis, ang):
    return Rotation.from_rotvec(np.outer(ang, axis)).as_matrix()


def waveform(kind: str, t: np.ndarray) -> np.ndarray:
    """Knee flexion truth (deg, 0 = straight, positive = flexion) for several activities."""
    if kind == "gait":  # 1 Hz stride: ~5 deg at heel strike, 17 deg loading, 60 deg swing
        ph = t % 1.0

        def bump(mu, sig):
            d = (ph - mu + 0.5) % 1.0 - 0.5
            return np.exp(-0.5 * (d / sig) ** 2)

        return 5 + 12 * bump(0.15, 0.06) + 55 * bump(0.72, 0.10)
    if kind == "sit_to_stand":  # long sitting at 90 deg, short stand at ~3 deg
        cyc = (t % 10.0) / 10.0
        ramp = 0.5 - 0.5 * np.cos(np.pi * np.clip((cyc - 0.55) / 0.1, 0, 1))
        down = 0.5 - 0.5 * np.cos(np.pi * np.clip((cyc - 0.8) / 0.1, 0, 1))
        up = ramp - down
        return 90 - 87 * up + 2 * np.sin(2 * np.pi * 0.7 * t)
    if kind == "squat":  # 0..100 deg, 0.4 Hz
        return 50 - 50 * np.cos(2 * np.pi * 0.4 * t)
    if kind == "running":  # 10..110 deg, 1.4 Hz stride
        ph = 2 * np.pi * 1.4 * t
        return 60 - 45 * np.cos(ph) + 15 * np.sin(2 * ph) - 5
    raise ValueError(kind)


def make_hinge(
    kind="gait",
    *,
    duration_s=10.0,
    rate_hz=100.0,
    seed=0,
    axis_t=(0.05, 1.0, 0.08),
    mount_a=None,
    mount_b=None,
    r_a=(0.015, -0.07, -0.20),  # thigh sensor rel. hip, thigh bone frame (x fwd, y left, z up), m
    r_b=(0.015, -0.05, -0.15),  # shank sensor rel. knee, shank bone frame, m
    thigh_len_m=0.42,
):
    """Exact 1-DOF hinge: returns dict with quats, gyros, accelerometers, positions, truth."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    f = 0.9
    al = 0.3 * np.sin(2 * np.pi * f * 0.5 * t + 0.3) + 0.2 * np.sin(2 * np.pi * 0.13 * t)
    be = 0.35 * np.sin(2 * np.pi * f * t) + 0.1 * np.sin(2 * np.pi * 2.1 * t + 1)
    ga = 0.08 * np.sin(2 * np.pi * f * t + 0.7)
    ald = 0.3 * 2 * np.pi * f * 0.5 * np.cos(
        2 * np.pi * f * 0.5 * t + 0.3
    ) + 0.2 * 2 * np.pi * 0.13 * np.cos(2 * np.pi * 0.13 * t)
    bed = 0.35 * 2 * np.pi * f * np.cos(2 * np.pi * f * t) + 0.1 * 2 * np.pi * 2.1 * np.cos(
        2 * np.pi * 2.1 * t + 1
    )
    gad = 0.08 * 2 * np.pi * f * np.cos(2 * np.pi * f * t + 0.7)
    rx, ry, rz = _rx(ga), _ry(be), _rz(al)
    r_t = rz @ ry @ rx  # thigh bone -> lab
    ez, ey, ex = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    # body angular velocity of Rz Ry Rx
    w_t = (
        np.einsum("kji,kj->ki", rx, np.einsum("kji,j->ki", ry, ez)) * ald[:, None]
        + np.einsum("kji,j->ki", rx, ey) * bed[:, None]
        + ex * gad[:, None]
    )
    a_t = np.asarray(axis_t, float) / np.linalg.norm(axis_t)
    theta_deg = waveform(kind, t)
    theta = np.deg2rad(theta_deg)
    thetad = np.gradient(theta, t)
    rot = _axis_angle(a_t, theta)
    r_s = r_t @ rot
    w_s = np.einsum("kji,kj->ki", rot, w_t) + thetad[:, None] * a_t
    m_a = (
        Rotation.random(random_state=rng.integers(2**31)).as_matrix()
        if mount_a is None
        else mount_a
    )
    m_b = (
        Rotation.random(random_state=rng.integers(2**31)).as_matrix()
        if mount_b is None
        else mount_b
    )
    d_g_a = r_t @ m_a
    d_g_b = r_s @ m_b
    gyro_a = w_t @ m_a  # M_A^T w_T
    gyro_b = w_s @ m_b
    hip = np.stack(
        [1.2 * t, 0.02 * np.sin(2 * np.pi * 0.5 * t), 0.9 + 0.02 * np.sin(2 * np.pi * t)], -1
    )
    knee = hip + r_t @ np.array([0, 0, -thigh_len_m])
    p_a = hip + r_t @ np.asarray(r_a)
    p_b = knee + r_s @ np.asarray(r_b)

    def spec_force(p, d):
        acc = np.gradient(np.gradient(p, t, axis=0), t, axis=0)
        return np.einsum("kji,kj->ki", d, acc + np.array([0, 0, G_M_S2]))

    return dict(
        t=t,
        rate_hz=rate_hz,
        theta_deg=theta_deg,
        q_a=matrix_to_quat_wxyz(d_g_a),
        q_b=matrix_to_quat_wxyz(d_g_b),
        d_g_a=d_g_a,
        d_g_b=d_g_b,
        gyro_a=gyro_a,
        gyro_b=gyro_b,
        acc_a=spec_force(p_a, d_g_a),
        acc_b=spec_force(p_b, d_g_b),
        p_a=p_a,
        p_b=p_b,
        axis_a_true=m_a.T @ a_t,
        axis_b_true=m_b.T @ a_t,
        m_a=m_a,
        m_b=m_b,
    )


UP = 10  # simulation at 1 kHz

G = np.array([0.0, 0.0, -9.81])

EARTH_UT = np.array([20.0, 15.0, -44.0])


def raw_hinge(seed: int = 3, duration_s: float = 30.0, surge_m: float = 0.02):
    """(true axes, {"thigh"/"shank": ImuSeries}, true relative orientation) of a noise-free
    hinge; the knee centre also surges back and forth (horizontal knee acceleration)."""
    h = hinge_trial(seed=seed, duration_s=duration_s, rate_hz=RATE_HZ * UP)
    world = Rotation.from_euler("x", 90, degrees=True)  # hinge world (Y proximal) -> Z up
    t = h.t_s
    surge = np.column_stack(
        [
            surge_m * np.sin(2 * np.pi * 1.8 * t),
            0.5 * surge_m * np.sin(2 * np.pi * 1.8 * t + 1.0),
            np.zeros_like(t),
        ]
    )
    dt = 1.0 / (RATE_HZ * UP)
    out, rots = {}, {}
    for seg, q, g, p in (
        ("thigh", h.q_thigh_wxyz, h.gyro_thigh_rad_s, h.p_thigh_m),
        ("shank", h.q_shank_wxyz, h.gyro_shank_rad_s, h.p_shank_m),
    ):
        rot = world * Rotation.from_quat(q, scalar_first=True)
        pos = world.apply(p + surge)
        acc_lab = np.gradient(np.gradient(pos, dt, axis=0), dt, axis=0) - G
        acc = rot.inv().apply(acc_lab)
        mag = rot.inv().apply(np.tile(EARTH_UT, (t.size, 1)))
        k = slice(2, None, UP)  # skip the one-sided difference at the first sample
        rots[seg] = rot[k]
        out[seg] = ImuSeries(t[k], rot[k].as_quat(scalar_first=True), g[k], acc[k], mag[k])
    rel = rots["thigh"].inv() * rots["shank"]
    return (h.axis_thigh_imu, h.axis_shank_imu), out, rel


def turning_hinge(seed: int = 1, duration_s: float = 12.0, noise_rad_s: float = 0.0):
    """Synthetic gait-like hinge: thigh moves in 3-D in the lab, shank = thigh * Rot(y, -q).

    Segment frame: x forward, y lateral-left (hinge axis), z up. Thigh motion: pitch about
    the hinge axis (+-25 deg, 1 Hz stride with a harmonic), roll (+-6 deg), and a heading
    that turns 180 deg half way through (a TUG turn) plus +-8 deg of sway. Knee flexion
    q(t) in 0..65 deg. The two IMUs are mounted at random orientations M_A, M_B, so the true
    axis is M_A^T y in frame A and M_B^T y in frame B.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    f = 1.0
    pitch = np.deg2rad(25 * np.sin(2 * np.pi * f * t) + 6 * np.sin(4 * np.pi * f * t + 0.7))
    roll = np.deg2rad(6 * np.sin(2 * np.pi * f * t + 1.1))
    turn = np.pi / (1 + np.exp(-(t - duration_s / 2) * 2.0))
    yaw = turn + np.deg2rad(8 * np.sin(2 * np.pi * 0.5 * f * t + 0.3))
    r_gt = Rotation.from_euler("ZXY", np.column_stack([yaw, roll, pitch]))
    q = np.deg2rad(32.5 - 32.5 * np.cos(2 * np.pi * f * t + 0.4) + 5 * np.sin(4 * np.pi * f * t))
    r_ts = Rotation.from_rotvec(np.outer(-q, [0.0, 1.0, 0.0]))
    r_gs = r_gt * r_ts
    m_a = Rotation.from_matrix(Rotation.random(random_state=rng.integers(1 << 31)).as_matrix())
    m_b = Rotation.from_matrix(Rotation.random(random_state=rng.integers(1 << 31)).as_matrix())
    r_ga = r_gt * m_a
    r_gb = r_gs * m_b
    g1 = body_angular_velocity(r_ga.as_matrix(), RATE_HZ)
    g2 = body_angular_velocity(r_gb.as_matrix(), RATE_HZ)
    if noise_rad_s:
        g1 = g1 + noise_rad_s * rng.standard_normal(g1.shape)
        g2 = g2 + noise_rad_s * rng.standard_normal(g2.shape)
    y = np.array([0.0, 1.0, 0.0])
    true_a = m_a.inv().apply(y)
    true_b = m_b.inv().apply(y)
    return dict(
        g1=g1,
        g2=g2,
        true_a=true_a,
        true_b=true_b,
        quat_a=r_ga.as_quat(scalar_first=True),
        quat_b=r_gb.as_quat(scalar_first=True),
    )


# --------------------------------------------------------------------------------------------
# the estimation on a synthetic motion, both paths (tests of the motion classes and evidence)
# --------------------------------------------------------------------------------------------
PATHS = ("markers", "imu")


def estimate_path(h, path, datum="paper"):
    """``(estimate, MotionInputs, rate_hz)`` of a :func:`make_motion` output on one path: the
    marker path (:func:`analysis.core.estimate.flexion_from_triads` on ``h["triads"]``, the
    specific force of the triads from :func:`analysis.core.axis.olsson.specific_force_from_poses`)
    or the IMU path (:func:`analysis.core.estimate.flexion_from_imus` on ``h["imu"]``, onboard
    orientation); the classifier's inputs are the estimate's own (axes, angle, geometry), the
    vertical through each path's orientations. ``datum`` is the estimate's (the paper's by
    default: eq. 3 as published, the angle the datum evidence is computed on)."""
    from analysis.core.axis.olsson import specific_force_from_poses
    from analysis.core.estimate import flexion_from_imus, flexion_from_triads
    from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
    from analysis.core.motion.classify import motion_inputs_from_orientations
    from analysis.core.options import MethodOptions

    if path == "markers":
        est = flexion_from_triads(
            h["triads"]["thigh"], h["triads"]["shank"], h["rate_hz"], MethodOptions(datum=datum)
        )
        a, b, rate = est.thigh, est.shank, h["rate_hz"]
        d_a, d_b = a.d_lab_s, b.d_lab_s
        acc = [specific_force_from_poses(s.d_lab_s, s.origin / 1000.0, rate) for s in (a, b)]
    else:
        est = flexion_from_imus(h["imu"]["thigh"], h["imu"]["shank"], MethodOptions(datum=datum))
        a, b, rate = est.thigh, est.shank, est.rate_hz
        d_a, d_b = quat_wxyz_to_matrix(a.quat_wxyz), quat_wxyz_to_matrix(b.quat_wxyz)
        acc = [a.acc_m_s2, b.acc_m_s2]
    r = est.result
    seg = PairedSegments(
        d_a,
        d_b,
        a.gyro_rad_s,
        b.gyro_rad_s,
        acc_thigh_m_s2=acc[0],
        acc_shank_m_s2=acc[1],
        geometry=est.geometry,
    )
    inputs = motion_inputs_from_orientations(seg, r.axis_A, r.axis_B, r.flexion_deg)
    return est, inputs, float(rate)


def wobbly_gait(
    seed: int = 0,
    duration_s: float = 20.0,
    wobble_deg: float = 2.0,
    adduction_deg: float = 4.0,
    yaw_deg: float = 5.0,
):
    """Level walking whose IMU housings wobble on the skin, for the axis of Seel et al.

    Bones (x forward, y left = the hinge axis, z up): thigh ``Rz(yaw) Rx(adduction)
    Ry(-hip)``, shank ``= thigh Ry(knee)``, with :func:`gait_angles` (0.9 Hz strides), a hip
    adduction of +-``adduction_deg`` and a pelvic yaw sway of +-``yaw_deg`` over the stride (the
    small out-of-sagittal rotation of straight walking). Each housing sits on its bone with a
    random mounting and a soft-tissue wobble: a rotation vector of three independent white
    noises, low-passed (2nd order Butterworth, 6 Hz, zero phase) and scaled to an RMS of
    ``wobble_deg`` per component. The gyroscopes are the body angular velocities of the
    housing orientations (:func:`analysis.core.kinematics.rotations.body_angular_velocity`) at 100 Hz, the
    orientations are the exact housing orientations. With 2 deg the RMS of Seel's residual at
    its optimum is about 0.6 of the RMS out-of-axis rate, as on the real knees of the
    compendium's real-data folder (0.55-0.70; the cohort world: 0.12-0.33).
    Returns the same keys as :func:`turning_hinge`.
    """
    from scipy.signal import butter, sosfiltfilt

    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    ph = (0.9 * t) % 1.0
    hip_deg, knee_deg = gait_angles(ph)
    add = adduction_deg * np.sin(2 * np.pi * ph + 0.5)
    yaw = yaw_deg * np.sin(2 * np.pi * ph + 1.0)
    r_gt = Rotation.from_euler("ZXY", np.column_stack([yaw, add, -hip_deg]), degrees=True)
    r_gs = r_gt * Rotation.from_euler("y", knee_deg[:, None], degrees=True)
    sos = butter(2, 6.0, fs=RATE_HZ, output="sos")
    y = np.array([0.0, 1.0, 0.0])
    out = {}
    for name, r_bone in (("a", r_gt), ("b", r_gs)):
        w = sosfiltfilt(sos, rng.standard_normal((t.size, 3)), axis=0)
        wobble = Rotation.from_rotvec(np.deg2rad(wobble_deg) * w / w.std(axis=0))
        mount = Rotation.random(random_state=rng.integers(1 << 31))
        r_g = r_bone * wobble * mount
        out[f"g{1 if name == 'a' else 2}"] = body_angular_velocity(r_g.as_matrix(), RATE_HZ)
        out[f"quat_{name}"] = r_g.as_quat(scalar_first=True)
        out[f"true_{name}"] = mount.inv().apply(y)
    return out
