"""The IMU clocks paired (analysis.core.estimate.pair_imu_clocks): two sensors on one clock
pair without a copy, and the result is the same samples whatever the index form."""

from __future__ import annotations

import numpy as np

from analysis.core.estimate import pair_imu_clocks
from analysis.core.sensors.imu import ImuSeries


def _series(t: np.ndarray, seed: int) -> ImuSeries:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(t.size, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return ImuSeries(t, q, rng.normal(size=(t.size, 3)), rng.normal(size=(t.size, 3)))


def test_one_clock_pairs_as_views_and_a_partial_overlap_as_the_same_samples():
    t = np.arange(2_000) / 100.0
    a, b = _series(t, 1), _series(t, 2)
    rate, pa, pb = pair_imu_clocks(a, b)
    assert abs(rate - 100.0) < 1e-9
    for got, ref in ((pa, a), (pb, b)):
        for name in ("time_s", "quat_wxyz", "gyro_rad_s", "acc_m_s2"):
            assert np.shares_memory(getattr(got, name), getattr(ref, name)), name
            assert np.array_equal(getattr(got, name), getattr(ref, name)), name
    # the shank starts 5 s later and stops 3 s earlier: the thigh's samples inside, the
    # shank's same-time samples (indices as the slice they are, or as an index array)
    late = b.take(slice(500, 1_700))
    rate, pa, pb = pair_imu_clocks(a, late)
    assert np.array_equal(pa.time_s, t[500:1_700]) and np.array_equal(pb.time_s, t[500:1_700])
    assert np.array_equal(pa.gyro_rad_s, a.gyro_rad_s[500:1_700])
    assert np.array_equal(pb.quat_wxyz, b.quat_wxyz[500:1_700])
    # a dropped shank sample: the thigh's sample at that time has no partner (the bridge is
    # two periods) and is left out; the rest pair as before, as copies (not one run of samples)
    holey = b.take(np.r_[0:900, 901:2_000])
    rate, pa, pb = pair_imu_clocks(a, holey)
    assert np.array_equal(pa.time_s, np.delete(t, 900))
    assert np.array_equal(pb.gyro_rad_s, np.delete(b.gyro_rad_s, 900, axis=0))
    assert not np.shares_memory(pa.gyro_rad_s, a.gyro_rad_s)
