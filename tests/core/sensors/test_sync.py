"""Tests of analysis.core.sensors.sync: trigger edge timing and |omega| cross-correlation lag."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.sensors.sync import (
    XcorrSettings,
    trigger_edge_time,
    trigger_offset,
    xcorr_lag,
    xcorr_offset,
)


def test_trigger_edge_linear_interpolation_exact():
    # a ramp from 0 to 5 V across samples 100..101 at 1000 Hz: the half-step (2.5 V) is
    # reached exactly midway, t = 100.5 ms; a two-sample ramp places it at 100.25 ms.
    x = np.zeros(1000)
    x[101:] = 5.0
    assert trigger_edge_time(x, 1000.0) == pytest.approx(0.1005, abs=1e-12)
    y = np.zeros(1000)
    y[100] = 0.0
    y[101] = 2.0
    y[102:] = 5.0  # threshold 2.5 between samples 101 (2 V) and 102 (5 V): 101 + 0.5/3
    assert trigger_edge_time(y, 1000.0) == pytest.approx((101 + 0.5 / 3.0) / 1000.0, abs=1e-12)


def test_trigger_absent_and_offset_convention():
    assert trigger_edge_time(np.zeros(500), 1000.0) is None  # non-trigger subject
    assert trigger_edge_time(np.full(500, 5.0), 1000.0) is None  # no rising edge
    # annotation at epoch 1.7e9 s + 2.25 s, edge at 0.25 s on the Vicon clock:
    ann_us = 1_700_000_002_250_000
    off = trigger_offset(0.25, ann_us)
    assert off == pytest.approx(1_700_000_002.0, abs=1e-6)
    # t_vicon = t_imu_epoch - offset maps the annotation back onto the edge
    assert ann_us / 1e6 - off == pytest.approx(0.25, abs=1e-6)


def _speed(t):
    """A smooth non-periodic angular-speed-like signal (rad/s)."""
    return (
        2.0
        + np.sin(2 * np.pi * 0.9 * t)
        + 0.6 * np.sin(2 * np.pi * 2.3 * t + 1.0)
        + 0.4 * np.sin(2 * np.pi * 0.31 * t + 0.3)
    )


def test_xcorr_recovers_subsample_lag():
    rate = 100.0
    d_true = 3.2468  # s, not a multiple of 10 ms
    tk = np.arange(1200) / rate  # 12 s Vicon signal
    a = _speed(tk)
    tj = np.arange(2500) / rate  # 25 s IMU grid
    b = _speed(tj - d_true)  # a(t) = b(t + d)
    a[200:230] = np.nan  # a gap must not matter
    res = xcorr_lag([(a, b)], rate, -5.0, 10.0)
    assert abs(res.lag_s - d_true) < 1e-3  # sub-sample (< 1/10 of a sample)
    assert res.quality > 0.999 and not res.at_edge
    # outside the window: the true peak cannot be found, the edge flag says so
    res2 = xcorr_lag([(a, b)], rate, -5.0, 2.0)
    assert res2.lag_s <= 2.0 + 1e-9


def test_xcorr_offset_from_gyro_triplets_and_epoch_time():
    rng = np.random.default_rng(3)
    rate_v, rate_i = 100.0, 128.0
    epoch0_us = 1_700_000_000_000_000
    d_true = 4.0137  # Vicon zero is 4.0137 s after the first IMU sample
    tv = np.arange(1000) / rate_v
    ti = np.arange(int(20 * rate_i)) / rate_i
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    # gyro vectors differ from the triad omega by a constant mounting rotation: |.| equal
    om_thigh = _speed(tv)[:, None] * u
    om_shank = (1.5 * _speed(tv + 0.37))[:, None] * u[::-1]
    g_thigh = _speed(ti - d_true)[:, None] * np.array([0.0, 0.0, 1.0])
    g_shank = (1.5 * _speed(ti - d_true + 0.37))[:, None] * np.array([1.0, 0.0, 0.0])
    g_thigh = g_thigh + rng.normal(0, 0.02, g_thigh.shape)
    t_us = epoch0_us + np.round(ti * 1e6).astype(np.int64)
    off, res = xcorr_offset(
        [om_thigh, om_shank], rate_v, [g_thigh, g_shank], [t_us, t_us], XcorrSettings((-5.0, 15.0))
    )
    assert abs(res.lag_s - d_true) < 2e-3
    assert off == pytest.approx(epoch0_us / 1e6 + d_true, abs=2e-3)
    assert res.quality > 0.99


def test_xcorr_offset_does_not_interpolate_across_a_dropout():
    rate_v, rate_i = 100.0, 128.0
    d_true = 2.5
    tv = np.arange(1000) / rate_v
    ti = np.arange(int(20 * rate_i)) / rate_i
    keep = (ti < 6.0) | (ti > 9.5)  # 3.5 s wireless dropout inside the Vicon trial
    g = (_speed(ti - d_true)[:, None] * np.array([0.0, 1.0, 0.0]))[keep]
    t_us = 1_600_000_000_000_000 + np.round(ti[keep] * 1e6).astype(np.int64)
    om = _speed(tv)[:, None] * np.array([1.0, 0.0, 0.0])
    off, res = xcorr_offset([om], rate_v, [g], [t_us], XcorrSettings((-5.0, 15.0), max_gap_s=0.1))
    assert abs(res.lag_s - d_true) < 1e-3 and res.quality > 0.999
    _, res_interp = xcorr_offset(
        [om], rate_v, [g], [t_us], XcorrSettings((-5.0, 15.0), max_gap_s=1e9)
    )
    assert res_interp.quality < res.quality  # a straight line across the gap hurts
