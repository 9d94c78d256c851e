"""Streaming knee-axis and angle estimation: the paper's future work (section 4.3).

McGrath et al. (2018, section 4.3): "a filter-based estimator for the knee hinge axis and
angle, allowing the axis to be estimated over time". :class:`OnlineAxis` is the recursive form
of the PCA axis of section 2: the uncentred second-moment matrix of the relative angular
velocity (eq. 1) with exponential forgetting,

    S_k = lam S_k-1 + w_k w_k^T,    W_k = lam W_k-1 + 1,    M_k = S_k / W_k,

in frame A and in frame B, whose dominant eigenvector is the axis at sample k. With
``lam = 1`` this is exactly the batch matrix of the samples so far (``W^T W / n``), so after
the last sample the axis equals :func:`analysis.core.axis.pca.estimate_axis` on the whole record
(to rounding); ``lam < 1`` is a window of effective length ``1 / (1 - lam)`` samples (time
constant ``tau = -1 / (rate ln lam)``, :func:`forgetting_factor`), which follows a slowly
moving axis (skin sliding, strap slipping) at the price of a noisier estimate. Recursive least
squares with forgetting is the classical choice for a slowly time-varying parameter (Ljung &
Söderström 1983, "Theory and practice of recursive identification", ch. 2); here the
"parameter" is a principal direction, so the recursion is on the moment matrix and the
eigenvector is recomputed from it at every sample.

Every sample is processed, but vectorised per chunk: the recursion is a first-order IIR
filter on the six distinct entries of each matrix (``scipy.signal.lfilter``, carrying its
state between chunks), the dominant eigenvector of each symmetric 3x3 matrix is closed form
(trigonometric eigenvalue, Smith 1961, "Eigenvalues of a symmetric 3x3 matrix", CACM 4:168;
eigenvector from cross products of the rows of ``M - l1 I``, then one power-iteration step),
and the angle is eqs. 2-3 with the per-sample axes. A chunk of any size gives the same
numbers as the whole record at once (to rounding).

Sign: the eigenvector's sign is arbitrary. With ``sign_reference_B`` (e.g. the axis of a
batch estimate whose flexion sign the truth-free rules decided, or a previous session's
calibration) each sample's frame-B axis is signed to agree with it; otherwise the sign is
kept continuous from sample to sample. The frame-A axis is paired with frame B through the
orientations, as in the batch method (``(D_A_B a_B) . a_A > 0``).

Convergence: a sample is ``converged`` when the effective number of samples reaches
``min_samples`` and the PC1 explained-variance ratio ``min_quality`` and the RMS relative
speed ``min_rms_speed_rad_s`` (the batch method's :class:`~analysis.errors.AxisError`
thresholds); the angle is NaN before that, and :attr:`OnlineResult.converged_at_s` is None
when the record never converges (too short, no motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from analysis.core.axis.pca import HELPER_SWITCH_DEG, MIN_QUALITY, MIN_RMS_SPEED_RAD_S, MIN_SAMPLES
from analysis.core.kinematics.linalg import mtv, mv, rowdot
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix

__all__ = [
    "OnlineAxis",
    "OnlineResult",
    "forgetting_factor",
    "dominant_eigenvector",
    "convergence_time_s",
]

# the six distinct entries of a symmetric 3x3 matrix: (0,0) (1,1) (2,2) (0,1) (0,2) (1,2)
_I = np.array([0, 1, 2, 0, 0, 1])
_J = np.array([0, 1, 2, 1, 2, 2])


def forgetting_factor(time_constant_s: float, rate_hz: float) -> float:
    """``lam = exp(-1 / (tau * rate))``: the forgetting factor of a time constant ``tau`` (s)
    at ``rate_hz`` (window of effective length ``~tau`` seconds); ``inf`` gives 1."""
    if not time_constant_s > 0 or not rate_hz > 0:
        raise ValueError("time constant and rate must be positive")
    return float(np.exp(-1.0 / (time_constant_s * rate_hz)))


def dominant_eigenvector(m6: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Largest eigenvalue and its unit eigenvector of stacked symmetric 3x3 matrices.

    ``m6`` (N, 6): entries ``m00 m11 m22 m01 m02 m12``. Closed form (Smith 1961): with
    ``q = tr/3``, ``p = sqrt(||M - qI||_F^2 / 6)``, ``B = (M - qI)/p``, the largest eigenvalue
    is ``q + 2 p cos(acos(det(B)/2)/3)``; the eigenvector is the longest cross product of two
    rows of ``M - l1 I``, refined by one power-iteration step and normalised. Returns
    ``(eigenvalue (N,), eigenvector (N, 3), trace (N,))``; NaN rows where the matrix is zero
    or not finite. Vectorised, no per-sample Python loop.
    """
    a, b, c, d, e, f = (m6[:, i] for i in range(6))
    tr = a + b + c
    q = tr / 3.0
    aq, bq, cq = a - q, b - q, c - q
    p = np.sqrt((aq * aq + bq * bq + cq * cq + 2.0 * (d * d + e * e + f * f)) / 6.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        det = (aq * (bq * cq - f * f) - d * (d * cq - f * e) + e * (d * f - bq * e)) / p**3
        phi = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
        lam1 = np.where(p > 0, q + 2.0 * p * np.cos(phi), q)
        a1, b1, c1 = a - lam1, b - lam1, c - lam1
        # rows r0 = (a1, d, e), r1 = (d, b1, f), r2 = (e, f, c1); their cross products
        c01 = (d * f - e * b1, e * d - a1 * f, a1 * b1 - d * d)
        c02 = (d * c1 - e * f, e * e - a1 * c1, a1 * f - d * e)
        c12 = (b1 * c1 - f * f, f * e - d * c1, d * f - b1 * e)
        n01 = c01[0] ** 2 + c01[1] ** 2 + c01[2] ** 2
        n02 = c02[0] ** 2 + c02[1] ** 2 + c02[2] ** 2
        n12 = c12[0] ** 2 + c12[1] ** 2 + c12[2] ** 2
        best01 = (n01 >= n02) & (n01 >= n12)
        best02 = ~best01 & (n02 >= n12)
        vx, vy, vz = (
            np.where(best01, x, np.where(best02, y, z))
            for x, y, z in zip(c01, c02, c12, strict=True)
        )
        # one power-iteration step (M v) polishes the closed form to rounding level
        wx = a * vx + d * vy + e * vz
        wy = d * vx + b * vy + f * vz
        wz = e * vx + f * vy + c * vz
        nw = np.sqrt(wx * wx + wy * wy + wz * wz)
        w = np.stack([wx / nw, wy / nw, wz / nw], axis=1)
    bad = ~(np.isfinite(w).all(axis=1) & (tr > 0))
    w[bad] = np.nan
    return lam1, w, tr


def _relative_quat(q_a_wxyz: np.ndarray, q_b_wxyz: np.ndarray) -> np.ndarray:
    """``q_A* ⊗ q_B`` (scalar first): the rotation B -> A of two sensor -> global quaternions,
    i.e. the quaternion of ``D_A_B = D_G_A^T D_G_B``; (N, 4), NaN rows propagate."""
    a = np.atleast_2d(np.asarray(q_a_wxyz, float))
    b = np.atleast_2d(np.asarray(q_b_wxyz, float))
    aw, ax, ay, az = a[:, 0], -a[:, 1], -a[:, 2], -a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def _segment_frames(axis: np.ndarray, helper_switch_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 2 per sample (as :func:`analysis.core.axis.pca.segment_frame`): x and y (N, 3) of the
    segment frame whose z is the unit ``axis`` (N, 3), helper h = [1,0,0] or, near it,
    [0,1,0]: ``x = (h - (h.a) a) / |...|``, ``y = a x x``, written out per component."""
    ax, ay, az = axis[:, 0], axis[:, 1], axis[:, 2]
    use_y = np.abs(ax) > np.cos(np.deg2rad(helper_switch_deg))
    c = np.where(use_y, ay, ax)  # h . a
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = 1.0 / np.sqrt(1.0 - c * c)  # |h - (h.a) a| for a unit a
    xx = (np.where(use_y, 0.0, 1.0) - c * ax) * inv
    xy = (np.where(use_y, 1.0, 0.0) - c * ay) * inv
    xz = -c * az * inv
    x = np.stack([xx, xy, xz], axis=1)
    y = np.stack([ay * xz - az * xy, az * xx - ax * xz, ax * xy - ay * xx], axis=1)
    return x, y


@dataclass(frozen=True)
class OnlineResult:
    """Per-sample output of :meth:`OnlineAxis.update` for one chunk.

    axis_A, axis_B : (n, 3) unit axis in the thigh (A) and shank (B) frames at each sample.
    quality : (n,) PC1 explained-variance ratio (frame B) of the forgetting-weighted moments.
    n_effective : (n,) effective number of samples ``W_k``.
    converged : (n,) the axis is defined (module docstring, "Convergence").
    flexion_deg : (n,) eqs. 2-3 with the sample's axes, deg, continuous across chunks; NaN
        where not converged.
    converged_at_s : time (s, the input's clock) of the first converged sample so far, or None.
    """

    axis_A: np.ndarray
    axis_B: np.ndarray
    quality: np.ndarray
    n_effective: np.ndarray
    converged: np.ndarray
    flexion_deg: np.ndarray
    converged_at_s: float | None


class OnlineAxis:
    """Streaming PCA hinge axis and knee angle with exponential forgetting (module docstring).

    Parameters
    ----------
    forgetting : ``lam`` in (0, 1]; 1 = no forgetting (the batch estimate of the samples so far).
    sign_reference_B : optional (3,) frame-B direction that fixes the axis sign.
    min_samples, min_quality, min_rms_speed_rad_s : convergence thresholds (the batch
        method's AxisError thresholds, :mod:`analysis.core.axis.pca`).
    helper_switch_deg : eq.-2 helper switch (:func:`analysis.core.axis.pca.segment_frame`).

    Feed chunks with :meth:`update` (quaternions sensor -> common global frame, body-frame
    gyroscopes, rad/s, optionally times in s); the state carries over between calls.
    """

    def __init__(
        self,
        forgetting: float = 1.0,
        *,
        sign_reference_B: np.ndarray | None = None,
        min_samples: int = MIN_SAMPLES,
        min_quality: float = MIN_QUALITY,
        min_rms_speed_rad_s: float = MIN_RMS_SPEED_RAD_S,
        helper_switch_deg: float = HELPER_SWITCH_DEG,
    ):
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting factor must be in (0, 1], got {forgetting}")
        self.forgetting = float(forgetting)
        self.sign_reference_B = (
            None if sign_reference_B is None else np.asarray(sign_reference_B, float)
        )
        self.min_samples = int(min_samples)
        self.min_quality = float(min_quality)
        self.min_rms_speed_rad_s = float(min_rms_speed_rad_s)
        self.helper_switch_deg = float(helper_switch_deg)
        self._zi = np.zeros((13, 1))  # 6 + 6 moment entries and the weight sum (lfilter state)
        self._last_b: np.ndarray | None = None
        self._last_theta: float | None = None
        self.converged_at_s: float | None = None
        self.n_seen = 0

    def _moments(
        self, w_a: np.ndarray, w_b: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forgetting-weighted moments (n, 6) in A and B and the weight sums (n,), NaN-free:
        a sample with NaN contributes nothing (its weight is 0)."""
        ok = np.isfinite(w_a).all(axis=1) & np.isfinite(w_b).all(axis=1)
        wa = np.where(ok[:, None], w_a, 0.0)
        wb = np.where(ok[:, None], w_b, 0.0)
        x = np.empty((13, ok.size))
        x[:6] = (wa[:, _I] * wa[:, _J]).T
        x[6:12] = (wb[:, _I] * wb[:, _J]).T
        x[12] = ok
        y, self._zi = lfilter([1.0], [1.0, -self.forgetting], x, axis=1, zi=self._zi)
        return y[:6].T, y[6:12].T, y[12]

    def update(
        self,
        q_thigh_wxyz: np.ndarray,
        q_shank_wxyz: np.ndarray,
        gyro_thigh_rad_s: np.ndarray,
        gyro_shank_rad_s: np.ndarray,
        time_s: np.ndarray | None = None,
    ) -> OnlineResult:
        """Process one chunk of n samples; returns the axes and angle at each of them.

        q_* : (n, 4) scalar-first sensor -> global; gyro_* : (n, 3) body frame, rad/s;
        time_s : (n,) sample times for :attr:`converged_at_s` (sample index if None).
        """
        # everything below needs only the relative orientation D_A_B = D_G_A^T D_G_B (from
        # q_A* q_B: one conversion, four stacked products per sample)
        d_ab = quat_wxyz_to_matrix(_relative_quat(q_thigh_wxyz, q_shank_wxyz)).reshape(-1, 3, 3)
        n = d_ab.shape[0]
        g_a = np.asarray(gyro_thigh_rad_s, float)
        g_b = np.asarray(gyro_shank_rad_s, float)
        # eq. 1: w_rel^B = w_B - D_B_A w_A, w_rel^A = D_A_B w_B - w_A
        s_a, s_b, wsum = self._moments(mv(d_ab, g_b) - g_a, g_b - mtv(d_ab, g_a))
        _, axis_a, _ = dominant_eigenvector(s_a)
        lam_b, axis_b, tr_b = dominant_eigenvector(s_b)
        axis_b = self._signed_b(axis_b)
        # pair the thigh axis with the shank's through the orientations (batch: the median of
        # (D_A_B a_B) . a_A; here per sample), and D_A_B y^S2 for eq. 3's first angle
        pair = np.sign(rowdot(mv(d_ab, axis_b), axis_a))
        axis_a = axis_a * np.where(pair == 0, 1.0, pair)[:, None]
        _, y2 = _segment_frames(axis_b, self.helper_switch_deg)
        u_y2 = mv(d_ab, y2)
        with np.errstate(invalid="ignore", divide="ignore"):
            quality = lam_b / tr_b
            rms = np.sqrt(tr_b / wsum)
        converged = (
            (wsum >= self.min_samples)
            & (quality >= self.min_quality)
            & (rms >= self.min_rms_speed_rad_s)
            & np.isfinite(axis_a).all(axis=1)
            & np.isfinite(axis_b).all(axis=1)
        )
        theta = self._angle(u_y2, axis_a, converged)
        t = np.arange(self.n_seen, self.n_seen + n, dtype=float) if time_s is None else time_s
        if self.converged_at_s is None and converged.any():
            self.converged_at_s = float(np.asarray(t, float)[np.argmax(converged)])
        self.n_seen += n
        return OnlineResult(axis_a, axis_b, quality, wsum, converged, theta, self.converged_at_s)

    def _signed_b(self, axis_b: np.ndarray) -> np.ndarray:
        """Frame-B axis signs: toward ``sign_reference_B``, else continuous across samples."""
        if self.sign_reference_B is not None:
            s = np.sign(axis_b @ self.sign_reference_B)
            return axis_b * np.where(s == 0, 1.0, s)[:, None]
        fin = np.isfinite(axis_b).all(axis=1)
        v = axis_b.copy()
        prev = np.vstack([self._last_b[None] if self._last_b is not None else v[:1], v[:-1]])
        step = np.sign(rowdot(v, prev))
        step = np.where(fin & np.isfinite(step) & (step != 0), step, 1.0)
        v *= np.cumprod(step)[:, None]
        if fin.any():
            self._last_b = v[np.flatnonzero(fin)[-1]]
        return v

    def _angle(self, u_y2: np.ndarray, axis_a: np.ndarray, converged: np.ndarray) -> np.ndarray:
        """Eqs. 2-3 + the z-x-y first angle per sample (deg), unwrapped across chunks:
        ``D_S1_S2[i, 1] = x_i^S1 . (D_A_B y^S2)`` with ``u_y2 = D_A_B y^S2`` (N, 3)."""
        theta = np.full(axis_a.shape[0], np.nan)
        ok = converged & np.isfinite(axis_a).all(axis=1) & np.isfinite(u_y2).all(axis=1)
        if not ok.any():
            return theta
        x1, y1 = _segment_frames(axis_a[ok], self.helper_switch_deg)
        t = np.arctan2(-rowdot(x1, u_y2[ok]), rowdot(y1, u_y2[ok]))
        if self._last_theta is None:
            t = np.unwrap(t)
            t -= 2 * np.pi * np.round(t[0] / (2 * np.pi))
        else:
            t = np.unwrap(np.concatenate([[self._last_theta], t]))[1:]
        self._last_theta = float(t[-1])
        theta[ok] = np.rad2deg(t)
        return theta


def convergence_time_s(
    time_s: np.ndarray, axis_b: np.ndarray, reference_b: np.ndarray, tol_deg: float = 2.0
) -> float | None:
    """First time after which the axis stays within ``tol_deg`` of ``reference_b`` (sign-free),
    seconds from ``time_s[0]``; None when it never settles (the last sample is outside)."""
    ref = np.asarray(reference_b, float) / np.linalg.norm(reference_b)
    cos = np.abs(np.asarray(axis_b, float) @ ref)
    ang = np.degrees(np.arccos(np.clip(np.where(np.isfinite(cos), cos, 0.0), -1.0, 1.0)))
    outside = np.flatnonzero(ang > tol_deg)
    if outside.size == 0:
        return 0.0
    if outside[-1] == ang.size - 1:
        return None
    return float(time_s[outside[-1] + 1] - time_s[0])
