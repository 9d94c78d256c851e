"""Tests of the vertical in each sensor frame (analysis.core.kinematics.vertical) and the one wrap."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics import vertical as V
from analysis.core.kinematics.rotations import wrap_deg


def test_wrap_deg_is_half_open():
    out = wrap_deg([180.0, -180.0, 190.0, -190.0, 0.0, 540.0, -540.0, np.nan])
    np.testing.assert_allclose(out[:7], [180.0, 180.0, -170.0, 170.0, 0.0, 180.0, 180.0])
    assert np.isnan(out[7])


def _leg(hip_deg: float, knee_deg: float, lab: Rotation, n: int = 50, seed: int = 0):
    """Bone frames (x forward, y left, z up when upright) of a thigh pitched forward by
    ``hip_deg`` and a shank bent back by ``knee_deg``, sensors mounted at random, in a lab
    turned by ``lab``; returns the sensor orientations (N, 3, 3) and the knee-centre -> sensor
    vectors in the sensor frames (thigh sensor 20 cm up the thigh, shank sensor 15 cm down)."""
    rng = np.random.default_rng(seed)
    m_a, m_b = Rotation.random(2, random_state=rng)
    wobble = Rotation.from_rotvec(0.02 * rng.standard_normal((n, 3)))
    thigh = lab * wobble * Rotation.from_euler("y", -hip_deg, degrees=True)
    shank = thigh * Rotation.from_euler("y", knee_deg, degrees=True)
    u_a = m_a.inv().apply([0.01, -0.08, 0.20])
    u_b = m_b.inv().apply([0.01, -0.06, -0.15])
    return (thigh * m_a).as_matrix(), (shank * m_b).as_matrix(), u_a, u_b


def test_legs_vertical_keeps_z_up_standing_and_sitting():
    """The lab's +Z stays the vertical whenever the legs are within 60 deg of it: standing
    (legs ~5 deg off) and sitting (thigh horizontal: the legs' mean "up" is ~45 deg off, which
    a nearest-axis snap could mistake for a horizontal lab axis)."""
    for hip, knee in ((0.0, 2.0), (90.0, 90.0)):
        d_a, d_b, u_a, u_b = _leg(hip, knee, Rotation.identity())
        up, note = V.legs_vertical(d_a, d_b, u_a, u_b)
        np.testing.assert_array_equal(up, [0.0, 0.0, 1.0])
        assert note.startswith("lab +Z (legs ")


def test_legs_vertical_recognises_y_up_and_flags_a_tilted_lab():
    y_up = Rotation.from_rotvec([-np.pi / 2, 0.0, 0.0])  # lab Z -> lab Y (OpenSim files)
    d_a, d_b, u_a, u_b = _leg(0.0, 2.0, y_up)
    up, note = V.legs_vertical(d_a, d_b, u_a, u_b)
    np.testing.assert_array_equal(up, [0.0, 1.0, 0.0])
    assert note.startswith("lab +Y (the legs are ") and "uncertain" not in note
    tilted = Rotation.from_rotvec([0.0, np.deg2rad(70.0), 0.0]) * Rotation.from_rotvec(
        [np.deg2rad(40.0), 0.0, 0.0]
    )
    d_a, d_b, u_a, u_b = _leg(0.0, 2.0, tilted)
    _, note = V.legs_vertical(d_a, d_b, u_a, u_b)
    assert note.endswith("vertical uncertain")


def test_legs_vertical_without_geometry_is_the_lab_axis():
    d_a, d_b, _, _ = _leg(0.0, 2.0, Rotation.identity())
    up, note = V.legs_vertical(d_a, d_b, None, None)
    np.testing.assert_array_equal(up, [0.0, 0.0, 1.0])
    assert note == "lab +Z (no joint geometry to check it)"
