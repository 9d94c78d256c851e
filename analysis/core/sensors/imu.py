"""One IMU's samples, whatever file they came from (paper section 3.3, "IMU").

:class:`ImuSeries` is the record every IMU reader of :mod:`analysis.io` returns and the one
estimation path (:mod:`analysis.core.estimate`) takes: the sensor's timestamps, its onboard
orientation (if the file has one), its body-frame angular velocity and specific force, and
its magnetic field (if recorded). Each reader has one constructor that builds it
(docs/architecture.md, "IMU formats"); this module only holds the record, its shape checks
and the one derived quantity a reader may need, the angular velocity of an orientation-only
table (:func:`gyro_from_orientation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.rotations import body_angular_velocity, quat_wxyz_to_matrix

__all__ = ["ImuSeries", "gyro_from_orientation"]


def _rows(a, width: int | None, name: str, n: int | None) -> np.ndarray | None:
    """``a`` as a float array of shape (n, width) (or (n,) when width is None); None stays."""
    if a is None:
        return None
    x = np.asarray(a, dtype=float)
    want = (x.shape[0] if n is None else n,) + (() if width is None else (width,))
    if x.shape != want:
        raise ValueError(f"ImuSeries.{name}: shape {x.shape}, expected {want}")
    return x


@dataclass(frozen=True)
class ImuSeries:
    """One IMU's samples on its own clock (section 3.3).

    time_s : (N,) increasing sample times, s (any origin shared by the sensors of a recording).
    quat_wxyz : (N, 4) scalar-first orientation sensor -> Earth (the onboard filter's), or None.
    gyro_rad_s : (N, 3) body-frame angular velocity, rad/s.
    acc_m_s2 : (N, 3) body-frame specific force, m/s^2, or None (an orientation-only table).
    mag_ut : (N, 3) body-frame magnetic field, µT, or None.

    The arrays are stored as float64; a shape that does not match ``time_s`` is a ValueError
    (the readers check the user's file first and name it in an InputError).
    """

    time_s: np.ndarray
    quat_wxyz: np.ndarray | None
    gyro_rad_s: np.ndarray
    acc_m_s2: np.ndarray | None
    mag_ut: np.ndarray | None = None

    def __post_init__(self):
        t = _rows(self.time_s, None, "time_s", None)
        n = t.shape[0]
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "quat_wxyz", _rows(self.quat_wxyz, 4, "quat_wxyz", n))
        object.__setattr__(self, "gyro_rad_s", _rows(self.gyro_rad_s, 3, "gyro_rad_s", n))
        object.__setattr__(self, "acc_m_s2", _rows(self.acc_m_s2, 3, "acc_m_s2", n))
        object.__setattr__(self, "mag_ut", _rows(self.mag_ut, 3, "mag_ut", n))

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.time_s.shape[0])

    def take(self, index) -> ImuSeries:
        """The samples at ``index`` (an integer or boolean index, or a slice, along time)."""

        def pick(a):
            return None if a is None else a[index]

        return ImuSeries(
            pick(self.time_s),
            pick(self.quat_wxyz),
            pick(self.gyro_rad_s),
            pick(self.acc_m_s2),
            pick(self.mag_ut),
        )


def gyro_from_orientation(time_s: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """Body-frame angular velocity (N, 3) rad/s from an orientation series (N, 4) sampled at
    ``time_s`` (N,) s: the central difference of the rotation increments at the median sample
    rate (:func:`analysis.core.kinematics.rotations.body_angular_velocity`, as section 3.3 derives the
    simulated IMU's gyroscope from the marker triads). For a file that records the
    orientation but not the gyroscope (e.g. an OpenSense ``*_orientations.sto`` table); the
    reader says so in a reading note."""
    t = np.asarray(time_s, dtype=float)
    if t.size < 2:
        return np.full((t.size, 3), np.nan)
    rate_hz = 1.0 / float(np.median(np.diff(t)))
    return body_angular_velocity(quat_wxyz_to_matrix(np.asarray(quat_wxyz, float)), rate_hz)
