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
    turns with the pelvis on the seat (12 deg and back over 2.0-2.6 s, up to 60 deg/s) while
    the knee holds; seat-off at 2.6 s (knee and thigh extend together), standing from 3.6 s.
    The sit-to-stand begins at seat-off: the thigh's turn on the seat is still sitting. (Until
    the passages extended into a seat on the knee's motion alone it began at 2.0 s, as the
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
