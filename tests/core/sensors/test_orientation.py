"""Orientation sources of the measured-IMU path (analysis.core.sensors.orientation).

The synthetic hinge of analysis.cohort.hinge (exact orientations and gyroscopes) is
put into a Z-up world and given artefact-free, noise-free accelerometers (second differences
of the sensor positions at 1 kHz) and magnetometers (a homogeneous Earth field), decimated to
100 Hz. The true relative orientation is then known exactly; every option must recover it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.orientation import (
    ORIENTATIONS,
    estimate_orientations,
    gyro_interval_mean,
    heading_offset_from_hinge,
    rotate_heading,
    vqf_offline_9d,
)
from analysis.errors import InputError
from tests.synthetic import raw_hinge

RATE_HZ = 100.0


@pytest.fixture(scope="module")
def hinge():
    return raw_hinge()


def _rel_error_deg(est, rel_true) -> np.ndarray:
    ra = Rotation.from_quat(est.q_thigh_wxyz, scalar_first=True)
    rb = Rotation.from_quat(est.q_shank_wxyz, scalar_first=True)
    return np.degrees(((ra.inv() * rb) * rel_true.inv()).magnitude())


@pytest.mark.parametrize("method", ORIENTATIONS)
def test_each_option_recovers_the_exact_relative_orientation(hinge, method):
    _, imu, rel = hinge
    est = estimate_orientations(imu["thigh"], imu["shank"], RATE_HZ, method)
    err = _rel_error_deg(est, rel)
    settled = imu["thigh"].time_s >= imu["thigh"].time_s[0] + 5.0  # filters' initial transient
    assert est.method == method
    assert err[settled].max() < 0.5, (method, err[settled].max())
    if method == "onboard":
        assert err.max() < 1e-9


def test_half_sample_gyro_convention_matters(hinge):
    """Instantaneous gyro samples read as interval means put the estimate Ts/2 early."""
    _, imu, rel = hinge
    q = {}
    for inst in (True, False):
        qa, qb = (
            vqf_offline_9d(s.gyro_rad_s, s.acc_m_s2, s.mag_ut, RATE_HZ, instantaneous_gyro=inst)
            for s in (imu["thigh"], imu["shank"])
        )
        q[inst] = np.median(
            np.degrees(
                (
                    (
                        Rotation.from_quat(qa, scalar_first=True).inv()
                        * Rotation.from_quat(qb, scalar_first=True)
                    )
                    * rel.inv()
                ).magnitude()[500:]
            )
        )
    assert q[True] < 0.2 < 0.4 < q[False]
    g = np.array([[1.0, 0, 0], [3.0, 0, 0], [5.0, 0, 0]])
    np.testing.assert_allclose(gyro_interval_mean(g)[:, 0], [1.0, 2.0, 4.0])


def test_heading_correction_recovers_an_injected_constant_offset(hinge):
    (ja, jb), imu, _ = hinge
    delta0 = np.deg2rad(73.0)
    q_b = rotate_heading(imu["shank"].quat_wxyz, delta0)  # the shank's frame turned by 73 deg
    for window in (None, 10.0):
        h = heading_offset_from_hinge(imu["thigh"].quat_wxyz, q_b, ja, jb, RATE_HZ, window_s=window)
        assert np.degrees(abs(h.constant_rad + delta0)) < 0.01
        np.testing.assert_allclose(np.degrees(h.delta_rad), -73.0, atol=0.05)
        assert h.residual_deg < 0.01
    # and through the whole 6D pipeline (own heading per sensor, axes estimated): the corrected
    # relative orientation is the true one, whatever offset the two 6D frames had
    est = estimate_orientations(imu["thigh"], imu["shank"], RATE_HZ, "vqf6d-heading")
    assert est.info["heading_pairing_rule"] == "joint-position"
    assert abs(est.info["heading_residual_deg"]) < 0.5


def test_heading_follows_a_slow_drift(hinge):
    (ja, jb), imu, _ = hinge
    t = imu["thigh"].time_s - imu["thigh"].time_s[0]
    drift = np.deg2rad(40.0 + 0.5 * t)  # 0.5 deg/s
    q_b = rotate_heading(imu["shank"].quat_wxyz, drift)
    h = heading_offset_from_hinge(imu["thigh"].quat_wxyz, q_b, ja, jb, RATE_HZ, window_s=4.0)
    inner = (t > 3) & (t < t[-1] - 3)
    err = np.degrees(np.angle(np.exp(1j * (h.delta_rad + drift))))
    assert np.abs(err[inner]).max() < 0.2


def test_bad_inputs_give_one_line_errors(hinge):
    _, imu, _ = hinge
    with pytest.raises(InputError, match="unknown orientation source 'kalman'"):
        estimate_orientations(imu["thigh"], imu["shank"], RATE_HZ, "kalman")
    no_mag = ImuSeries(imu["shank"].time_s, None, imu["shank"].gyro_rad_s, imu["shank"].acc_m_s2)
    with pytest.raises(InputError, match="needs the magnetometer of the shank"):
        estimate_orientations(imu["thigh"], no_mag, RATE_HZ, "vqf-offline")
    with pytest.raises(InputError, match="no onboard orientation"):
        estimate_orientations(imu["thigh"], no_mag, RATE_HZ, "onboard")
    gyro = imu["thigh"].gyro_rad_s.copy()
    gyro[10] = np.nan
    with pytest.raises(InputError, match="NaN"):
        vqf_offline_9d(gyro, imu["thigh"].acc_m_s2, imu["thigh"].mag_ut, RATE_HZ)
