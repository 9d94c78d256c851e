"""Whether an IMU's raw signals are of a right-handed frame, from the signals alone.

The orientation filters (:mod:`analysis.core.sensors.orientation`) and the method's relative angular
velocity (section 2, eq. 1) integrate the gyroscope with right-handed rotation kinematics.
A file whose axis labels make a *mirror* of the sensor frame (an odd relabelling: two axes
swapped, or one axis reversed) breaks them without any visible error. That can happen when the
channels do not say which axis is which: Delsys Trigno IM sensors name them Pitch, Roll, Yaw
(:mod:`analysis.io.c3d_imu`).

:func:`check_handedness` tells a mirror from the frame itself. While a segment's specific force
is close to g it points (nearly) up, a direction fixed in the world. So over a short window
(:data:`WINDOW_S`) the gyroscope, integrated with right-handed kinematics, must carry the
window's first low-passed force direction onto its last: ``u(t+T) = R(t, t+T)^T u(t)``. The
same prediction is made for the mirrored reading (the Z components of the gyroscope and the
accelerometer reversed, which makes a mirror right-handed; any other mirror differs from it by
a rotation, which the method does not see). The median prediction error of each hypothesis is
compared over the windows where the force magnitude is within
:data:`MAX_FORCE_DEV_M_S2` of g at both ends and the segment turns by at least
:data:`MIN_TURN_DEG`. A hypothesis wins when its error is below :data:`DECISIVE_RATIO` times
the other's, else the check is undecided.

Measured with ``bench/imu_eval.py``'s recordings and the embedded cohort's Opal files (seed
20180619):

* The real recordings' 13 sensors, read as stored: 11 give an error ratio (right-handed /
  mirrored) of 0.13-0.65 and are found right-handed. The OpenSense walk's right thigh gives
  0.76 and is undecided, and the APDM pendulum's lowest link has too few windows to be
  checked. Each recording mirrored gives the inverse ratio.
* The cohort's 296 sensors are short TUG trials with soft-tissue motion. 276 are right-handed,
  19 undecided, and one is wrong: Y6 TUG06's shank, ratio 2.0.

So the check is not strong enough to overrule a file that states its axes. It is used only
where the reading would otherwise be a guess: to choose between the two readings of axes a
file does not name (:mod:`analysis.io.c3d_imu`, Pitch / Roll / Yaw). Undecided, it keeps the
default reading and says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.filtering import butter_zero_phase_sos, lowpass, lowpass_runs
from analysis.core.kinematics.vertical import G_M_S2

__all__ = [
    "WINDOW_S",
    "MAX_WINDOWS",
    "MIN_WINDOWS",
    "MIN_TURN_DEG",
    "MAX_FORCE_DEV_M_S2",
    "DECISIVE_RATIO",
    "MIRROR",
    "HandednessCheck",
    "check_handedness",
]

#: window over which the gyroscope carries the force direction (s): long enough for the
#: segment to turn by several degrees in gait, short enough for gyroscope bias not to matter
WINDOW_S = 0.25
#: at most this many windows, evenly spread over the recording
MAX_WINDOWS = 3000
#: fewer usable windows than this: not checked
MIN_WINDOWS = 50
#: a window counts only when the integrated rotation is at least this (deg)
MIN_TURN_DEG = 5.0
#: ... and the low-passed force magnitude is within this of g at both ends (m/s^2)
MAX_FORCE_DEV_M_S2 = 1.5
#: low-pass of the force direction (Hz): gait's linear accelerations are mostly above it
FORCE_LOWPASS_HZ = 2.0
#: recordings sampled much faster are checked at about this rate (Hz; gyroscope low-passed first)
CHECK_RATE_HZ = 100.0
#: a hypothesis wins when its median error is below this times the other's
DECISIVE_RATIO = 0.75
#: the relabelling that makes a mirrored reading right-handed (applied to every vector signal)
MIRROR = np.array([1.0, 1.0, -1.0])


@dataclass(frozen=True)
class HandednessCheck:
    """The result of :func:`check_handedness`.

    verdict : "right-handed", "mirrored", "undecided" or "not checked".
    error_deg, mirrored_error_deg : median prediction error of each hypothesis (deg; NaN when
        not checked); ratio : their quotient (right-handed / mirrored); windows : windows used.
    """

    verdict: str
    error_deg: float = float("nan")
    mirrored_error_deg: float = float("nan")
    ratio: float = float("nan")
    windows: int = 0


def _median_error_deg(u: np.ndarray, ok_u: np.ndarray, w: np.ndarray, rate_hz: float):
    """Median angle (deg) between each window's predicted and observed end direction, and the
    number of windows used (module docstring). ``u`` (N, 3) unit force directions, ``ok_u``
    where the force is near g, ``w`` (N, 3) rad/s."""
    n = u.shape[0]
    d = max(2, int(round(WINDOW_S * rate_hz)))
    if n <= d + 1:
        return float("nan"), 0
    starts = np.unique(np.linspace(0, n - d - 1, min(MAX_WINDOWS, n - d)).astype(int))
    rot = Rotation.identity(starts.size)
    for j in range(d):  # compose the window's increments (d ~ 25 vectorised steps)
        rot = rot * Rotation.from_rotvec(np.nan_to_num(w[starts + j]) / rate_hz)
    pred, obs = rot.inv().apply(u[starts]), u[starts + d]
    fine = np.isfinite(w[starts[:, None] + np.arange(d)]).all(axis=(1, 2))
    keep = ok_u[starts] & ok_u[starts + d] & fine
    keep &= np.degrees(rot.magnitude()) >= MIN_TURN_DEG
    if keep.sum() < MIN_WINDOWS:
        return float("nan"), int(keep.sum())
    c = np.clip(np.sum(pred[keep] * obs[keep], axis=1), -1.0, 1.0)
    return float(np.median(np.degrees(np.arccos(c)))), int(keep.sum())


def check_handedness(
    acc_m_s2: np.ndarray, gyro_rad_s: np.ndarray, rate_hz: float
) -> HandednessCheck:
    """Whether (N, 3) specific force (m/s^2) and angular velocity (rad/s) of one sensor, on a
    uniform clock at ``rate_hz``, are of a right-handed frame (module docstring)."""
    f = np.asarray(acc_m_s2, float)
    w = np.asarray(gyro_rad_s, float)
    f = lowpass(f, FORCE_LOWPASS_HZ, rate_hz)
    step = int(float(rate_hz) // CHECK_RATE_HZ)
    if step >= 2:  # an analog clock (1-2 kHz): the check at about CHECK_RATE_HZ
        sos = butter_zero_phase_sos(0.4 * float(rate_hz) / step, float(rate_hz), order=2)
        w, f, rate_hz = lowpass_runs(w, sos)[::step], f[::step], float(rate_hz) / step
    mag = np.linalg.norm(f, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = f / mag[:, None]
    ok = np.isfinite(u).all(axis=1) & (np.abs(mag - G_M_S2) <= MAX_FORCE_DEV_M_S2)
    e_r, n = _median_error_deg(u, ok, w, rate_hz)
    e_m, _ = _median_error_deg(u * MIRROR, ok, w * MIRROR, rate_hz)
    if not (np.isfinite(e_r) and np.isfinite(e_m)):
        return HandednessCheck("not checked", windows=n)
    ratio = e_r / e_m if e_m > 0 else float("inf")
    if e_r <= DECISIVE_RATIO * e_m:
        verdict = "right-handed"
    elif e_m <= DECISIVE_RATIO * e_r:
        verdict = "mirrored"
    else:
        verdict = "undecided"
    return HandednessCheck(verdict, e_r, e_m, ratio, n)
