"""The two segments' samples that travel together through the method (section 2, 3.3).

:class:`PairedSegments` is one recording of the thigh sensor (frame A) and the shank sensor
(frame B) on one clock: their orientations, angular velocities, specific forces, the sample
rate, the knee-centre geometry and the vertical of the common frame G. The method's steps
(:func:`analysis.core.flexion.knee_flexion`, the motion classes, the sign, the axis
estimators of :mod:`analysis.core.estimate`) take this record instead of the same ten arrays
passed from hand to hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.filtering import LowpassedPair
from analysis.core.kinematics.geometry import SegmentGeometry
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix

__all__ = ["PairedSegments"]


def _rows(x, width: int, name: str, n: int | None) -> np.ndarray:
    a = np.atleast_2d(np.asarray(x, float))
    if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
        want = f"({'N' if n is None else n}, {width})"
        raise ValueError(f"{name} must be {want}; got {a.shape}")
    return a


@dataclass(frozen=True)
class PairedSegments:
    """The thigh (A) and shank (B) sensors of one recording, sample by sample on one clock.

    d_g_a, d_g_b : (N, 3, 3) orientations sensor -> G (the matrices of the scalar-first
        quaternions; NaN where unknown).
    gyro_thigh_rad_s, gyro_shank_rad_s : (N, 3) body-frame angular velocity, rad/s.
    rate_hz : sample rate of the (evenly sampled) series, Hz, or None (then the motion classes,
        and the sign rules that read them, are left out).
    acc_thigh_m_s2, acc_shank_m_s2 : (N, 3) body-frame specific force, m/s^2, or None.
    geometry : knee-centre -> sensor vectors (:class:`analysis.core.kinematics.geometry.
        SegmentGeometry`, from markers or accelerometers), or None.
    up_g : (3,) the vertical of G (lab vertical for marker triads, Earth Z for IMUs).
    q_thigh_wxyz, q_shank_wxyz : (N, 4) the scalar-first quaternions of ``d_g_a``/``d_g_b``
        when the caller has them (the Seel estimator reads them), else None.
    gyro_lowpassed : the two gyroscopes low-passed once
        (:func:`analysis.core.kinematics.filtering.lowpassed_pair` of ``gyro_thigh_rad_s`` and
        ``gyro_shank_rad_s``), which the steps that need that low-pass reuse, or None (each
        step filters for itself).

    Shapes are checked when the record is built (ValueError).

    >>> import numpy as np
    >>> eye = np.tile(np.eye(3), (5, 1, 1))
    >>> s = PairedSegments(eye, eye, np.zeros((5, 3)), np.zeros((5, 3)), rate_hz=100.0)
    >>> s.n_samples, s.rate_hz
    (5, 100.0)
    >>> PairedSegments(eye, eye[:4], np.zeros((5, 3)), np.zeros((5, 3)))
    Traceback (most recent call last):
    ...
    ValueError: d_g_a/d_g_b must be (5, 3, 3); got (5, 3, 3), (4, 3, 3)
    """

    d_g_a: np.ndarray
    d_g_b: np.ndarray
    gyro_thigh_rad_s: np.ndarray
    gyro_shank_rad_s: np.ndarray
    rate_hz: float | None = None
    acc_thigh_m_s2: np.ndarray | None = None
    acc_shank_m_s2: np.ndarray | None = None
    geometry: SegmentGeometry | None = None
    up_g: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 1.0)
    q_thigh_wxyz: np.ndarray | None = None
    q_shank_wxyz: np.ndarray | None = None
    gyro_lowpassed: LowpassedPair | None = None

    def __post_init__(self) -> None:
        w_a = _rows(self.gyro_thigh_rad_s, 3, "gyro_thigh_rad_s", None)
        n = w_a.shape[0]
        set_ = object.__setattr__
        set_(self, "gyro_thigh_rad_s", w_a)
        set_(self, "gyro_shank_rad_s", _rows(self.gyro_shank_rad_s, 3, "gyro_shank_rad_s", n))
        d_a, d_b = np.asarray(self.d_g_a, float), np.asarray(self.d_g_b, float)
        if d_a.shape != (n, 3, 3) or d_b.shape != (n, 3, 3):
            raise ValueError(f"d_g_a/d_g_b must be ({n}, 3, 3); got {d_a.shape}, {d_b.shape}")
        set_(self, "d_g_a", d_a)
        set_(self, "d_g_b", d_b)
        for name, width in (
            ("acc_thigh_m_s2", 3),
            ("acc_shank_m_s2", 3),
            ("q_thigh_wxyz", 4),
            ("q_shank_wxyz", 4),
        ):
            if getattr(self, name) is not None:
                set_(self, name, _rows(getattr(self, name), width, name, n))
        lp = self.gyro_lowpassed
        if lp is not None and (np.shape(lp.thigh) != (n, 3) or np.shape(lp.shank) != (n, 3)):
            raise ValueError(
                f"gyro_lowpassed must be two ({n}, 3) series; got "
                f"{np.shape(lp.thigh)}, {np.shape(lp.shank)}"
            )

    @classmethod
    def from_quaternions(
        cls, q_thigh_wxyz, q_shank_wxyz, gyro_thigh_rad_s, gyro_shank_rad_s, **fields
    ) -> PairedSegments:
        """The record from (N, 4) scalar-first quaternions sensor -> G (section 2) and (N, 3)
        gyroscopes; ``fields`` are the record's other fields (``d_g_a``/``d_g_b`` when the
        caller has the matrices already, so they are not converted twice). ValueError on
        inconsistent shapes.

        >>> import numpy as np
        >>> q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
        >>> PairedSegments.from_quaternions(q, q, np.zeros((3, 3)), np.zeros((3, 3))).d_g_a[0]
        array([[1., 0., 0.],
               [0., 1., 0.],
               [0., 0., 1.]])
        """
        q_a = np.atleast_2d(np.asarray(q_thigh_wxyz, float))
        q_b = np.atleast_2d(np.asarray(q_shank_wxyz, float))
        w_a = np.atleast_2d(np.asarray(gyro_thigh_rad_s, float))
        w_b = np.atleast_2d(np.asarray(gyro_shank_rad_s, float))
        n = q_a.shape[0]
        if q_a.shape != (n, 4) or q_b.shape != (n, 4) or w_a.shape != (n, 3) or w_b.shape != (n, 3):
            raise ValueError(
                "shapes must be (N,4),(N,4),(N,3),(N,3); got "
                f"{q_a.shape}, {q_b.shape}, {w_a.shape}, {w_b.shape}"
            )
        d_a = fields.pop("d_g_a", None)
        d_b = fields.pop("d_g_b", None)
        return cls(
            quat_wxyz_to_matrix(q_a) if d_a is None else d_a,
            quat_wxyz_to_matrix(q_b) if d_b is None else d_b,
            w_a,
            w_b,
            q_thigh_wxyz=q_a,
            q_shank_wxyz=q_b,
            **fields,
        )

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.gyro_thigh_rad_s.shape[0])
