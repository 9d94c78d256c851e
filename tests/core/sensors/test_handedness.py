"""Tests of analysis.core.sensors.handedness: a mirrored reading of a sensor's axes is told from the
signals, on the noise-free synthetic hinge of tests/synthetic.py (its surging knee gives the
linear accelerations the check must see through)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.sensors.handedness import DECISIVE_RATIO, MIRROR, check_handedness
from tests.synthetic import RATE_HZ, raw_hinge

SWAP_XY = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def hinge():
    _, imu, _ = raw_hinge(duration_s=30.0)
    return imu


@pytest.mark.parametrize("seg", ["thigh", "shank"])
def test_a_right_handed_frame_and_its_mirrors(hinge, seg):
    s = hinge[seg]
    right = check_handedness(s.acc_m_s2, s.gyro_rad_s, RATE_HZ)
    assert right.verdict == "right-handed" and right.ratio < DECISIVE_RATIO
    assert right.windows >= 100
    for m in (SWAP_XY, np.diag(MIRROR)):  # two axes swapped, one reversed
        got = check_handedness(s.acc_m_s2 @ m.T, s.gyro_rad_s @ m.T, RATE_HZ)
        assert got.verdict == "mirrored"
        assert got.ratio == pytest.approx(1.0 / right.ratio, rel=0.3)


def test_an_analog_clock_is_checked_at_about_100_hz(hinge):
    """1 kHz channels (a Nexus analog clock holding each 100 Hz sample) give the same verdict."""
    s = hinge["thigh"]
    up = np.repeat(s.acc_m_s2, 10, axis=0), np.repeat(s.gyro_rad_s, 10, axis=0)
    assert check_handedness(*up, 10 * RATE_HZ).verdict == "right-handed"
    assert check_handedness(up[0] * MIRROR, up[1] * MIRROR, 10 * RATE_HZ).verdict == "mirrored"


def test_no_rotation_is_not_checked():
    n = 500
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    got = check_handedness(acc, np.zeros((n, 3)), RATE_HZ)
    assert got.verdict == "not checked" and np.isnan(got.ratio)
