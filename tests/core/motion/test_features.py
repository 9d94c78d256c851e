"""The posture passages of :mod:`analysis.core.motion.features` on scripted signals."""

from __future__ import annotations

import numpy as np

from analysis.core.motion.features import posture_passages

RATE_HZ = 100.0


def _ramp(t, t0, t1, a, b):
    """``a`` before ``t0``, ``b`` after ``t1``, a half-cosine between (deg)."""
    u = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return a + (b - a) * (1.0 - np.cos(np.pi * u)) / 2.0


def test_a_rise_starts_when_the_knee_moves_not_when_the_seated_thigh_turns():
    """Seated (thigh 88 deg from vertical, knee 95 deg), the trunk leans forward and the thigh
    turns with the pelvis on the seat (12 deg and back over 2.0-2.6 s, up to 63 deg/s) while
    the knee holds; seat-off at 2.6 s (knee and thigh extend together), standing from 3.6 s.
    The sit-to-stand begins at seat-off: the thigh's turn on the seat is still sitting. (Until
    the passages extended into a seat on the knee's motion alone it began at 1.88 s, as the
    real STSAsym1 right leg's did; docs/motion.md.)"""
    t = np.arange(0.0, 6.0, 1.0 / RATE_HZ)
    lean = 12.0 * np.sin(np.pi * np.clip((t - 2.0) / 0.6, 0.0, 1.0)) ** 2
    thigh = _ramp(t, 2.6, 3.6, 88.0, 5.0) + lean
    knee = _ramp(t, 2.6, 3.6, 95.0, 5.0)
    masks, passages = posture_passages(thigh, knee, np.zeros(t.size, bool), RATE_HZ)
    rises = [p for p in passages if p.label == "sit-to-stand"]
    assert len(rises) == 1, passages
    start_s = rises[0].start / RATE_HZ
    assert 2.45 <= start_s <= 2.65, start_s
    assert masks["seated"][int(2.3 * RATE_HZ)]  # the lean itself is sitting


def test_a_rise_that_sits_back_down_is_found_whatever_the_pitch_sign():
    """Seated, a rise to a thigh 25 deg from vertical that sits back down without an upright
    dwell (0.42 s above the upright line, under ``UPRIGHT_MIN_S``), seated again: a
    sit-to-stand up to the most upright sample and a stand-to-sit after it, whether the
    transition is measured on the inclination or on the signed sagittal pitch of either sign
    (the pitch's sign is the knee axis', not yet decided). Until the rise was measured
    sign-free, a negative pitch (the real STSweakLegs1 right leg at 200 Hz) found none."""
    t = np.arange(0.0, 7.0, 1.0 / RATE_HZ)
    up = _ramp(t, 2.5, 3.3, 0.0, 1.0) - _ramp(t, 3.3, 4.1, 0.0, 1.0)
    thigh = 88.0 - 63.0 * up  # 25 deg at the top, 0.42 s under the upright line (35 deg)
    knee = 95.0 - 80.0 * up
    gait = np.zeros(t.size, bool)
    for pitch in (None, thigh - 3.0, -(thigh - 3.0)):
        _, passages = posture_passages(thigh, knee, gait, RATE_HZ, pitch_deg=pitch)
        labels = [p.label for p in passages]
        assert labels == ["sit-to-stand", "stand-to-sit"], (pitch is None, labels)
        assert abs(passages[0].end / RATE_HZ - 3.3) <= 0.05  # split where the thigh is most upright
