"""The decimated motion classifier (analysis.core.motion.decimate) against the full-rate one.

The same synthetic motions and estimation as tests/core/motion/test_classify.py, at 128 Hz
(the Opal's rate: decimated by 2): the labels must agree on >= 99 % of samples
(issue 26's bar), the timeline must be at the input's rate, and the events a sign rule reads at
a sample must be at full-rate samples (a mid-swing peak at the largest full-rate shank rate
near it; take-off and landing as the full-rate classifier finds them). The recordings on which
the bar is not met yet (real ones) are in bench/motion_decimation.py's table.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from analysis.core.motion.classify import classify_motion
from analysis.core.motion.decimate import classify_motion_decimated, decimation_factor
from analysis.core.motion.features import unit
from tests.synthetic import estimate_path, make_motion

RATE_HZ = 128.0


@cache
def _pair(kind, path):
    h = make_motion(kind, "lateral", rate_hz=RATE_HZ, seed=3)
    _, inputs, rate = estimate_path(h, path)
    return inputs, rate, classify_motion(inputs, rate), classify_motion_decimated(inputs, rate)


def test_factor():
    assert decimation_factor(128.0) == 2
    assert decimation_factor(100.0) == 2
    assert decimation_factor(250.0) == 5
    assert decimation_factor(60.0) == 1


@pytest.mark.parametrize("path", ["markers", "imu"])
@pytest.mark.parametrize("kind", ["sts-normal", "squat-90", "cmj", "run-3.5", "walk", "tug"])
def test_labels_agree(kind, path):
    inputs, rate, full, dec = _pair(kind, path)
    assert dec.codes.shape == full.codes.shape and dec.rate_hz == full.rate_hz
    assert np.mean(dec.codes == full.codes) >= 0.99
    assert dec.thigh_inclination_deg.shape == full.codes.shape
    # the windows tile the recording at the full rate
    assert dec.windows[0][0] == 0.0
    assert dec.windows[-1][1] == pytest.approx(full.codes.size / rate)


@pytest.mark.parametrize("kind", ["walk", "run-3.5"])
def test_swing_peaks_at_full_rate(kind):
    inputs, rate, full, dec = _pair(kind, "imu")
    peaks = np.asarray(dec.events["swing_peak_s"])
    assert peaks.size >= 4
    k = np.rint(peaks * rate).astype(int)
    y = np.abs(inputs.gyro_b_rad_s @ unit(inputs.axis_b))
    # each refined peak is a local maximum of the full-rate shank rate about the knee axis
    assert np.all(y[k] >= y[np.clip(k - 1, 0, y.size - 1)])
    assert np.all(y[k] >= y[np.clip(k + 1, 0, y.size - 1)])


def test_flights_at_full_rate():
    inputs, rate, full, dec = _pair("cmj", "imu")
    assert len(full.events["takeoff_s"]) >= 1
    assert dec.events["takeoff_s"] == full.events["takeoff_s"]
    assert dec.events["landing_s"] == full.events["landing_s"]


@pytest.mark.parametrize("kind", ["walk", "sts-normal"])
def test_a_vibration_above_the_decimated_nyquist_does_not_fold_into_the_classes(kind):
    """A vibration of both gyroscopes (1.5 rad/s on the shank) 4 Hz below the decimated rate:
    every ``q``-th sample alone would fold it to 4 Hz, into the gait and stillness bands (63-73 %
    agreement when this test was written); the anti-aliasing low-pass keeps the decimated labels
    with the full-rate classifier's on the same inputs."""
    inputs, rate, _, _ = _pair(kind, "imu")
    freq = rate / decimation_factor(rate) - 4.0
    t = np.arange(inputs.n) / rate
    vib = 1.5 * np.sin(2 * np.pi * freq * t)[:, None] * np.array([1.0, 0.5, -0.5])
    shaken = replace(
        inputs,
        gyro_a_rad_s=np.asarray(inputs.gyro_a_rad_s) + 0.7 * vib,
        gyro_b_rad_s=np.asarray(inputs.gyro_b_rad_s) + vib,
    )
    full = classify_motion(shaken, rate)
    dec = classify_motion_decimated(shaken, rate)
    assert np.mean(dec.codes == full.codes) >= 0.97


@pytest.mark.parametrize("kind", ["sts-normal", "squat-90"])
def test_slow_samples_at_full_rate(kind):
    """The timeline's slow samples (what the datum's standing evidence keeps) come back at the
    input's rate, as the full-rate classifier's."""
    _, _, full, dec = _pair(kind, "imu")
    assert full.slow is not None and dec.slow is not None
    assert dec.slow.shape == full.slow.shape
    assert np.mean(dec.slow == full.slow) >= 0.97


def test_missing_samples_stay_unknown():
    inputs, rate, _, _ = _pair("walk", "imu")
    g = np.array(inputs.gyro_b_rad_s, float)
    g[500:540] = np.nan
    dec = classify_motion_decimated(replace(inputs, gyro_b_rad_s=g), rate)
    assert np.all(dec.codes[500:540] == 0)  # "unknown"
    assert np.mean(dec.codes[:400] != 0) > 0.5
