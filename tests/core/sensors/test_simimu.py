"""Tests of analysis.core.sensors.simimu / analysis.core.kinematics.rotations (McGrath et al. 2018, section 3.3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.rotations import (
    body_angular_velocity,
    quat_wxyz_to_matrix,
    triad_frame,
)
from analysis.core.sensors.simimu import simulated_imu

RATE_HZ = 100.0
TRIAD_M = np.array([[0.03, 0.0, 0.0], [-0.02, 0.03, 0.0], [-0.01, -0.03, 0.005]])


def _constant_rate_body(n=300, w_body=(0.4, -1.1, 2.0)):
    """Rigid body turning at a constant body-frame rate: R(t) = R0 exp(t [w]x)."""
    t = np.arange(n) / RATE_HZ
    r0 = Rotation.from_euler("zyx", [30, -20, 50], degrees=True)
    r = r0 * Rotation.from_rotvec(np.outer(t, w_body))
    pos = np.stack([t * 500, 100 * np.sin(t), 900 + 0 * t], -1)  # mm
    mk = pos[:, None, :] + np.einsum("kij,mj->kmi", r.as_matrix(), TRIAD_M * 1000)
    return t, r, mk, np.asarray(w_body)


def test_constant_rate_recovered_exactly_in_body_frame():
    t, r, mk, w = _constant_rate_body()
    s = simulated_imu(mk[:, 0], mk[:, 1], mk[:, 2], RATE_HZ)
    assert s.rate_hz == RATE_HZ
    # the triad frame is a fixed mounting M of the body: gyro = M^T w
    m = r[0].as_matrix().T @ s.d_lab_s[0]
    np.testing.assert_allclose(s.gyro_rad_s, np.tile(m.T @ w, (len(t), 1)), atol=1e-9)
    # quaternion: scalar first, sensor -> lab
    np.testing.assert_allclose(quat_wxyz_to_matrix(s.quat_wxyz), s.d_lab_s, atol=1e-12)
    np.testing.assert_allclose(s.origin, mk.mean(axis=1), atol=1e-9)


def test_triad_frame_construction_documented():
    p1, p2, p3 = np.array([[0.0, 0, 0]]), np.array([[2.0, 0, 0]]), np.array([[1.0, 1.0, 0]])
    d, o = triad_frame(p1, p2, p3)
    np.testing.assert_allclose(d[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(o[0], [1.0, 1 / 3, 0.0])


def test_missing_and_degenerate_markers_give_nan():
    t, r, mk, w = _constant_rate_body(n=50)
    mk = mk.copy()
    mk[10, 1] = np.nan
    mk[30, 2] = mk[30, 0] + 0.5 * (mk[30, 1] - mk[30, 0])  # collinear
    s = simulated_imu(mk[:, 0], mk[:, 1], mk[:, 2], RATE_HZ)
    assert np.isnan(s.quat_wxyz[[10, 30]]).all()
    assert np.isnan(s.gyro_rad_s[[10, 30]]).all()
    # neighbours of a gap use the one-sided increment and stay exact
    m = r[0].as_matrix().T @ s.d_lab_s[0]
    np.testing.assert_allclose(s.gyro_rad_s[[9, 11, 29, 31]], np.tile(m.T @ w, (4, 1)), atol=1e-9)


def test_central_difference_second_order():
    # sinusoidal rotation about a fixed axis: body rate = theta_dot * axis
    n = 400
    t = np.arange(n) / RATE_HZ
    ax = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    th = 0.8 * np.sin(2 * np.pi * 1.0 * t)
    d = Rotation.from_rotvec(np.outer(th, ax)).as_matrix()
    w = body_angular_velocity(d, RATE_HZ)
    truth = np.outer(0.8 * 2 * np.pi * np.cos(2 * np.pi * t), ax)
    err = np.abs(w[1:-1] - truth[1:-1]).max()
    # second-order: error ~ |theta'''| dt^2 / 6 = 0.8 (2 pi)^3 1e-4 / 6 ~ 2.6e-3 rad/s
    assert err < 4e-3
    assert err > 1e-4  # and it is a finite-difference estimate, not the analytic rate


def test_body_angular_velocity_input_checks():
    with pytest.raises(ValueError):
        body_angular_velocity(np.zeros((5, 3)), RATE_HZ)
    with pytest.raises(ValueError):
        body_angular_velocity(np.tile(np.eye(3), (5, 1, 1)), 0.0)
    assert np.isnan(body_angular_velocity(np.eye(3)[None], RATE_HZ)).all()
