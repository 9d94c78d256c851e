"""Onboard orientation estimate of a simulated Opal: a causal 9D sensor-fusion filter.

Paper section 3.3: the Opal's orientation comes from the manufacturer's onboard filter
(an unscented Kalman filter) fusing gyroscope, accelerometer and magnetometer. The APDM
filter is not available, so the generator runs the maintained VQF filter (Laidig & Seel,
"VQF: Highly accurate IMU orientation estimation with bias estimation and magnetic
disturbance rejection", Information Fusion 91, 2023; python package ``vqf``) causally on the
simulated raw signals, sample by sample from the first IMU sample (the recording starts
before the Vicon, which gives the filter its warm-up). Every orientation error in the
files therefore comes out of the filter: heading errors from the disturbed room field,
tilt errors during dynamics, divergence after a physical fault.

VQF's ``quat9D`` is the rotation from the sensor frame to its Earth frame (ENU, Z up,
magnetic north along +Y), scalar first: ``v_E = q ⊗ v_S ⊗ q*`` — already the compendium's
convention (docs/architecture.md); this was checked numerically (a static tilted sensor's
``quat9D`` equals the sensor→ENU rotation), see tests/cohort/test_instruments.py.
"""

from __future__ import annotations

import numpy as np
import vqf

__all__ = ["onboard_orientation"]


def onboard_orientation(
    gyro_rad_s: np.ndarray,
    acc_m_s2: np.ndarray,
    mag_ut: np.ndarray,
    rate_hz: float,
    options: dict | None = None,
    *,
    warmup: dict | None = None,
) -> dict:
    """Run VQF causally over a recording; returns ``quat_wxyz`` (N, 4) sensor→Earth (ENU).

    Inputs (N, 3): gyroscope rad/s, accelerometer m/s², magnetometer µT (any unit for VQF),
    sensor frame, at ``rate_hz``. ``options`` are VQF keyword parameters (e.g. ``tauAcc``).
    ``warmup`` (optional dict of the same three keys, M samples) is fed to the filter first,
    as the samples before the recording of a sensor that was already running; its outputs are
    dropped. Also returns the filter's ``bias_rad_s`` (N, 3) and ``mag_dist`` (N,) for
    diagnostics. Section 3.3 (manufacturer's onboard fusion).
    """
    ts = 1.0 / float(rate_hz)
    f = vqf.VQF(ts, ts, ts, **(options or {}))
    if warmup is not None:
        f.updateBatch(
            np.ascontiguousarray(warmup["gyro_rad_s"], dtype=float),
            np.ascontiguousarray(warmup["acc_m_s2"], dtype=float),
            np.ascontiguousarray(warmup["mag_ut"], dtype=float),
        )
    out = f.updateBatch(
        np.ascontiguousarray(gyro_rad_s, dtype=float),
        np.ascontiguousarray(acc_m_s2, dtype=float),
        np.ascontiguousarray(mag_ut, dtype=float),
    )
    q = np.asarray(out["quat9D"], dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    # fix the sign convention w >= 0 per sample is not done: keep the filter's continuous series
    return {
        "quat_wxyz": q,
        "bias_rad_s": np.asarray(out["bias"], dtype=float),
        "mag_dist": np.asarray(out["magDistDetected"], dtype=bool),
    }
