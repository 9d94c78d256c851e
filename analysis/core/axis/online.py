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

Every sample is processed, vectorised per chunk: each sample's relative angular velocity
(eq. 1, the relative quaternion ``q_A* q_B`` applied to the gyroscopes without forming a
matrix) enters the moments. The axis is *refreshed* every :data:`REFRESH_SAMPLES` samples (125
ms at 128 Hz; ``refresh_samples=1``: after every sample): the moments after each refresh sample
are the recursion summed in closed form over the block since the previous one (weights
``lam^(k - j)``, one product per block; ``scipy.signal.lfilter`` carries it from block to
block and the state between chunks), and their dominant eigenvectors are closed form
(trigonometric eigenvalue, Smith 1961, "Eigenvalues of a symmetric 3x3 matrix", CACM 4:168;
eigenvector from cross products of the rows of ``M - l1 I``, then one power-iteration step).
Each sample holds the axis of the last refresh at or before it, and its angle is eqs. 2-3
with that axis pair and its own relative orientation. The refreshes are counted from the first
sample fed, so a chunk of any size gives the same numbers as the whole record at once (to
rounding). Refreshing at every sample cost 0.78 M samples/s, every 16th 4.4 M samples/s
(``bench/methods_eval.py``, one hour at 128 Hz in 1-min chunks, on 2 shared cores); the axis moves by a 1/(tau rate) fraction of the moments per sample, so
holding it for 16 samples changes it by far less than the 2 deg the method's comparisons use.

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
from analysis.core.kinematics.linalg import rowdot

__all__ = [
    "OnlineAxis",
    "OnlineResult",
    "REFRESH_SAMPLES",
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
    i.e. the quaternion of ``D_A_B = D_G_A^T D_G_B``; (4, n), components in rows, NaN
    propagates."""
    a = np.ascontiguousarray(np.atleast_2d(np.asarray(q_a_wxyz, float)).T)
    b = np.ascontiguousarray(np.atleast_2d(np.asarray(q_b_wxyz, float)).T)
    aw, ax, ay, az = a[0], -a[1], -a[2], -a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _rotate(r: np.ndarray, v: np.ndarray, inverse: bool = False) -> np.ndarray:
    """(3, n) vectors ``v`` (components in rows) rotated by the unit quaternions ``r`` (4, n)
    (scalar first; ``inverse``: by their conjugates): ``v + w t + r_v x t``, ``t = 2 r_v x v``,
    the matrix-vector product ``D v`` without forming ``D``."""
    w, x, y, z = r[0], r[1], r[2], r[3]
    if inverse:
        x, y, z = -x, -y, -z
    vx, vy, vz = v[0], v[1], v[2]
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return np.stack(
        [vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
         vz + w * tz + (x * ty - y * tx)]
    )  # fmt: skip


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


#: the axis is refreshed (the eigenvectors of the moments) after every this many samples
#: (125 ms at 128 Hz); every sample still enters the moments and gets its angle
REFRESH_SAMPLES = 16


class OnlineAxis:
    """Streaming PCA hinge axis and knee angle with exponential forgetting (module docstring).

    Parameters
    ----------
    forgetting : ``lam`` in (0, 1]; 1 = no forgetting (the batch estimate of the samples so far).
    sign_reference_B : optional (3,) frame-B direction that fixes the axis sign.
    min_samples, min_quality, min_rms_speed_rad_s : convergence thresholds (the batch
        method's AxisError thresholds, :mod:`analysis.core.axis.pca`).
    helper_switch_deg : eq.-2 helper switch (:func:`analysis.core.axis.pca.segment_frame`).
    refresh_samples : the axis is the dominant eigenvector of the moments after the last
        sample whose count (from the first sample fed) is a multiple of this
        (:data:`REFRESH_SAMPLES`; 1: after every sample), held until the next refresh.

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
        refresh_samples: int = REFRESH_SAMPLES,
    ):
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting factor must be in (0, 1], got {forgetting}")
        if int(refresh_samples) < 1:
            raise ValueError(f"refresh_samples must be >= 1, got {refresh_samples}")
        self.forgetting = float(forgetting)
        self.sign_reference_B = (
            None if sign_reference_B is None else np.asarray(sign_reference_B, float)
        )
        self.min_samples = int(min_samples)
        self.min_quality = float(min_quality)
        self.min_rms_speed_rad_s = float(min_rms_speed_rad_s)
        self.helper_switch_deg = float(helper_switch_deg)
        self.refresh = int(refresh_samples)
        self._m = np.zeros(13)  # 6 + 6 moment entries and the weight sum, after the last sample
        # the refreshed axis held between refreshes: axis A, axis B, quality, weight, converged
        self._held = (np.full(3, np.nan), np.full(3, np.nan), np.nan, 0.0, False)
        self._last_b: np.ndarray | None = None
        self._last_r: np.ndarray | None = None  # the last sample's relative quaternion (4, 1)
        self._last_theta: float | None = None
        self.converged_at_s: float | None = None
        self.n_seen = 0

    def _terms(self, w_a: np.ndarray, w_b: np.ndarray) -> np.ndarray:
        """(n, 13) each sample's moment terms (A, B) and weight, from (3, n) relative angular
        velocities; a sample with NaN contributes nothing (its weight is 0)."""
        ok = np.isfinite(w_a).all(axis=0) & np.isfinite(w_b).all(axis=0)
        x = np.empty((ok.size, 13))
        for off, w in ((0, w_a), (6, w_b)):
            w = np.where(ok, w, 0.0)
            for k, (i, j) in enumerate(zip(_I, _J, strict=True)):
                np.multiply(w[i], w[j], out=x[:, off + k])
        x[:, 12] = ok
        return x

    def _refresh_moments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The moments (g, 13) after each refresh sample of the chunk ``x`` (n, 13), and the
        refresh samples' indices (g,); the state moves to the chunk's last sample. The
        recursion ``M_k = lam M_k-1 + x_k`` summed in closed form between refreshes (weights
        ``lam^(k - j)``, one matrix product per block of ``refresh`` samples)."""
        lam, r, n = self.forgetting, self.refresh, x.shape[0]
        first = (r - 1 - self.n_seen % r) % r  # the first refresh sample of this chunk
        idx = np.arange(first, n, r)
        if idx.size == 0:
            self._m = lam**n * self._m + lam ** np.arange(n - 1, -1, -1.0) @ x
            return np.zeros((0, 13)), idx
        head = lam ** (first + 1) * self._m + lam ** np.arange(first, -1, -1.0) @ x[: first + 1]
        nb = idx.size - 1
        out = np.empty((idx.size, 13))
        out[0] = head
        if nb:
            blocks = x[first + 1 : first + 1 + nb * r].reshape(nb, r, 13)
            sums = np.einsum("j,bjk->bk", lam ** np.arange(r - 1, -1, -1.0), blocks)
            out[1:], _ = lfilter([1.0], [1.0, -(lam**r)], sums, axis=0, zi=lam**r * head[None])
        tail = n - 1 - idx[-1]
        self._m = lam**tail * out[-1] + lam ** np.arange(tail - 1, -1, -1.0) @ x[idx[-1] + 1 :]
        return out, idx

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
        # everything below needs only the relative orientation D_A_B = D_G_A^T D_G_B, as the
        # unit quaternion q_A* q_B (rows: components), applied to vectors without a matrix
        r = _relative_quat(q_thigh_wxyz, q_shank_wxyz)
        with np.errstate(invalid="ignore", divide="ignore"):
            r /= np.sqrt(np.einsum("ij,ij->j", r, r))
        n = r.shape[1]
        g_a = np.ascontiguousarray(np.asarray(gyro_thigh_rad_s, float).T)
        g_b = np.ascontiguousarray(np.asarray(gyro_shank_rad_s, float).T)
        # eq. 1: w_rel^B = w_B - D_B_A w_A, w_rel^A = D_A_B w_B - w_A
        w_rel_a = _rotate(r, g_b) - g_a
        w_rel_b = g_b - _rotate(r, g_a, inverse=True)
        m, idx = self._refresh_moments(self._terms(w_rel_a, w_rel_b))
        if n:
            self._last_r = r[:, -1:].copy()
        _, axis_a_g, _ = dominant_eigenvector(m[:, :6])
        lam_b, axis_b_g, tr_b = dominant_eigenvector(m[:, 6:12])
        axis_b_g = self._signed_b(axis_b_g)
        # pair the thigh axis with the shank's through the orientations (batch: the median of
        # (D_A_B a_B) . a_A; here at each refresh)
        pair = np.sign(np.einsum("ij,ji->j", _rotate(r[:, idx], axis_b_g.T), axis_a_g))
        axis_a_g = axis_a_g * np.where(pair == 0, 1.0, pair)[:, None]
        wsum_g = m[:, 12]
        with np.errstate(invalid="ignore", divide="ignore"):
            quality_g = lam_b / tr_b
            rms = np.sqrt(tr_b / wsum_g)
        conv_g = (
            (wsum_g >= self.min_samples)
            & (quality_g >= self.min_quality)
            & (rms >= self.min_rms_speed_rad_s)
            & np.isfinite(axis_a_g).all(axis=1)
            & np.isfinite(axis_b_g).all(axis=1)
        )
        # each sample holds the last refresh at or before it (the previous chunk's before the
        # first one here)
        held = self._held
        axis_a_g = np.vstack([held[0], axis_a_g])
        axis_b_g = np.vstack([held[1], axis_b_g])
        quality_g = np.concatenate([[held[2]], quality_g])
        wsum_g = np.concatenate([[held[3]], wsum_g])
        conv_g = np.concatenate([[held[4]], conv_g])
        # samples per held refresh (np.repeat: the hold as one copy per output array)
        counts = np.diff(np.concatenate([[0], idx, [n]]))
        self._held = (axis_a_g[-1], axis_b_g[-1], quality_g[-1], wsum_g[-1], bool(conv_g[-1]))
        converged = np.repeat(conv_g, counts)
        theta = self._angle(r, axis_a_g, axis_b_g, counts, conv_g)
        t = np.arange(self.n_seen, self.n_seen + n, dtype=float) if time_s is None else time_s
        if self.converged_at_s is None and converged.any():
            self.converged_at_s = float(np.asarray(t, float)[np.argmax(converged)])
        self.n_seen += n
        return OnlineResult(
            np.repeat(axis_a_g, counts, axis=0), np.repeat(axis_b_g, counts, axis=0),
            np.repeat(quality_g, counts), np.repeat(wsum_g, counts), converged, theta,
            self.converged_at_s,
        )  # fmt: skip

    def current_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The axes (A, B) of every sample fed so far, refreshed now (whatever the refresh
        count; NaN before the first sample): with ``forgetting=1``, the batch axes of the record
        (:func:`analysis.core.axis.pca.estimate_axis`). Signed and paired as :meth:`update`'s;
        the state is not changed."""
        if self._last_r is None:
            return np.full(3, np.nan), np.full(3, np.nan)
        _, a, _ = dominant_eigenvector(self._m[None, :6])
        _, b, _ = dominant_eigenvector(self._m[None, 6:12])
        ref = self.sign_reference_B if self.sign_reference_B is not None else self._last_b
        if ref is not None and float(b[0] @ ref) < 0:
            b = -b
        if float(_rotate(self._last_r, b.T)[:, 0] @ a[0]) < 0:
            a = -a
        return a[0], b[0]

    def _signed_b(self, axis_b: np.ndarray) -> np.ndarray:
        """Frame-B axis signs: toward ``sign_reference_B``, else continuous across refreshes."""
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

    def _angle(self, r, axis_a_g, axis_b_g, counts, conv_g) -> np.ndarray:
        """Eqs. 2-3 + the z-x-y first angle per sample (deg), unwrapped across chunks:
        ``D_S1_S2[i, 1] = x_i^S1 . (D_A_B y^S2)``, the segment frames (eq. 2) of the held axes
        computed once per refresh (``r`` the relative quaternions, (4, n); ``counts`` the
        samples of each held refresh)."""
        n = r.shape[1]
        theta = np.full(n, np.nan)
        ok_g = conv_g & np.isfinite(axis_a_g).all(axis=1) & np.isfinite(axis_b_g).all(axis=1)
        ok = np.repeat(ok_g, counts)
        if not ok.any():
            return theta
        z = np.array([0.0, 0.0, 1.0])  # a unit stand-in where no axis is held
        x1, y1 = _segment_frames(np.where(ok_g[:, None], axis_a_g, z), self.helper_switch_deg)
        _, y2 = _segment_frames(np.where(ok_g[:, None], axis_b_g, z), self.helper_switch_deg)
        held = np.repeat(np.hstack([x1, y1, y2]).T, counts, axis=1)  # (9, n)
        if not ok.all():
            held, r = held[:, ok], r[:, ok]
        u_y2 = _rotate(r, held[6:9])
        t = np.arctan2(
            -np.einsum("ij,ij->j", held[0:3], u_y2), np.einsum("ij,ij->j", held[3:6], u_y2)
        )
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
