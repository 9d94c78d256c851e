"""Joint geometry from the data alone: where the knee centre sits relative to each sensor.

The flexion sign rules (:mod:`analysis.core.sign.decide`) need the vectors from the knee centre to each
sensor, in each sensor's frame (a :class:`SegmentGeometry`). Two estimators:

* marker data, :func:`geometry_from_poses`: the functional knee centre, a point fixed in both
  triad frames, ``D_G_A c_A + p_A = D_G_B c_B + p_B`` for all frames, linear least squares in
  ``(c_A, c_B)``; for a hinge the solution is a line (the axis), so the truncated (rcond on the
  singular values) minimum-norm solution is used (the axis point closest to both sensor
  origins), from the 6x6 normal equations; ``u = -c``. The knee-centre path is kept for the
  progression rule.
* IMU-only data, :func:`geometry_from_accelerometers`: the joint point has the same
  acceleration seen from both sensors, ``D_G_A (acc_A + K_A o_A) = D_G_B (acc_B + K_B o_B)``
  with ``K = [dw/dt]x + [w]x^2`` (Seel, Schauer & Raisch 2012, joint position estimation;
  gravity cancels because both accelerometers measure specific force and both orientations
  share G), linear least squares in ``(o_A, o_B)``; ``u = -o``.

:func:`straight_leg_angle` turns the geometry into the eq.-3 angle at which thigh and shank
are collinear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.filtering import lowpassed_pair
from analysis.core.kinematics.linalg import gemv, mv
from analysis.core.kinematics.rotations import skew
from analysis.errors import AxisError

__all__ = [
    "ACC_GEOMETRY_LOWPASS_HZ",
    "ACC_GEOMETRY_MAX_SAMPLES",
    "fit_rows",
    "SegmentGeometry",
    "geometry_from_poses",
    "geometry_from_accelerometers",
    "straight_leg_angle",
]

#: low-pass (Hz) of the accelerometer joint-position inputs (:func:`geometry_from_accelerometers`)
ACC_GEOMETRY_LOWPASS_HZ = 6.0
#: the accelerometer joint-position fit of a longer recording uses this many samples, evenly
#: spread over it (:func:`fit_rows`): six constant unknowns, which a few thousand samples of
#: motion determine; the filter and the gyroscope's derivative still see every sample (a 1-h
#: recording: 460,800 sample pairs, whose per-sample 3 x 3 products took 0.7 s; issue 26)
ACC_GEOMETRY_MAX_SAMPLES = 32_768


# --------------------------------------------------------------------------------------------
# joint geometry and the flexion sign
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SegmentGeometry:
    """Vectors from the knee centre to each sensor origin, in each sensor's own frame.

    u_a : (3,) knee centre -> thigh sensor origin, in frame A (any length unit).
    u_b : (3,) knee centre -> shank sensor origin, in frame B (same unit).
    source : "marker-functional-centre" or "accelerometer-joint-position".
    residual_rms : RMS residual of the least-squares fit (input length or acceleration unit).
    n_used : frames used.
    centre_path : (N, 3) knee-centre trajectory in G (input length unit; NaN where unknown),
        from :func:`geometry_from_poses`, for the progression sign rule; None otherwise.
    """

    u_a: np.ndarray
    u_b: np.ndarray
    source: str
    residual_rms: float
    n_used: int
    centre_path: np.ndarray | None = None


def _truncated_lstsq(m: np.ndarray, rhs: np.ndarray, rcond: float) -> np.ndarray:
    """Minimum-norm least squares, dropping singular values below ``rcond * s_max`` (SVD)."""
    u, s, vt = np.linalg.svd(m, full_matrices=False)
    keep = s > rcond * s[0]
    return vt[keep].T @ ((u[:, keep].T @ rhs) / s[keep])


def _truncated_normal_solve(mtm: np.ndarray, mtb: np.ndarray, rcond: float) -> np.ndarray:
    """The same truncated minimum-norm solution as :func:`_truncated_lstsq` from the normal
    equations: ``M^T M = V diag(s^2) V^T`` (eigh), singular values ``s = sqrt(eigenvalues)``
    below ``rcond * s_max`` dropped, ``x = V_k diag(1/s_k^2) V_k^T M^T b``. Identical to the
    SVD form in exact arithmetic; the rounding error grows with ``s_max/s_min`` squared, which
    ``rcond`` (0.05 -> at most 400) keeps harmless."""
    lam, v = np.linalg.eigh(mtm)
    s = np.sqrt(np.clip(lam, 0.0, None))
    keep = s > rcond * s.max()
    vk = v[:, keep]
    return vk @ ((vk.T @ mtb) / lam[keep])


def _solve_joint_point(
    m1: np.ndarray, m2: np.ndarray, rhs: np.ndarray, rcond: float
) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Solve ``m1[k] x1 - m2[k] x2 = rhs[k]`` over finite k; returns x1, x2, residual RMS, n."""
    nk = rhs.shape[0]
    # a sum is finite only if every term is (NaN and inf propagate): one pass per array, and
    # per frame only when some value is not finite
    if np.isfinite(m1.sum() + m2.sum() + rhs.sum()):
        ok, n = slice(None), nk  # no masked copies
    else:
        ok = (
            np.isfinite(m1.reshape(nk, -1).sum(axis=1))
            & np.isfinite(m2.reshape(nk, -1).sum(axis=1))
            & np.isfinite(rhs.sum(axis=1))
        )
        n = int(ok.sum())
    if n < 3:
        raise AxisError(f"too few finite frames to locate the knee centre: {n}")
    # M = [m1, -m2] stacked over frames (3n x 6); its normal equations by two BLAS products
    # of the (3n, 3) blocks, 6x6 eigen-decomposition (see _truncated_normal_solve)
    a1 = np.ascontiguousarray(m1[ok]).reshape(-1, 3)
    a2 = np.ascontiguousarray(m2[ok]).reshape(-1, 3)
    b = np.ascontiguousarray(rhs[ok]).reshape(-1)
    a12 = a1.T @ a2
    mtm = np.block([[a1.T @ a1, -a12], [-a12.T, a2.T @ a2]])
    mtb = np.concatenate([a1.T @ b, -(a2.T @ b)])
    x = _truncated_normal_solve(mtm, mtb, rcond)
    # |M x - b|^2 = x'(M'M)x - 2 x'M'b + b'b, from the 6x6 normal equations (no pass over M)
    sq = float(x @ mtm @ x - 2.0 * (x @ mtb) + b @ b)
    res = float(np.sqrt(max(sq, 0.0) / b.size))
    return x[:3], x[3:], res, n


def geometry_from_poses(
    d_g_a: np.ndarray,
    p_a: np.ndarray,
    d_g_b: np.ndarray,
    p_b: np.ndarray,
    *,
    rcond: float = 0.05,
) -> SegmentGeometry:
    """Functional knee centre from two rigid-body pose series (marker triads).

    Solves ``D_G_A c_A + p_A = D_G_B c_B + p_B`` for all finite frames by linear least squares
    in the six unknowns ``(c_A, c_B)`` (the knee centre in each sensor frame, relative to its
    origin). For a hinge the solutions form a line (the axis); the truncated-SVD minimum-norm
    solution (singular values below ``rcond * s_max`` dropped) picks the axis point closest to
    both sensor origins. The returned vectors are ``u = -c`` (knee centre -> sensor origin).

    Parameters
    ----------
    d_g_a, d_g_b : (N, 3, 3) sensor -> lab orientations. p_a, p_b : (N, 3) sensor origins in
        the lab frame (e.g. triad centroids, mm).

    The result also carries the knee-centre path in the lab (``centre_path``), used by the
    progression sign rule of :func:`knee_flexion`.
    """
    d_g_a = np.asarray(d_g_a, dtype=float)
    d_g_b = np.asarray(d_g_b, dtype=float)
    p_a = np.asarray(p_a, dtype=float)
    p_b = np.asarray(p_b, dtype=float)
    c_a, c_b, res, n = _solve_joint_point(d_g_a, d_g_b, p_b - p_a, rcond)
    # knee-centre path in the lab (the thigh-side prediction; NaN where the thigh pose is)
    path = gemv(d_g_a, c_a) + p_a
    return SegmentGeometry(-c_a, -c_b, "marker-functional-centre", res, n, centre_path=path)


def fit_rows(n: int, max_samples: int = ACC_GEOMETRY_MAX_SAMPLES) -> np.ndarray | None:
    """Sample indices of a least-squares fit over an ``n``-sample recording: ``max_samples``
    indices evenly spread from the first sample to the last (increasing, distinct), or None
    when ``n`` is at most ``max_samples`` (every sample is fitted).

    >>> fit_rows(10, 4)
    array([0, 3, 6, 9])
    >>> fit_rows(4, 4) is None
    True
    """
    if n <= max_samples:
        return None
    return np.linspace(0, n - 1, max_samples).round().astype(np.int64)


def geometry_from_accelerometers(
    segments,
    *,
    rcond: float = 0.05,
    lowpass_hz: float | None = ACC_GEOMETRY_LOWPASS_HZ,
) -> SegmentGeometry:
    """Joint-to-sensor vectors from accelerometers and gyroscopes (cf. Seel et al. 2012).

    The knee centre has one acceleration; seen from sensor i at offset ``o_i`` (sensor ->
    joint, in frame i) its specific force is ``acc_i + K_i o_i`` with
    ``K_i = [dw_i/dt]x + [w_i]x^2``. Hence ``D_G_A (acc_A + K_A o_A) = D_G_B (acc_B + K_B o_B)``
    (gravity cancels: both accelerometers measure specific force, both orientations map to the
    same G). Linear least squares in ``(o_A, o_B)`` with the same truncated-SVD minimum norm as
    :func:`geometry_from_poses`; ``u = -o`` (knee centre -> sensor), in metres.

    Real sensors: the four signals are first low-passed alike (zero phase, ``lowpass_hz``,
    :data:`ACC_GEOMETRY_LOWPASS_HZ`; None: not filtered; the gyroscopes' low-pass is the
    record's ``gyro_lowpassed`` when it is that one). Strap vibration and the soft-tissue
    ringing after heel strikes (10-25 Hz) are not rigid-body motion of the segment, and
    differentiating the gyroscope amplifies them and the sensor noise by ``2 pi f``; the
    segment motion of walking and sit-to-stand lies below ~5 Hz. On the synthetic cohort's
    measured IMUs this cut the error of the straight-leg angle from SD 7.5 / max 29 deg to
    SD 5.7 / max 21 deg (docs/sign-rule.md).

    A recording longer than :data:`ACC_GEOMETRY_MAX_SAMPLES` is filtered and differentiated
    whole, then fitted on the evenly spread samples of :func:`fit_rows` (``n_used`` counts
    them); a shorter one on every sample, as before.

    Parameters
    ----------
    segments : an :class:`analysis.core.kinematics.segments.PairedSegments` (the record that
        holds a :class:`SegmentGeometry`, hence not imported here) with both specific
        forces and the sample rate: ``d_g_a``, ``d_g_b`` (N, 3, 3) sensor -> G orientations; the
        gyroscopes (N, 3) rad/s body frame; ``acc_*`` (N, 3) specific force m/s^2 body frame;
        ``rate_hz`` the sample rate (for dw/dt, central differences with ``numpy.gradient``,
        and the low-pass). ValueError without them.
    """
    s, rate_hz = segments, segments.rate_hz
    if rate_hz is None or s.acc_thigh_m_s2 is None or s.acc_shank_m_s2 is None:
        raise ValueError("geometry_from_accelerometers needs both specific forces and rate_hz")
    d_g_a, d_g_b, acc_a_m_s2, acc_b_m_s2 = s.d_g_a, s.d_g_b, s.acc_thigh_m_s2, s.acc_shank_m_s2
    gyro_a_rad_s, gyro_b_rad_s = s.gyro_thigh_rad_s, s.gyro_shank_rad_s
    dt = 1.0 / float(rate_hz)
    if lowpass_hz is not None:
        lp = s.gyro_lowpassed
        if lp is None or not lp.is_lowpass(lowpass_hz, rate_hz):
            lp = lowpassed_pair(gyro_a_rad_s, gyro_b_rad_s, lowpass_hz, rate_hz)
        gyro_a_rad_s, gyro_b_rad_s = lp.thigh, lp.shank
        acc = lowpassed_pair(acc_a_m_s2, acc_b_m_s2, lowpass_hz, rate_hz)
        acc_a_m_s2, acc_b_m_s2 = acc.thigh, acc.shank
    rows = fit_rows(np.shape(gyro_a_rad_s)[0], ACC_GEOMETRY_MAX_SAMPLES)
    pick = slice(None) if rows is None else rows
    mats = []
    for g in (gyro_a_rad_s, gyro_b_rad_s):
        g = np.asarray(g, dtype=float)
        wd = np.gradient(g, dt, axis=0)[pick]
        sw = skew(g[pick])
        mats.append(skew(wd) + sw @ sw)
    d_g_a = np.asarray(d_g_a, dtype=float)[pick]
    d_g_b = np.asarray(d_g_b, dtype=float)[pick]
    acc_a_m_s2 = np.asarray(acc_a_m_s2, dtype=float)[pick]
    acc_b_m_s2 = np.asarray(acc_b_m_s2, dtype=float)[pick]
    m1 = np.matmul(d_g_a, mats[0])
    m2 = np.matmul(d_g_b, mats[1])
    rhs = mv(d_g_b, acc_b_m_s2) - mv(d_g_a, acc_a_m_s2)
    o_a, o_b, res, n = _solve_joint_point(m1, m2, rhs, rcond)
    return SegmentGeometry(-o_a, -o_b, "accelerometer-joint-position", res, n)


def straight_leg_angle(geometry: SegmentGeometry, d_a_s1: np.ndarray, d_b_s2: np.ndarray) -> float:
    """Eq.-3 angle (deg, in (-180, 180]) at which thigh and shank are collinear (straight leg).

    ``u_T = D_A_S1^T u_a`` and ``u_S = D_B_S2^T u_b`` (segment-frame coordinates), projected on
    the xy plane (perpendicular to the axis z). With ``D_S1_S2 ~ Rz(theta)``, ``Rz(theta) u_S``
    is anti-parallel to ``u_T`` at ``theta0 = atan2(u_T) + 180 - atan2(u_S)``.
    Returns NaN when a projected vector is (nearly) zero.
    """
    ut = d_a_s1.T @ np.asarray(geometry.u_a, float)
    us = d_b_s2.T @ np.asarray(geometry.u_b, float)
    nt, ns = np.hypot(ut[0], ut[1]), np.hypot(us[0], us[1])
    if not (nt > 1e-9 * max(1.0, np.linalg.norm(ut)) and ns > 1e-9 * max(1.0, np.linalg.norm(us))):
        return float("nan")
    th0 = np.arctan2(ut[1], ut[0]) + np.pi - np.arctan2(us[1], us[0])
    return float(np.rad2deg(np.angle(np.exp(1j * th0))))
