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
from analysis.core.kinematics.vertical import G_M_S2
from analysis.core.sensors.imu import ImuSeries

__all__ = ["SimulatedIMU", "simulated_imu", "earth_from_lab", "virtual_imu"]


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


def earth_from_lab(up_lab) -> np.ndarray:
    """(3, 3) rotation taking lab coordinates to an Earth frame with Z up: the proper rotation
    of least angle that turns the lab's unit upward axis ``up_lab`` (3,) onto +Z (identity for
    a Z-up lab; a quarter turn about X for OpenSim's Y up).

    >>> earth_from_lab([0.0, 1.0, 0.0]) @ [0.0, 1.0, 0.0]
    array([0., 0., 1.])
    """
    u = np.asarray(up_lab, float) / np.linalg.norm(up_lab)
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(u, z), float(u @ z)
    if c < -1.0 + 1e-12:  # upside down: half a turn about X
        return np.diag([1.0, -1.0, -1.0])
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def virtual_imu(sim: SimulatedIMU, up_lab, start_time_s: float = 0.0) -> ImuSeries:
    """A marker triad as a measured IMU: what a sensor on the triad would record (section 3.3).

    Gyroscope: the triad's discrete body angular velocity (:func:`simulated_imu`). Specific
    force: ``D_L_S^T (p'' + g up_lab)`` of the triad origin (mm, differentiated twice;
    :func:`analysis.core.axis.olsson.specific_force_from_poses` is the same formula), in m/s^2.
    Orientation: the triad's, sensor -> an Earth frame with Z along ``up_lab`` (the lab's
    upward axis, e.g. ``(0, 1, 0)`` for OpenSim files; :func:`earth_from_lab`), as an onboard
    filter would report it. Times ``start_time_s + k / rate_hz``. NaN where a marker is.
    """
    rate = float(sim.rate_hz)
    up = np.asarray(up_lab, float) / np.linalg.norm(up_lab)
    dt = 1.0 / rate
    p = np.asarray(sim.origin, float) / 1000.0
    acc_lab = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0) + G_M_S2 * up
    acc = np.einsum("kji,kj->ki", sim.d_lab_s, acc_lab)
    d_e = np.einsum("ij,kjl->kil", earth_from_lab(up), sim.d_lab_s)
    n = sim.gyro_rad_s.shape[0]
    return ImuSeries(
        time_s=float(start_time_s) + np.arange(n) / rate,
        quat_wxyz=matrix_to_quat_wxyz(d_e),
        gyro_rad_s=sim.gyro_rad_s,
        acc_m_s2=acc,
    )
