"""A synthetic knee as an exact hinge, for demonstrations and tests of the method (section 2).

The thigh moves in the lab with a smooth gait-like pattern; the shank is attached by an
exact hinge with a known axis and a known flexion waveform; two IMUs are mounted on the
segments with arbitrary (random) rotations. Everything is analytic, so the ideal gyroscope
readings and orientations are exact and any error in the method's output is the method's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.segments import PairedSegments

__all__ = ["HingeTrial", "gait_like_flexion_deg", "hinge_trial"]


@dataclass
class HingeTrial:
    t_s: np.ndarray  # (N,)
    rate_hz: float
    flexion_deg: np.ndarray  # (N,) true hinge angle, + in flexion
    q_thigh_wxyz: np.ndarray  # (N,4) thigh IMU -> lab
    q_shank_wxyz: np.ndarray  # (N,4) shank IMU -> lab
    gyro_thigh_rad_s: np.ndarray  # (N,3) in the thigh IMU frame
    gyro_shank_rad_s: np.ndarray  # (N,3) in the shank IMU frame
    axis_thigh_imu: np.ndarray  # (3,) true hinge axis in the thigh IMU frame
    axis_shank_imu: np.ndarray  # (3,) true hinge axis in the shank IMU frame
    p_thigh_m: np.ndarray  # (N,3) thigh IMU origin in the lab, m
    p_shank_m: np.ndarray  # (N,3) shank IMU origin in the lab, m

    def segments(self, **fields) -> PairedSegments:
        """The two IMUs as the method's record (:class:`analysis.core.kinematics.segments.
        PairedSegments`); ``fields`` its other fields (``geometry``, ``rate_hz``, ...)."""
        return PairedSegments.from_quaternions(
            self.q_thigh_wxyz,
            self.q_shank_wxyz,
            self.gyro_thigh_rad_s,
            self.gyro_shank_rad_s,
            **fields,
        )


def gait_like_flexion_deg(t_s: np.ndarray, cadence_hz: float = 0.9) -> np.ndarray:
    """A smooth knee flexion waveform with a loading-response bump and a ~60° swing peak."""
    ph = 2 * np.pi * cadence_hz * t_s
    return (
        30 - 22 * np.cos(ph) + 8 * np.cos(2 * ph + 1.2) - 6 * np.sin(ph + 0.4) + 5 * np.sin(3 * ph)
    )


def hinge_trial(
    seed: int = 0,
    duration_s: float = 20.0,
    rate_hz: float = 100.0,
    gyro_noise_rad_s: float = 0.0,
    flexion_deg_fn=gait_like_flexion_deg,
) -> HingeTrial:
    """Simulate an exact hinge knee with randomly mounted IMUs.

    Thigh orientation in the lab: heading drift plus pitch/roll swings (rad); shank =
    thigh ∘ rotation(axis_z_segment, flexion). Gyroscopes are the exact body angular
    velocities (from the analytic rotation rates, evaluated by a 2nd-order-accurate
    central difference of the analytic orientation at ±1 µs), plus optional white noise.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    mount_thigh = Rotation.random(random_state=rng)
    mount_shank = Rotation.random(random_state=rng)
    hinge_seg = np.array([0.0, 0.0, 1.0])  # hinge axis = segment z (ISB-like, lateral)

    def thigh_seg(tt):
        yaw = 0.3 * np.sin(2 * np.pi * 0.05 * tt)
        pitch = 0.35 * np.sin(2 * np.pi * 0.9 * tt)  # hip flexion swing
        roll = 0.05 * np.sin(2 * np.pi * 1.8 * tt + 0.3)
        return Rotation.from_euler("ZXY", np.column_stack([pitch, roll, yaw]))

    def segs(tt):
        th = thigh_seg(tt)
        flex = np.deg2rad(flexion_deg_fn(tt))
        sh = th * Rotation.from_rotvec(-flex[:, None] * hinge_seg)  # flexion = shank back
        return th, sh

    def poses(tt):
        th, sh = segs(tt)
        return th * mount_thigh, sh * mount_shank

    def body_rate(fn, tt, h=1e-6):
        r_plus, r_minus = fn(tt + h), fn(tt - h)
        return (r_minus.inv() * r_plus).as_rotvec() / (2 * h)

    imu_thigh, imu_shank = poses(t)
    g_thigh = body_rate(lambda x: poses(x)[0], t)
    g_shank = body_rate(lambda x: poses(x)[1], t)
    if gyro_noise_rad_s > 0:
        g_thigh = g_thigh + rng.normal(0, gyro_noise_rad_s, g_thigh.shape)
        g_shank = g_shank + rng.normal(0, gyro_noise_rad_s, g_shank.shape)
    # Sensor origins: on the segment surfaces (x anterior, y proximal, z lateral), knee
    # centre walking forward at 1.2 m/s at 0.5 m height.
    th_seg, sh_seg = segs(t)
    knee = np.column_stack([1.2 * t, np.zeros_like(t), np.full_like(t, 0.5)])
    p_thigh = knee + th_seg.apply([0.04, 0.20, 0.06])
    p_shank = knee + sh_seg.apply([0.03, -0.15, 0.04])
    return HingeTrial(
        t_s=t,
        rate_hz=rate_hz,
        flexion_deg=flexion_deg_fn(t),
        q_thigh_wxyz=imu_thigh.as_quat(scalar_first=True),
        q_shank_wxyz=imu_shank.as_quat(scalar_first=True),
        gyro_thigh_rad_s=g_thigh,
        gyro_shank_rad_s=g_shank,
        axis_thigh_imu=mount_thigh.inv().apply(hinge_seg),
        axis_shank_imu=mount_shank.inv().apply(hinge_seg),
        p_thigh_m=p_thigh,
        p_shank_m=p_shank,
    )
