"""Hinge-axis identification from gyroscopes and accelerometers with a robust loss.

After Olsson, Kok, Seel & Halvorsen (2020), "Robust plug-and-play joint axis estimation using
inertial sensors", Sensors 20:3534 (their section 2, eqs. for the gyroscope and accelerometer
residuals, and section 3, the robust/weighted cost and the uncertainty of the estimate).
Orientation-free: only the two sensors' body-frame signals are used, so the axis does not
depend on any orientation filter (it is what the magnetometer-free pipeline of
:mod:`analysis.core.sensors.orientation` builds on).

Model
-----
Frames: ``A`` thigh sensor, ``B`` shank sensor; ``j_A``, ``j_B`` the unit hinge axis in each.
For a hinge, at every sample k:

* gyroscope residual (Seel et al. 2012/2014; Olsson eq. "e_omega"): the angular velocities
  differ only by a rate about the axis, so their components orthogonal to it have equal
  length, ``e_g,k = ||g_A,k x j_A|| - ||g_B,k x j_B||`` (rad/s);
* accelerometer residual (Olsson eq. "e_a"): the specific force along the axis is the same
  seen from both segments, ``e_a,k = a_A,k . j_A - a_B,k . j_B`` (m/s^2); exact for points on
  the axis, and for sensors off the axis whenever the segments rotate about the axis (the
  tangential and centripetal terms are then orthogonal to it). Unlike ``e_g`` it changes sign
  with one axis: it is what decides the sign *pairing* of ``(j_A, j_B)``.

Cost: ``V = sum_k rho(w_g e_g,k / s_g) + rho(w_a e_a,k / s_a)`` with Olsson's relative weighting
``w_g = sqrt(w0)``, ``w_a = 1 / sqrt(w0)`` (``w0 = 50``, their default) and the Huber loss
``rho`` (threshold :data:`HUBER_K` robust standard deviations; the scales ``s`` are the MAD of
each residual block, re-estimated every iteration: iteratively reweighted least squares,
Holland & Welsch 1977), so samples that violate the hinge model (skin artefact, impacts,
sensor glitches) lose their influence instead of dominating a squared cost.

Optimisation: Levenberg-Marquardt on the two unit vectors, each updated in its own tangent
plane and re-normalised (no spherical-coordinate singularity), analytic Jacobian, from a
deterministic set of starts (seeded ``numpy.random.default_rng``); for the best start the
optimiser is run again with ``j_B`` flipped (Olsson's Algorithm 1, "correct sign pairing") and
the lower cost is kept.

Quality: the uncertainty of the estimate (Olsson section 3.3): the Gauss-Newton covariance
``s^2 (J^T W J)^-1`` of the four tangent-plane parameters gives the 1-sigma angular uncertainty
of each axis, ``axis_sd_deg``; small (< 1 deg) when the data are informative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.linalg import cross3, row_norms
from analysis.errors import AxisError, InputError

__all__ = [
    "OlssonResult",
    "OlssonSettings",
    "olsson_axis",
    "olsson_residuals",
    "specific_force_from_poses",
    "HUBER_K",
    "W0",
    "GRAVITY_M_S2",
]

#: Huber threshold in robust standard deviations (95 % efficiency under Gaussian residuals)
HUBER_K = 1.345
#: Olsson et al.'s relative weight of the gyroscope to the accelerometer residual (w_g / w_a)
W0 = 50.0
#: fewest finite samples accepted
MIN_SAMPLES = 20
#: gravity in a Z-up global frame, m/s^2 (what an accelerometer at rest reads is -g, i.e. up)
GRAVITY_M_S2 = np.array([0.0, 0.0, -9.81])


@dataclass(frozen=True)
class OlssonResult:
    """Result of :func:`olsson_axis`.

    axis_A, axis_B : (3,) unit hinge axis in the thigh (A) and shank (B) sensor frames, paired
        (the same physical direction); canonical sign (largest component of ``axis_A``
        positive), physically arbitrary until a flexion sign rule decides.
    axis_sd_deg : (2,) 1-sigma angular uncertainty of axis_A and axis_B, deg.
    quality : ``max(axis_sd_deg)`` (deg; smaller is better), the figure reported with the axis.
    cost : final robust cost (dimensionless, see module docstring).
    flipped_cost : cost of the best solution with the other sign pairing (ratio to ``cost``
        says how clearly the accelerometer residual decided the pairing).
    rms_gyro_residual_rad_s, rms_acc_residual_m_s2 : RMS residuals at the solution.
    inlier_fraction : share of residuals inside the Huber threshold.
    n_used, n_iter, converged, starts_tried : bookkeeping.
    """

    axis_A: np.ndarray
    axis_B: np.ndarray
    axis_sd_deg: np.ndarray
    quality: float
    cost: float
    flipped_cost: float
    rms_gyro_residual_rad_s: float
    rms_acc_residual_m_s2: float
    inlier_fraction: float
    n_used: int
    n_iter: int
    converged: bool
    starts_tried: int


def specific_force_from_poses(
    d_g_s: np.ndarray, origin_m: np.ndarray, rate_hz: float, up_g=(0.0, 0.0, 1.0)
) -> np.ndarray:
    """Accelerometer-like specific force of a pose series: ``D_G_S^T (p'' + g up_g)``, m/s^2.

    For simulated IMUs (marker triads, paper section 3.3), which have no accelerometer: the
    origin's acceleration ``p''`` by central differences (``numpy.gradient`` twice; NaN
    propagates) minus gravity, ``-g up_g`` with ``up_g`` the lab's vertical (Z up by default;
    :func:`analysis.core.kinematics.vertical.legs_vertical` finds a Y-up lab), in the sensor frame.
    ``d_g_s`` (N, 3, 3) sensor -> global, ``origin_m`` (N, 3) metres. For the accelerometer
    residual any constant global vector in place of ``g`` is as good (it cancels,
    ``D_G_A j_A = D_G_B j_B``); the motion classes need the true vertical (a jump's free fall).
    """
    p = np.asarray(origin_m, float)
    dt = 1.0 / float(rate_hz)
    up = np.asarray(up_g, float) / np.linalg.norm(up_g)
    acc = (
        np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
        + float(np.linalg.norm(GRAVITY_M_S2)) * up
    )
    return np.einsum("kji,kj->ki", np.asarray(d_g_s, float), acc)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _tangent_basis(j: np.ndarray) -> np.ndarray:
    """(3, 2) orthonormal basis of the plane orthogonal to unit vector ``j``."""
    h = np.eye(3)[int(np.argmin(np.abs(j)))]
    b1 = _unit(cross3(j, h))
    return np.column_stack([b1, cross3(j, b1)])


def olsson_residuals(
    gyro_a: np.ndarray,
    gyro_b: np.ndarray,
    acc_a: np.ndarray,
    acc_b: np.ndarray,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Olsson et al. (2020) residuals at given axes: ``(e_g (N,) rad/s, e_a (N,) m/s^2)``.

    ``e_g = ||g_A x j_A|| - ||g_B x j_B||``, ``e_a = a_A . j_A - a_B . j_B`` (module docstring);
    inputs (N, 3) in each sensor's body frame, axes (3,) (normalised here).
    """
    ja, jb = _unit(np.asarray(axis_a, float)), _unit(np.asarray(axis_b, float))
    ga, gb = np.asarray(gyro_a, float), np.asarray(gyro_b, float)
    e_g = row_norms(cross3(ga, ja)) - row_norms(cross3(gb, jb))
    e_a = np.asarray(acc_a, float) @ ja - np.asarray(acc_b, float) @ jb
    return e_g, e_a


def _jacobian(g, a, j, sign, eps=1e-9):
    """Residual blocks' derivatives w.r.t. one axis (N, 3) each: d e_g / dj, d e_a / dj."""
    c = cross3(g, j)
    n = np.maximum(row_norms(c), eps)
    gg = np.einsum("ij,ij->i", g, g)
    d_g = (gg[:, None] * j - (g @ j)[:, None] * g) / n[:, None]
    return sign * d_g, sign * a


def _weighted(data, ja, jb, wg, wa):
    """Stacked weighted residuals (2N,) and Jacobian (2N, 4) in the tangent-plane parameters."""
    ga, gb, aa, ab = data
    e_g, e_a = olsson_residuals(ga, gb, aa, ab, ja, jb)
    dga, daa = _jacobian(ga, aa, ja, 1.0)
    dgb, dab = _jacobian(gb, ab, jb, -1.0)
    ba, bb = _tangent_basis(ja), _tangent_basis(jb)
    jac_g = np.hstack([dga @ ba, dgb @ bb]) * wg
    jac_a = np.hstack([daa @ ba, dab @ bb]) * wa
    return np.concatenate([wg * e_g, wa * e_a]), np.vstack([jac_g, jac_a]), (ba, bb)


def _block_scales(e: np.ndarray, n_g: int, floor: np.ndarray) -> np.ndarray:
    """Robust scale (1.4826 MAD) of the gyroscope and accelerometer residual blocks, floored."""
    return np.array(
        [
            max(1.4826 * float(np.median(np.abs(e[blk]))), f)
            for blk, f in zip((slice(0, n_g), slice(n_g, None)), floor, strict=True)
        ]
    )


def _huber(e: np.ndarray, n_g: int, scales: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """IRLS weights and per-residual loss: Huber with fixed block ``scales``, or the squared
    loss (weights 1, loss e^2 / 2) when ``scales`` is None."""
    if scales is None:
        return np.ones_like(e), 0.5 * e**2
    scale = np.where(np.arange(e.size) < n_g, scales[0], scales[1])
    r = np.abs(e) / scale
    w = np.where(r <= HUBER_K, 1.0, HUBER_K / np.maximum(r, 1e-300))
    rho = np.where(r <= HUBER_K, 0.5 * r**2, HUBER_K * (r - 0.5 * HUBER_K))
    return w / scale**2, rho


def _solve(data, ja, jb, wg, wa, limits, scales=None):
    """Levenberg-Marquardt from (ja, jb) on the Huber cost with fixed block ``scales`` (squared
    cost when None), ``limits = (max_iter, tol)``; returns ja, jb, cost, iterations, converged."""
    max_iter, tol = limits
    n_g = data[0].shape[0]
    e, jac, _ = _weighted(data, ja, jb, wg, wa)
    w, rho = _huber(e, n_g, scales)
    cost = float(rho.sum())
    lam = 1e-3
    for it in range(1, max_iter + 1):
        jw = jac * w[:, None]
        h = jac.T @ jw
        grad = jw.T @ e
        improved = False
        for _ in range(20):
            dx = -np.linalg.solve(h + lam * np.diag(np.diag(h) + 1e-12), grad)
            ba, bb = _tangent_basis(ja), _tangent_basis(jb)
            na, nb = _unit(ja + ba @ dx[:2]), _unit(jb + bb @ dx[2:])
            e_new, jac_new, _ = _weighted(data, na, nb, wg, wa)
            w_new, rho_new = _huber(e_new, n_g, scales)
            cost_new = float(rho_new.sum())
            if cost_new <= cost:
                improved = True
                break
            lam *= 10.0
        if not improved:
            return ja, jb, cost, it, True
        rel = (cost - cost_new) / max(cost, 1e-300)
        ja, jb, e, jac, w, cost = na, nb, e_new, jac_new, w_new, cost_new
        lam = max(lam / 10.0, 1e-12)
        if rel < tol or np.linalg.norm(dx) < 1e-12:
            return ja, jb, cost, it, True
    return ja, jb, cost, max_iter, False


def _clean(gyro_a, gyro_b, acc_a, acc_b, where):
    arrs = [np.asarray(x, float) for x in (gyro_a, gyro_b, acc_a, acc_b)]
    n = arrs[0].shape[0] if arrs[0].ndim == 2 else -1
    if any(x.ndim != 2 or x.shape != (n, 3) for x in arrs):
        raise InputError(
            where, f"gyro/acc arrays must all be (N, 3), got {[x.shape for x in arrs]}"
        )
    ok = np.logical_and.reduce([np.isfinite(x).all(axis=1) for x in arrs])
    return [x[ok] for x in arrs]


@dataclass(frozen=True)
class OlssonSettings:
    """The search of :func:`olsson_axis`: ``w0`` the relative weight of the gyroscope to the
    accelerometer residual (Olsson's ``w0``); ``n_starts`` random start pairs (uniform on the
    sphere, ``default_rng(rng_seed)``); ``max_iter``, ``tol`` the Levenberg-Marquardt limits
    per start; ``max_samples``: more finite samples than this are strided evenly down to about
    this many (None = all)."""

    w0: float = W0
    n_starts: int = 6
    rng_seed: int = 0
    max_iter: int = 100
    tol: float = 1e-10
    max_samples: int | None = 4000


def olsson_axis(
    gyro_thigh_rad_s: np.ndarray,
    gyro_shank_rad_s: np.ndarray,
    acc_thigh_m_s2: np.ndarray,
    acc_shank_m_s2: np.ndarray,
    *,
    initial: tuple[np.ndarray, np.ndarray] | None = None,
    settings: OlssonSettings = OlssonSettings(),
    where: str = "olsson_axis",
) -> OlssonResult:
    """Knee hinge axis in both sensor frames from gyroscopes and accelerometers (Olsson 2020).

    Parameters
    ----------
    gyro_thigh_rad_s, gyro_shank_rad_s : (N, 3) body-frame angular velocity of the thigh (A) and
        shank (B) sensors, rad/s, same time base; rows with NaN are dropped.
    acc_thigh_m_s2, acc_shank_m_s2 : (N, 3) body-frame specific force, m/s^2, same samples.
    settings : :class:`OlssonSettings` (the weight ``w0``, the starts, the solver's limits,
        the sample stride).
    initial : optional start pair ``(j_A, j_B)`` tried first (e.g. a previous estimate).
    where : name of the input for error messages.

    Returns
    -------
    :class:`OlssonResult`. Raises InputError (shapes, fewer than 20 finite samples) or
    :class:`~analysis.errors.AxisError` (no motion: the gyroscope residual carries no
    information).
    """
    w0, n_starts, rng_seed = settings.w0, settings.n_starts, settings.rng_seed
    max_iter, tol, max_samples = settings.max_iter, settings.tol, settings.max_samples
    ga, gb, aa, ab = _clean(
        gyro_thigh_rad_s, gyro_shank_rad_s, acc_thigh_m_s2, acc_shank_m_s2, where
    )
    n = ga.shape[0]
    if n < MIN_SAMPLES:
        raise InputError(where, f"only {n} finite samples (need >= {MIN_SAMPLES})")
    rms = float(np.sqrt(np.mean(np.sum(ga**2 + gb**2, axis=1))))
    if rms < 0.1:
        raise AxisError(f"no motion: RMS angular speed {rms:.4f} rad/s < 0.1 rad/s")
    if max_samples is not None and n > max_samples:
        step = int(np.ceil(n / max_samples))
        data = (ga[::step], gb[::step], aa[::step], ab[::step])
    else:
        data = (ga, gb, aa, ab)
    wg, wa = np.sqrt(w0), 1.0 / np.sqrt(w0)
    rng = np.random.default_rng(rng_seed)
    starts = [] if initial is None else [tuple(_unit(np.asarray(x, float)) for x in initial)]
    starts += [tuple(p) for p in _unit(rng.standard_normal((n_starts, 2, 3)))]
    if not starts:
        raise InputError(where, "no start given (n_starts = 0 and no initial)")
    floor = 1e-6 * np.array([wg * rms, wa * max(float(np.sqrt(np.mean(aa**2))), 1e-3)])
    keep, other_cost, scales = _robust_solution(data, starts, wg, wa, max_iter, tol, floor)
    ja, jb, cost, n_iter, converged = keep
    if ja[np.argmax(np.abs(ja))] < 0:
        ja, jb = -ja, -jb
    sd, inliers = _uncertainty(data, ja, jb, wg, wa, scales)
    e_g, e_a = olsson_residuals(ga, gb, aa, ab, ja, jb)
    return OlssonResult(
        axis_A=ja,
        axis_B=jb,
        axis_sd_deg=sd,
        quality=float(np.max(sd)),
        cost=float(cost),
        flipped_cost=float(other_cost),
        rms_gyro_residual_rad_s=float(np.sqrt(np.mean(e_g**2))),
        rms_acc_residual_m_s2=float(np.sqrt(np.mean(e_a**2))),
        inlier_fraction=inliers,
        n_used=int(n),
        n_iter=int(n_iter),
        converged=bool(converged),
        starts_tried=len(starts) + 1,
    )


def _robust_solution(data, starts, wg, wa, max_iter, tol, floor):
    """The squared cost from every start (cheap, smooth), then the Huber cost with the residual
    scales of the least-squares solution held fixed, for both sign pairings (Olsson 2020,
    Algorithm 1). Returns (best solution, the other pairing's cost, the scales)."""
    best = None
    for sa, sb in starts:
        sol = _solve(data, sa, sb, wg, wa, (max_iter, tol))
        if best is None or sol[2] < best[2]:
            best = sol
    e0, _, _ = _weighted(data, best[0], best[1], wg, wa)
    scales = _block_scales(e0, data[0].shape[0], floor)
    keep = _solve(data, best[0], best[1], wg, wa, (max_iter, tol), scales)
    flip = _solve(data, best[0], -best[1], wg, wa, (max_iter, tol), scales)
    if flip[2] < keep[2]:
        return flip, keep[2], scales
    return keep, flip[2], scales


def _uncertainty(data, ja, jb, wg, wa, scales) -> tuple[np.ndarray, float]:
    """1-sigma angular uncertainty (deg) of each axis from the IRLS Gauss-Newton covariance
    (Olsson 2020, section 3.3), and the share of residuals inside the Huber threshold."""
    n_g = data[0].shape[0]
    e, jac, _ = _weighted(data, ja, jb, wg, wa)
    w, _ = _huber(e, n_g, scales)
    r = np.abs(e) / np.where(np.arange(e.size) < n_g, scales[0], scales[1])
    h = jac.T @ (jac * w[:, None])
    s2 = float(np.sum(w * e**2)) / max(e.size - 4, 1)
    try:
        cov = s2 * np.linalg.inv(h)
    except np.linalg.LinAlgError:
        return np.full(2, np.inf), float(np.mean(r <= HUBER_K))
    var = np.diag(cov)
    sd = np.degrees(np.sqrt(np.clip([var[0] + var[1], var[2] + var[3]], 0.0, None)))
    return sd, float(np.mean(r <= HUBER_K))
