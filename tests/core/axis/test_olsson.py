"""Olsson et al. (2020) hinge-axis estimator (analysis.core.axis.olsson) on synthetic hinges."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.axis.olsson import olsson_axis, olsson_residuals, specific_force_from_poses
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.errors import AxisError, InputError
from tests.synthetic import raw_hinge


@pytest.fixture(scope="module")
def hinge():
    (ja, jb), imu, _ = raw_hinge(seed=11, duration_s=20.0)
    return ja, jb, imu["thigh"], imu["shank"]


def _angle_deg(u, v) -> float:
    return float(np.degrees(np.arccos(min(1.0, abs(float(u @ v))))))


def test_recovers_the_known_axis_within_a_degree_with_noise(hinge):
    ja, jb, th, sh = hinge
    rng = np.random.default_rng(2)
    g1 = th.gyro_rad_s + rng.normal(0, 0.02, th.gyro_rad_s.shape)  # ~1 deg/s noise
    g2 = sh.gyro_rad_s + rng.normal(0, 0.02, sh.gyro_rad_s.shape)
    a1 = th.acc_m_s2 + rng.normal(0, 0.05, th.acc_m_s2.shape)
    a2 = sh.acc_m_s2 + rng.normal(0, 0.05, sh.acc_m_s2.shape)
    r = olsson_axis(g1, g2, a1, a2)
    assert _angle_deg(r.axis_A, ja) < 1.0
    assert _angle_deg(r.axis_B, jb) < 1.0
    # the pair is the same physical direction (the accelerometer residual decides it)
    assert np.sign(r.axis_A @ ja) == np.sign(r.axis_B @ jb)
    # the reported uncertainty is finite, small, and of the size of the actual error
    assert np.all(np.isfinite(r.axis_sd_deg)) and r.quality < 1.0
    assert r.quality == pytest.approx(float(np.max(r.axis_sd_deg)))
    assert r.converged and r.n_used == th.time_s.size


def test_exact_data_exact_axis_and_residuals_vanish(hinge):
    ja, jb, th, sh = hinge
    r = olsson_axis(th.gyro_rad_s, sh.gyro_rad_s, th.acc_m_s2, sh.acc_m_s2)
    assert _angle_deg(r.axis_A, ja) < 0.01 and _angle_deg(r.axis_B, jb) < 0.01
    e_g, _ = olsson_residuals(th.gyro_rad_s, sh.gyro_rad_s, th.acc_m_s2, sh.acc_m_s2, ja, jb)
    assert np.sqrt(np.mean(e_g**2)) < 1e-3
    # canonical sign: largest component of axis_A positive
    assert r.axis_A[np.argmax(np.abs(r.axis_A))] > 0


def test_robust_loss_resists_outliers(hinge):
    ja, jb, th, sh = hinge
    rng = np.random.default_rng(4)
    g1, g2 = th.gyro_rad_s.copy(), sh.gyro_rad_s.copy()
    bad = rng.choice(g1.shape[0], size=g1.shape[0] // 20, replace=False)  # 5 % impacts
    g2[bad] += rng.normal(0, 3.0, (bad.size, 3))
    r = olsson_axis(g1, g2, th.acc_m_s2, sh.acc_m_s2)
    assert _angle_deg(r.axis_B, jb) < 1.0 and _angle_deg(r.axis_A, ja) < 1.0
    assert r.inlier_fraction < 0.99  # the impacts (2.5 % of all residuals) are down-weighted


def test_bad_inputs(hinge):
    _, _, th, sh = hinge
    still = np.zeros((100, 3))
    acc = np.tile([0.0, 0.0, 9.81], (100, 1))
    with pytest.raises(AxisError, match="no motion"):
        olsson_axis(still, still, acc, acc)
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        olsson_axis(th.gyro_rad_s, sh.gyro_rad_s[:-1], th.acc_m_s2, sh.acc_m_s2)
    with pytest.raises(InputError, match="finite samples"):
        olsson_axis(np.full((30, 3), np.nan), still[:30], acc[:30], acc[:30])


def test_specific_force_of_a_still_pose_is_gravity_up_in_the_sensor_frame():
    q = np.tile([np.cos(0.3), np.sin(0.3), 0.0, 0.0], (50, 1))  # tilted 34 deg about x
    d = quat_wxyz_to_matrix(q)
    f = specific_force_from_poses(d, np.zeros((50, 3)), 100.0)
    np.testing.assert_allclose(f, np.tile(d[0].T @ [0.0, 0.0, 9.81], (50, 1)), atol=1e-12)
