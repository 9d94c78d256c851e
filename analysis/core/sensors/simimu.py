"""The "simulated IMU" of a marker triad (McGrath et al. 2018, section 3.3).

The paper controls for IMU orientation-filter error by building an IMU-like coordinate system
from the three markers fixed on each IMU housing: its orientation relative to the Vicon frame
plays the role of the filtered IMU orientation, and its discrete angular velocity at the Vicon
rate plays the role of the gyroscope. Both then go through exactly the same method
(:func:`analysis.core.flexion.knee_flexion`) as measured IMU data.

Frame construction (see :func:`analysis.core.kinematics.rotations.triad_frame`): origin at the triad centroid,
``x = unit(p2 - p1)``, ``z`` normal to the triad plane ``unit(x × (p3 - p1))``, ``y = z × x``.
Which marker is p1/p2/p3 only changes the (arbitrary) sensor mounting, to which the method is
invariant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.rotations import (
    body_angular_velocity,
    matrix_to_quat_wxyz,
    triad_frame,
)

__all__ = ["SimulatedIMU", "simulated_imu"]


@dataclass(frozen=True)
class SimulatedIMU:
    """Gyroscope-like output of a marker triad.

    Attributes
    ----------
    quat_wxyz : (N, 4) scalar-first quaternions, sensor (triad) -> lab; NaN where unknown.
    gyro_rad_s : (N, 3) discrete angular velocity in the sensor frame, rad/s.
    d_lab_s : (N, 3, 3) the same orientation as rotation matrices (sensor -> lab).
    origin : (N, 3) triad centroid in the lab frame, in the unit of the input positions.
    rate_hz : sample rate of all the above (the marker rate), Hz.
    """

    quat_wxyz: np.ndarray
    gyro_rad_s: np.ndarray
    d_lab_s: np.ndarray
    origin: np.ndarray
    rate_hz: float


def simulated_imu(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, rate_hz: float) -> SimulatedIMU:
    """Orientation and discrete body-frame angular velocity of a 3-marker triad (section 3.3).

    Parameters
    ----------
    p1, p2, p3 : (N, 3) positions of the triad markers in the lab frame (mm or m; NaN for gaps).
    rate_hz : marker sample rate, Hz.

    Returns
    -------
    :class:`SimulatedIMU`. The angular velocity is the central difference of consecutive
    relative rotations (:func:`analysis.core.kinematics.rotations.body_angular_velocity`), rad/s, in the triad
    frame, so it can be passed to :func:`analysis.core.flexion.knee_flexion` as ``gyro_*``.
    """
    d, origin = triad_frame(p1, p2, p3)
    gyro = body_angular_velocity(d, rate_hz)
    return SimulatedIMU(
        quat_wxyz=matrix_to_quat_wxyz(d),
        gyro_rad_s=gyro,
        d_lab_s=d,
        origin=origin,
        rate_hz=float(rate_hz),
    )
