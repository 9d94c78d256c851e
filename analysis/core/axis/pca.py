"""The paper's method, section 2: eq. 1, the PCA hinge axis, eq. 2 and eq. 3.

Frames: ``A`` = thigh IMU, ``B`` = shank IMU, ``G`` = the common global (Earth or lab) frame.
``D_G_A`` maps A-vectors to G (columns = A's axes in G): the matrix of the scalar-first
sensor->global quaternion. ``D_A_B = D_G_A^T D_G_B``. Angular velocities are body-frame
(gyroscope) rad/s; angles are degrees on output. ``S1``/``S2`` = thigh/shank segment frames of
eq. 2 (z along the knee axis).

1. Eq. 1, :func:`relative_angular_velocity`: ``w_rel^B = -D_B_A w_thigh^A + w_shank^B``.
2. :func:`estimate_axis`: the hinge axis is the first principal component of the ``w_rel``
   vectors (dominant eigenvector of the *uncentred* second-moment matrix), with the PC1
   explained-variance ratio as its quality; :class:`analysis.errors.AxisError` when the data
   cannot define an axis.
3. :func:`align_axis_sign`: the two PCs (in A and in B) each have an arbitrary sign; the
   frame-A axis is flipped so that ``median_k (D_A_B[k] a_B) . a_A > 0``.
4. Eq. 2, :func:`segment_frame`: z = axis, initial x = [1, 0, 0], orthonormalised.
5. Eq. 3, :func:`relative_segment_orientation`: ``D_S1_S2 = (D_A_S1)^-1 (D_G_A)^-1 D_G_B D_B_S2``.
6. :func:`flexion_angle_zxy`: the first angle of the intrinsic z-x-y decomposition of
   ``D_S1_S2`` is flexion/extension (ISB JCS), unwrapped.

:func:`analysis.core.flexion.knee_flexion` chains these steps with the flexion sign
(:mod:`analysis.core.sign.decide`) and the joint geometry (:mod:`analysis.core.kinematics.geometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.linalg import gemv, mtm, mtv, mv, rowdot
from analysis.errors import AxisError

__all__ = [
    "MIN_SAMPLES",
    "MIN_RMS_SPEED_RAD_S",
    "MIN_QUALITY",
    "HELPER_SWITCH_DEG",
    "PcaThresholds",
    "relative_angular_velocity",
    "AxisEstimate",
    "estimate_axis",
    "align_axis_sign",
    "align_sign_from_dots",
    "segment_frame",
    "relative_segment_orientation",
    "flexion_angle_zxy",
    "flexion_from_axes",
    "PcaAxes",
    "pca_axes",
]

#: fewest finite relative-angular-velocity samples accepted for the PCA.
MIN_SAMPLES = 20


#: RMS relative angular speed (rad/s) below which there is "no motion" (about 5.7 deg/s; knee
#: flexion in gait is several rad/s, gyroscope noise of body-worn MEMS IMUs is ~0.01-0.05 rad/s).
MIN_RMS_SPEED_RAD_S = 0.1


#: PC1 explained-variance ratio below which the data are "pure noise": isotropic noise gives
#: about 1/3, rotation spread evenly over two axes 1/2; a hinge close to 1 (real gait with
#: marker triads: ~0.88, see tests/test_realdata_cli.py).
MIN_QUALITY = 0.5


#: eq. 2 degenerates when the axis is parallel to [1, 0, 0]; within this angle of it the helper
#: vector [0, 1, 0] is used instead (this changes only the constant angle datum).
HELPER_SWITCH_DEG = 10.0


@dataclass(frozen=True)
class PcaThresholds:
    """When the data cannot define a PCA axis (:func:`estimate_axis`, :class:`AxisError`):
    fewer than ``min_samples`` finite samples, an RMS relative angular speed below
    ``min_rms_speed_rad_s`` (rad/s), or a PC1 explained-variance ratio below ``min_quality``."""

    min_samples: int = MIN_SAMPLES
    min_rms_speed_rad_s: float = MIN_RMS_SPEED_RAD_S
    min_quality: float = MIN_QUALITY


# --------------------------------------------------------------------------------------------
# eq. 1
# --------------------------------------------------------------------------------------------
def relative_angular_velocity(
    d_g_a: np.ndarray,
    d_g_b: np.ndarray,
    gyro_a_rad_s: np.ndarray,
    gyro_b_rad_s: np.ndarray,
    frame: str = "B",
) -> np.ndarray:
    """Relative angular velocity of shank w.r.t. thigh (eq. 1), rad/s.

    ``frame="B"``: ``w_rel^B = -D_B_A w_thigh^A + w_shank^B`` with ``D_B_A = D_G_B^T D_G_A``.
    ``frame="A"``: ``w_rel^A = -w_thigh^A + D_A_B w_shank^B`` (= ``D_A_B w_rel^B``).

    Parameters
    ----------
    d_g_a, d_g_b : (N, 3, 3) orientations thigh IMU -> G and shank IMU -> G (NaN where unknown).
    gyro_a_rad_s, gyro_b_rad_s : (N, 3) body-frame angular velocities of A and B, rad/s.
    frame : "A" or "B".

    Returns
    -------
    (N, 3) relative angular velocity in the requested frame; NaN rows where any input is NaN.

    With the shank turned a quarter turn about the thigh's z, the thigh's rate ``[1, 0, 0]``
    is ``[0, -1, 0]`` in B (``D_B_A = Rz(-90 deg)``):

    >>> import numpy as np
    >>> rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # B -> A, 90 deg
    >>> w = relative_angular_velocity(np.eye(3)[None], rz[None], [[1.0, 0, 0]], [[0, 0, 2.0]])
    >>> w.round(12) + 0.0
    array([[0., 1., 2.]])
    """
    if frame not in ("A", "B"):
        raise ValueError(f"frame must be 'A' or 'B', got {frame!r}")
    w_a = np.asarray(gyro_a_rad_s, dtype=float)
    w_b = np.asarray(gyro_b_rad_s, dtype=float)
    # D_B_A w_A = D_G_B^T (D_G_A w_A): two stacked matrix-vector products instead of forming
    # the (N, 3, 3) product (same value up to rounding)
    if frame == "B":
        return -mtv(d_g_b, mv(d_g_a, w_a)) + w_b
    return -w_a + mtv(d_g_a, mv(d_g_b, w_b))


# --------------------------------------------------------------------------------------------
# PCA axis
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AxisEstimate:
    """First principal component of a set of relative angular velocities.

    axis : (3,) unit vector in the frame of the input vectors; deterministic sign (its
        largest-magnitude component is positive) but physically arbitrary.
    quality : PC1 explained-variance ratio ``s1^2 / sum(s_i^2)`` in [1/3, 1] (1 = perfect hinge).
    n_used : number of finite samples used.
    rms_speed_rad_s : RMS of |w_rel| over those samples, rad/s.
    singular_values : (3,) singular values of the (n_used, 3) data matrix (divided by
        sqrt(n_used), i.e. RMS units, rad/s).
    """

    axis: np.ndarray
    quality: float
    n_used: int
    rms_speed_rad_s: float
    singular_values: np.ndarray


def estimate_axis(
    omega_rel_rad_s: np.ndarray,
    *,
    min_samples: int = MIN_SAMPLES,
    min_rms_speed_rad_s: float = MIN_RMS_SPEED_RAD_S,
    min_quality: float = MIN_QUALITY,
    center: bool = False,
) -> AxisEstimate:
    """Knee hinge axis as the first principal component of ``w_rel`` (section 2, after eq. 1).

    This is the axis estimation alone, callable on precomputed relative angular velocity (e.g.
    for timing against Seel et al. 2014).

    The PC is the right singular vector of the largest singular value of the ``(n, 3)`` matrix
    of finite samples, i.e. the dominant eigenvector of the **uncentred** second-moment matrix
    ``W^T W / n``. It minimises the sum of squared orthogonal distances of the vectors to a
    line *through the origin*, which is the model of section 2 (``w_rel = theta_dot * a`` for a
    hinge: flexion and extension point in opposite directions along the same line). Centring
    (classical PCA, ``center=True``) would fit a line through the mean vector instead; that
    mean is itself along the axis for a hinge, so centring only throws information away (and
    fails for a motion with a net rotation in one direction). The sign is made deterministic
    (largest-magnitude component positive) but is physically arbitrary; see
    :func:`align_axis_sign` and :func:`decide_flexion_sign`.

    Parameters
    ----------
    omega_rel_rad_s : (N, 3) relative angular velocity in one frame (A or B), rad/s; rows with
        NaN are ignored.
    min_samples : fewer finite rows than this -> AxisError ("too few samples").
    min_rms_speed_rad_s : RMS |w_rel| below this -> AxisError ("no motion").
    min_quality : PC1 explained-variance ratio below this -> AxisError ("pure noise").
    center : subtract the mean vector before the SVD (not the paper's model; for comparison).

    Returns
    -------
    :class:`AxisEstimate`.

    A noisy hinge about ``[0.6, 0, 0.8]``, flexing and extending: the axis (its sign
    deterministic) and an explained-variance ratio close to 1; isotropic noise is refused:

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> speed = 3.0 * np.sin(np.linspace(0.0, 20.0, 500))  # rad/s
    >>> w = speed[:, None] * [0.6, 0.0, 0.8] + rng.normal(0.0, 0.02, (500, 3))
    >>> est = estimate_axis(w)
    >>> est.axis.round(2) + 0.0, est.n_used, est.quality > 0.999
    (array([0.6, 0. , 0.8]), 500, True)
    >>> estimate_axis(rng.normal(0.0, 1.0, (500, 3)))
    Traceback (most recent call last):
    ...
    analysis.errors.AxisError: no dominant rotation axis (pure noise?): PC1 explained-variance ratio ... < 0.5

    Raises
    ------
    analysis.errors.AxisError : when the data cannot define an axis.
    """
    w = np.asarray(omega_rel_rad_s, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3:
        raise ValueError(f"expected (N, 3) angular velocities, got {w.shape}")
    # 3x3 second-moment matrix by one BLAS product; its eigen-decomposition is the SVD of the
    # data matrix (eigenvalues = squared singular values / n), at a fraction of the cost. NaN
    # and inf propagate into it, so a finite product means every sample is finite (the
    # common case: no row mask, no copy)
    s2 = w.T @ w
    if not np.isfinite(s2).all():
        w = w[np.isfinite(w.sum(axis=1))]  # rows with any NaN/inf component
        s2 = w.T @ w
    n = w.shape[0]
    if n < min_samples:
        raise AxisError(f"too few finite relative angular velocity samples: {n} < {min_samples}")
    m2 = s2 / n
    rms = float(np.sqrt(np.trace(m2)))
    if rms < min_rms_speed_rad_s:
        raise AxisError(
            f"no motion: RMS relative angular speed {rms:.4f} rad/s < {min_rms_speed_rad_s} rad/s"
        )
    if center:
        mu = w.mean(axis=0)
        m2 = m2 - np.outer(mu, mu)
    lam, vec = np.linalg.eigh(m2)
    lam, vec = lam[::-1], vec[:, ::-1]
    energy = np.clip(lam, 0.0, None)
    s = np.sqrt(energy)
    vt = vec.T
    quality = float(energy[0] / energy.sum()) if energy.sum() > 0 else 0.0
    if quality < min_quality:
        raise AxisError(
            f"no dominant rotation axis (pure noise?): PC1 explained-variance ratio "
            f"{quality:.3f} < {min_quality}"
        )
    axis = vt[0] / np.linalg.norm(vt[0])
    if axis[np.argmax(np.abs(axis))] < 0:
        axis = -axis
    return AxisEstimate(
        axis=axis, quality=quality, n_used=n, rms_speed_rad_s=rms, singular_values=s
    )


def align_axis_sign(
    axis_a: np.ndarray, axis_b: np.ndarray, d_a_b: np.ndarray
) -> tuple[np.ndarray, float]:
    """Make the frame-A axis consistent in sign with the frame-B axis (``a_A ~ D_A_B a_B``).

    Two independently computed principal components (section 2: "this approach is
    equivalent ... ``a_A = D_A_B a_B``") each have an arbitrary sign; if they disagree, eq. 2
    builds S1 and S2 with opposite z and the eq.-3 angle is corrupted. ``a_A`` is flipped when
    ``median_k (D_A_B[k] a_B) . a_A < 0``.

    Parameters
    ----------
    axis_a, axis_b : (3,) unit axes in A and B.
    d_a_b : (N, 3, 3) relative orientation B -> A (NaN rows ignored).

    Returns
    -------
    (axis_a with a consistent sign, median dot product after alignment in [-1, 1]; NaN when no
    finite frame exists).
    """
    dots = (np.asarray(d_a_b, float) @ np.asarray(axis_b, float)) @ np.asarray(axis_a, float)
    return align_sign_from_dots(axis_a, dots)


def align_sign_from_dots(axis_a: np.ndarray, dots: np.ndarray) -> tuple[np.ndarray, float]:
    """Sign alignment of :func:`align_axis_sign` from precomputed per-sample dot products."""
    dots = dots[np.isfinite(dots)]
    if dots.size == 0:
        return np.asarray(axis_a, float), float("nan")
    med = float(np.median(dots))
    if med < 0:
        return -np.asarray(axis_a, float), -med
    return np.asarray(axis_a, float), med


# --------------------------------------------------------------------------------------------
# eq. 2, eq. 3, z-x-y angle
# --------------------------------------------------------------------------------------------
def segment_frame(
    axis: np.ndarray, *, helper_switch_deg: float = HELPER_SWITCH_DEG
) -> tuple[np.ndarray, str]:
    """Segment frame of eq. 2: rotation matrix ``D_A_S1`` (S1 -> A), z along the axis.

    ``z = a``; ``x = unit(h - (h . a) a)`` with helper ``h = [1, 0, 0]`` (the paper's "initial
    x-axis"); ``y = z × x``. For ``h = [1, 0, 0]`` this is exactly eq. 2,
    ``[[sqrt(ay^2+az^2), 0, ax], [-ax ay/n, az/n, ay], [-ax az/n, -ay/n, az]]`` with
    ``n = sqrt(ay^2 + az^2)``. Eq. 2 is undefined for ``a = +-[1, 0, 0]`` and ill-conditioned
    close to it (x turns by ~err/sin(angle) for an axis error err), so within
    ``helper_switch_deg`` of ``+-[1, 0, 0]`` the helper ``[0, 1, 0]`` is used; this only changes
    the constant datum of the angle about z, not its waveform.

    Returns
    -------
    (d_a_s1 (3, 3) with columns x, y, z expressed in the IMU frame, helper name "x" or "y").
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    use_y = abs(a[0]) > np.cos(np.deg2rad(helper_switch_deg))
    h = np.array([0.0, 1.0, 0.0]) if use_y else np.array([1.0, 0.0, 0.0])
    x = h - np.dot(h, a) * a
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    return np.column_stack([x, y, a]), ("y" if use_y else "x")


def relative_segment_orientation(
    d_g_a: np.ndarray, d_g_b: np.ndarray, d_a_s1: np.ndarray, d_b_s2: np.ndarray
) -> np.ndarray:
    """Eq. 3: ``D_S1_S2 = (D_A_S1)^-1 (D_G_A)^-1 D_G_B D_B_S2`` (S2 -> S1), (N, 3, 3).

    Inverses of rotation matrices are transposes; NaN orientations give NaN matrices.
    """
    d_a_b = mtm(np.asarray(d_g_a, float), np.asarray(d_g_b, float))
    return np.asarray(d_a_s1, float).T @ d_a_b @ np.asarray(d_b_s2, float)


def flexion_angle_zxy(d_s1_s2: np.ndarray) -> np.ndarray:
    """First angle of the intrinsic z-x-y decomposition of ``D_S1_S2`` (section 2), radians.

    ``D = Rz(theta) Rx(phi) Ry(psi)``; from ``D[0,1] = -cos(phi) sin(theta)`` and
    ``D[1,1] = cos(phi) cos(theta)``, ``theta = atan2(-D[0,1], D[1,1])`` (valid for
    ``|phi| < 90 deg``, always true at the knee). The series is unwrapped over its finite
    samples (no +-180 deg jumps, also across NaN gaps) and then shifted by a multiple of 360 deg
    so that its median lies in (-180, 180] (the paper's datum, not re-zeroed). NaN in, NaN out.
    """
    d = np.asarray(d_s1_s2, dtype=float)
    return _zxy_first_angle(d[:, 0, 1], d[:, 1, 1])


def _zxy_first_angle(d01: np.ndarray, d11: np.ndarray) -> np.ndarray:
    """:func:`flexion_angle_zxy` from the two matrix elements it needs (radians, unwrapped)."""
    theta = np.arctan2(-d01, d11)
    ok = np.isfinite(theta)
    if ok.any():
        t = theta if ok.all() else theta[ok]
        # no step beyond pi (the common case): nothing to unwrap, and the values of atan2
        # already have their median in (-pi, pi]; only then are unwrap and median needed
        if np.abs(np.diff(t)).max(initial=0.0) > np.pi:
            t = np.unwrap(t)
            t = t - 2 * np.pi * np.round(np.median(t) / (2 * np.pi))
            theta[ok] = t
    return theta


def flexion_from_axes(
    d_g_a: np.ndarray,
    d_g_b: np.ndarray,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    *,
    helper_switch_deg: float = HELPER_SWITCH_DEG,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 2-3 + z-x-y decomposition for given axes: flexion in degrees (sign as the axes).

    Returns (flexion_deg (N,), d_a_s1 (3, 3), d_b_s2 (3, 3)).

    The shank turning about the common z axis by 0, 30 and 60 deg; the angle's sign follows
    the axes' (flipping both flips it):

    >>> import numpy as np
    >>> from scipy.spatial.transform import Rotation
    >>> d_b = Rotation.from_euler("z", [[0.0], [30.0], [60.0]], degrees=True).as_matrix()
    >>> d_a = np.tile(np.eye(3), (3, 1, 1))
    >>> z = np.array([0.0, 0.0, 1.0])
    >>> flexion_from_axes(d_a, d_b, z, z)[0].round(9) + 0.0
    array([ 0., 30., 60.])
    >>> flexion_from_axes(d_a, d_b, -z, -z)[0].round(9) + 0.0
    array([  0., -30., -60.])
    """
    d_a_s1, _ = segment_frame(axis_a, helper_switch_deg=helper_switch_deg)
    d_b_s2, _ = segment_frame(axis_b, helper_switch_deg=helper_switch_deg)
    # only two elements of eq. 3 are needed for the first z-x-y angle:
    # D_S1_S2[i, 1] = (D_G_A x_i^S1) . (D_G_B y^S2), i = x, y  (same value as the full product)
    # (D_G_A x^S1 and D_G_A y^S1 in one pass over D_G_A: one BLAS product with a 3x2 matrix)
    g = gemv(d_g_b, d_b_s2[:, 1])
    ga = (np.ascontiguousarray(d_g_a, dtype=float).reshape(-1, 3) @ d_a_s1[:, :2]).reshape(-1, 3, 2)
    d01 = rowdot(ga[:, :, 0], g)
    d11 = rowdot(ga[:, :, 1], g)
    return np.rad2deg(_zxy_first_angle(d01, d11)), d_a_s1, d_b_s2


# --------------------------------------------------------------------------------------------
# eq. 1 in both frames and the PCA axis in each (the method's step 1)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PcaAxes:
    """Step 1 of :func:`knee_flexion`: the PCA axes, sign-aligned (PCA sign, not yet flexion).

    axis_a, axis_b : (3,) unit axes in A and B; axis_b_g : (N, 3) ``D_G_B a_B`` per sample;
    est_a, est_b : the two :class:`analysis.core.axis.pca.AxisEstimate`; agreement : median
    ``(D_A_B a_B) . a_A`` after alignment; frame : the frame whose axis sign the other follows
    ("A" or "B"), whose explained-variance ratio is :attr:`quality`.
    """

    axis_a: np.ndarray
    axis_b: np.ndarray
    axis_b_g: np.ndarray
    est_a: AxisEstimate
    est_b: AxisEstimate
    agreement: float
    frame: str = "B"

    @property
    def quality(self) -> float:
        """PC1 explained-variance ratio in :attr:`frame`."""
        return self.est_b.quality if self.frame == "B" else self.est_a.quality


def pca_axes(
    d_g_a: np.ndarray,
    d_g_b: np.ndarray,
    w_a: np.ndarray,
    w_b: np.ndarray,
    frame: str,
    *,
    thresholds: PcaThresholds = PcaThresholds(),
) -> PcaAxes:
    """Eq. 1 in A and B, the PCA axis in each, the other frame's axis aligned to ``frame``'s.

    Since ``w_rel^A = D_A_B w_rel^B`` sample by sample the two PCAs are the same estimate in A
    and in B ("equivalent", section 2); their arbitrary signs are made consistent by
    :func:`analysis.core.axis.pca.align_sign_from_dots`. ``d_g_*`` (N, 3, 3) sensor -> G, ``w_*``
    (N, 3) body-frame rad/s. Raises :class:`analysis.errors.AxisError` (no axis, by
    ``thresholds``).
    """
    kw = dict(
        min_samples=thresholds.min_samples,
        min_rms_speed_rad_s=thresholds.min_rms_speed_rad_s,
        min_quality=thresholds.min_quality,
    )
    # eq. 1 once in G, then in A and B (w_rel^X = D_G_X^T (D_G_B w_B - D_G_A w_A))
    w_rel_g = mv(d_g_b, w_b) - mv(d_g_a, w_a)
    est_a = estimate_axis(mtv(d_g_a, w_rel_g), **kw)
    est_b = estimate_axis(mtv(d_g_b, w_rel_g), **kw)
    # (D_A_B a_B) . a_A = (D_G_B a_B) . (D_G_A a_A): two BLAS products and a row dot
    axis_b_g = gemv(d_g_b, est_b.axis)
    dots = rowdot(axis_b_g, gemv(d_g_a, est_a.axis))
    if frame == "B":
        axis_b = est_b.axis
        axis_a, agreement = align_sign_from_dots(est_a.axis, dots)
    else:
        axis_a = est_a.axis
        axis_b, agreement = align_sign_from_dots(est_b.axis, dots)
        if axis_b @ est_b.axis < 0:
            axis_b_g = -axis_b_g
    return PcaAxes(axis_a, axis_b, axis_b_g, est_a, est_b, agreement, frame)
