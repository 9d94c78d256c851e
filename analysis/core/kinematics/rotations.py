"""Rotation helpers: NaN-aware quaternion/matrix conversion, body-frame angular velocity from an
orientation series, and marker-triad frames (paper section 3.3, "simulated IMU").

Conventions (docs/architecture.md)
----------------------------------
* Quaternions are scalar first ``[w, x, y, z]`` and describe the rotation **from the sensor
  (local) frame to the global frame**: ``v_global = q ⊗ v_local ⊗ q*``. In matrix form this is
  ``D_G_S`` (the paper's ``D^G_S``): ``v_G = D_G_S @ v_S``; its columns are the sensor axes
  expressed in G.
* Rotation-matrix series are ``(N, 3, 3)`` arrays. A frame that cannot be computed (missing
  marker, NaN quaternion) is a matrix full of NaN, so that NaN propagates through matrix
  products instead of being silently dropped.
* Angular velocity is in the body (sensor) frame, rad/s.

All functions are vectorised over time (no per-sample Python loops).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.linalg import finite_rows

__all__ = [
    "quat_wxyz_to_matrix",
    "matrix_to_quat_wxyz",
    "wrap_deg",
    "circular_median_deg",
    "skew",
    "body_angular_velocity",
    "triad_frame",
    "frame_alignment",
]


def _valid_rows(a: np.ndarray) -> np.ndarray:
    """True for rows (axis 0) whose entries are all finite."""
    return finite_rows(a)


def quat_wxyz_to_matrix(q_wxyz: np.ndarray) -> np.ndarray:
    """Scalar-first unit quaternions (sensor->global) to rotation matrices ``D_G_S``.

    Parameters
    ----------
    q_wxyz : (N, 4) or (4,) array, scalar first. Non-unit quaternions are normalised; rows with
        any NaN/inf (or zero norm) give a NaN matrix.

    Returns
    -------
    (N, 3, 3) (or (3, 3)) array mapping sensor-frame vectors to the global frame.

    A quarter turn about global Z (scalar first) maps the sensor's x axis to global y; a NaN
    row gives a NaN matrix:

    >>> import numpy as np
    >>> q = np.array([[np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)], [np.nan, 0, 0, 0]])
    >>> d = quat_wxyz_to_matrix(q)
    >>> np.round(d[0] @ [1.0, 0.0, 0.0], 12) + 0.0
    array([0., 1., 0.])
    >>> bool(np.isnan(d[1]).all())
    True
    >>> np.allclose(matrix_to_quat_wxyz(d[:1]), q[:1])
    True
    """
    q = np.asarray(q_wxyz, dtype=float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if q.shape[-1] != 4:
        raise ValueError(f"quaternions must have shape (N, 4), got {q.shape}")
    # one cheap finiteness/norm test; the common all-valid case skips the masked copies
    norm2 = np.einsum("ki,ki->k", q, q)
    ok = np.isfinite(norm2) & (norm2 > 1e-24)
    if ok.all():
        out = Rotation.from_quat(q, scalar_first=True).as_matrix()
    else:
        out = np.full((q.shape[0], 3, 3), np.nan)
        if ok.any():
            out[ok] = Rotation.from_quat(q[ok], scalar_first=True).as_matrix()
    return out[0] if single else out


def matrix_to_quat_wxyz(d: np.ndarray) -> np.ndarray:
    """Rotation matrices ``D_G_S`` (sensor->global) to scalar-first quaternions.

    NaN matrices give NaN quaternions. Sign convention: ``w >= 0`` (scipy's canonical form).
    """
    d = np.asarray(d, dtype=float)
    single = d.ndim == 2
    d = d.reshape(-1, 3, 3)
    out = np.full((d.shape[0], 4), np.nan)
    ok = _valid_rows(d)
    if ok.any():
        out[ok] = Rotation.from_matrix(d[ok]).as_quat(canonical=True, scalar_first=True)
    return out[0] if single else out


def _matrix_to_rotvec(d: np.ndarray) -> np.ndarray:
    """Rotation matrices (N,3,3) to rotation vectors (N,3) in rad; NaN matrices give NaN."""
    out = np.full((d.shape[0], 3), np.nan)
    ok = _valid_rows(d)
    if ok.any():
        out[ok] = Rotation.from_matrix(d[ok]).as_rotvec()
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]x`` with ``[v]x @ u == cross(v, u)``; (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [
            np.stack([z, -w, y], axis=-1),
            np.stack([w, z, -x], axis=-1),
            np.stack([-y, x, z], axis=-1),
        ],
        axis=-2,
    )


def body_angular_velocity(d_g_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Discrete body-frame angular velocity of an orientation series (paper section 3.3).

    For consecutive frames the relative rotation expressed in the body frame is
    ``dR_k = D_G_S[k]^T D_G_S[k+1]`` and ``log(dR_k) * rate_hz`` is the mean body-frame angular
    velocity over ``[t_k, t_k+1]`` (its rotation vector is the same in frames k and k+1).
    The value at sample k is the **central difference**, the average of the backward and forward
    increments, ``(log dR_{k-1} + log dR_k) * rate_hz / 2``, which is second-order accurate at
    ``t_k``. Where only one neighbour is valid (series ends, next to a gap) the one-sided
    increment is used; a sample that is itself NaN, or has no valid neighbour, gives NaN.

    Parameters
    ----------
    d_g_s : (N, 3, 3) rotation matrices sensor->global (NaN where unknown).
    rate_hz : sample rate, Hz.

    Returns
    -------
    (N, 3) angular velocity in the sensor (body) frame, rad/s. It assumes less than pi rad of
    rotation between samples (i.e. |omega| < pi * rate_hz).
    """
    d = np.asarray(d_g_s, dtype=float)
    if d.ndim != 3 or d.shape[1:] != (3, 3):
        raise ValueError(f"expected (N, 3, 3) rotation matrices, got {d.shape}")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    n = d.shape[0]
    omega = np.full((n, 3), np.nan)
    if n < 2:
        return omega
    rel = np.matmul(np.swapaxes(d[:-1], 1, 2), d[1:])  # D[k]^T D[k+1]
    inc = _matrix_to_rotvec(rel) * rate_hz  # (N-1, 3), NaN where either end is NaN
    back = np.vstack([np.full((1, 3), np.nan), inc])  # increment ending at k
    fwd = np.vstack([inc, np.full((1, 3), np.nan)])  # increment starting at k
    stacked = np.stack([back, fwd])
    cnt = np.isfinite(stacked[..., 0]).sum(axis=0)
    tot = np.nansum(stacked, axis=0)
    has = cnt > 0
    omega[has] = tot[has] / cnt[has, None]
    return omega


def triad_frame(
    p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, *, min_side: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal frame of a rigid 3-marker triad (paper section 3.3, "simulated IMU").

    Construction (arbitrary but fixed; the method is agnostic to sensor alignment):

    * origin ``o = (p1 + p2 + p3) / 3`` (the triad centroid, taken as the sensor position);
    * ``x = unit(p2 - p1)``;
    * ``z = unit(x × (p3 - p1))`` (normal of the triad plane);
    * ``y = z × x``.

    Parameters
    ----------
    p1, p2, p3 : (N, 3) marker positions in the lab frame (any length unit; NaN for gaps).
    min_side : side lengths / normal norms below this (same unit) count as degenerate.

    Returns
    -------
    d_lab_s : (N, 3, 3) rotation matrices sensor->lab, columns x, y, z; NaN where a marker is
        missing or the markers are (nearly) collinear.
    origin : (N, 3) triad centroid in the lab frame (NaN likewise).
    """
    p1, p2, p3 = (np.atleast_2d(np.asarray(p, dtype=float)) for p in (p1, p2, p3))
    e1 = p2 - p1
    n1 = np.linalg.norm(e1, axis=1, keepdims=True)
    x = e1 / np.where(n1 > min_side, n1, np.nan)
    nz = np.cross(x, p3 - p1)
    n3 = np.linalg.norm(nz, axis=1, keepdims=True)
    z = nz / np.where(n3 > min_side, n3, np.nan)
    y = np.cross(z, x)
    d = np.stack([x, y, z], axis=-1)  # columns
    bad = ~_valid_rows(d)
    d[bad] = np.nan
    origin = (p1 + p2 + p3) / 3.0
    origin[bad] = np.nan
    return d, origin


def slerp_wxyz(t_src: np.ndarray, q_src: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Slerp scalar-first quaternions onto ``t_new`` (clamped to the source range)."""
    from scipy.spatial.transform import Rotation, Slerp

    r = Rotation.from_quat(np.asarray(q_src, float), scalar_first=True)
    tn = np.clip(t_new, t_src[0], t_src[-1])
    return Slerp(t_src, r)(tn).as_quat(scalar_first=True)


def wrap_deg(x) -> np.ndarray:
    """Angles wrapped into (-180, 180] deg (NaN stays NaN): the one wrap of the compendium
    (the eq.-3 angle's output range, section 2; the datum, the sign rules and the
    circumferential angles of section 3.4 use it).

    >>> wrap_deg([180.0, -180.0, 190.0, 540.0, -10.0]).tolist()
    [180.0, 180.0, -170.0, 180.0, -10.0]
    """
    return 180.0 - np.mod(180.0 - np.asarray(x, dtype=float), 360.0)


def circular_median_deg(x) -> float:
    """Median of angles (deg) that lie within a half turn of each other, wrapped into
    (-180, 180] (:func:`wrap_deg`); NaN for no finite value. The reference is the sample
    nearest the plain median, so a cluster straddling +-180 deg is not split (the datum's and
    the sign rules' statistics of angles about the knee axis, section 2).

    A cluster across +-180 deg has its median at +-180, not at 0 as the plain median:

    >>> circular_median_deg([170.0, 178.0, -178.0, -170.0, float("nan")])
    180.0
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    ref = float(x[np.argmin(np.abs(wrap_deg(x - np.median(x))))])
    return float(wrap_deg(ref + np.median(wrap_deg(x - ref))))


def frame_alignment(v_from: np.ndarray, v_to: np.ndarray) -> np.ndarray:
    """Constant rotation ``R`` with ``v_to ~ R v_from`` (least squares, Kabsch 1976).

    For two sensors on one rigid body (an IMU and the marker triad on its housing), their
    body-frame angular velocities differ by the constant mounting rotation: ``R`` maps the
    IMU frame to the triad frame. ``v_from``, ``v_to`` (N, 3) on the same samples (NaN rows
    ignored); SVD of ``H = sum v_from v_to^T = U S V^T``, ``R = V diag(1, 1, det(V U^T)) U^T``.
    Raises ValueError when fewer than 3 finite pairs exist.
    """
    a, b = np.asarray(v_from, float), np.asarray(v_to, float)
    ok = finite_rows(a) & finite_rows(b)
    if ok.sum() < 3:
        raise ValueError(f"frame_alignment: only {int(ok.sum())} finite vector pairs")
    u, _, vt = np.linalg.svd(a[ok].T @ b[ok])
    dfix = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(vt.T @ u.T)))])
    return vt.T @ dfix @ u.T
