"""The upward vertical seen in each sensor frame: the lab's, the orientation's or gravity's.

The datum (:mod:`analysis.core.datum.resolve`), the flexion sign (:mod:`analysis.core.sign.decide`) and the
motion classes need to know where "up" is in the thigh frame A and the shank frame B (section
2's sensor frames). Three sources, one record (:class:`Vertical`):

* :func:`legs_vertical` - which lab axis is up (docs/architecture.md: Z up), checked against
  the legs themselves: the one rule for a file whose lab is not Z up (OpenSim's Y-up TRC files);
* :func:`vertical_from_orientations` - that vertical through the sensor orientations (marker
  triads in the lab; an IMU's onboard orientation, whose Earth frame is Z up), every sample;
* :func:`vertical_from_accelerometers` - gravity's direction from the specific force while a
  sensor is still (free of the onboard filter's tilt error).

Each marks the *quiet* samples (both segments still) in a 0.5 s window, and
:func:`upright_mask` the samples whose knee -> sensor vectors point up the thigh and down the
shank (quiet upright stance: the standing leg of the datum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from analysis.core.kinematics.linalg import finite_rows, gemv, row_norms

__all__ = [
    "Vertical",
    "G_M_S2",
    "legs_vertical",
    "vertical_from_orientations",
    "vertical_from_accelerometers",
    "upright_mask",
    "unit_rows",
]

#: standard gravity, m/s^2
G_M_S2 = 9.80665
#: quiet: window length and thresholds (standing sway is ~0.3 deg, ~0.02 rad/s)
QUIET_WINDOW_S = 0.5
QUIET_SMOOTH_S = 0.1
QUIET_MAX_TILT_DEG = 1.0
QUIET_MAX_GYRO_RAD_S = 0.25
QUIET_MAX_ACC_DEV_M_S2 = 0.5
#: quiet upright samples a standing datum needs, s
MIN_QUIET_UPRIGHT_S = 0.5
#: upright: knee -> thigh sensor within this of up, knee -> shank sensor within this of down
UPRIGHT_MAX_DEG = 45.0
#: the legs' mean "up" (knee -> thigh sensor up, knee -> shank sensor down: within ~30 deg of the
#: vertical standing, walking or running, ~45 deg when sitting) overrules the lab's +Z only when
#: it is more than this far from it: then the lab is not Z up (an OpenSim Y-up file)
LEGS_OVERRULE_DEG = 60.0
#: a vertical that the legs put more than this far from every lab axis is flagged as uncertain
LEGS_AXIS_WARN_DEG = 35.0


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (..., 3) scaled to unit length (NaN for a zero or NaN row)."""
    v = np.asarray(v, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / row_norms(v, keepdims=True)


@dataclass(frozen=True)
class Vertical:
    """The upward vertical seen in each sensor frame, per sample (frames A and B of section 2).

    up_a, up_b : (N, 3) unit vectors in the thigh (A) and shank (B) sensor frames, NaN where
        unknown. quiet : (N,) bool, both segments still, so that ``up`` is gravity's direction
        (window test, module docstring). source : where it comes from (one phrase).
    """

    up_a: np.ndarray
    up_b: np.ndarray
    quiet: np.ndarray
    rate_hz: float
    source: str


def _legs_mean_up(d_g_a, d_g_b, u_a, u_b) -> np.ndarray | None:
    """Unit mean over frames of ``unit(D_G_A u_a) - unit(D_G_B u_b)``, or None if undefined."""
    leg = unit_rows(gemv(np.asarray(d_g_a, float), np.asarray(u_a, float)))
    leg = leg - unit_rows(gemv(np.asarray(d_g_b, float), np.asarray(u_b, float)))
    leg = leg[np.isfinite(leg).all(axis=1)]
    if leg.shape[0] == 0:
        return None
    m = leg.mean(axis=0)
    n = float(np.linalg.norm(m))
    return None if not np.isfinite(n) or n < 1e-9 else m / n


def legs_vertical(
    d_g_a: np.ndarray,
    d_g_b: np.ndarray,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    up_g=(0.0, 0.0, 1.0),
) -> tuple[np.ndarray, str]:
    """The lab's upward axis, ``up_g`` (Z up), unless the legs say otherwise: the one rule.

    The legs' mean "up" is the mean over frames of ``unit(D_G_A u_a) - unit(D_G_B u_b)``
    (``d_g_*`` (N, 3, 3) sensor -> lab, ``u_*`` the knee-centre -> sensor vectors of the joint
    geometry, :mod:`analysis.core.kinematics.geometry`). When it is more than :data:`LEGS_OVERRULE_DEG`
    from ``up_g`` the lab is not Z up, and the nearest of the six lab axis directions is taken
    instead (OpenSim TRC files are Y up); a legs' "up" more than :data:`LEGS_AXIS_WARN_DEG`
    from that axis is flagged. With no geometry, ``up_g``. Returns ``(up (3,), description)``.
    """
    up = np.asarray(up_g, float) / np.linalg.norm(up_g)
    name = _axis_name(up)
    if u_a is None or u_b is None:
        return up, f"{name} (no joint geometry to check it)"
    m = _legs_mean_up(d_g_a, d_g_b, u_a, u_b)
    if m is None:
        return up, f"{name} (legs undefined)"
    ang = float(np.degrees(np.arccos(np.clip(m @ up, -1.0, 1.0))))
    if ang <= LEGS_OVERRULE_DEG:
        return up, f"{name} (legs {ang:.0f} deg from it)"
    k = int(np.argmax(np.abs(m)))
    snapped = np.zeros(3)
    snapped[k] = np.sign(m[k])
    off = float(np.degrees(np.arccos(np.clip(abs(m[k]), -1.0, 1.0))))
    note = f"{_axis_name(snapped)} (the legs are {ang:.0f} deg from {name}, {off:.0f} deg from it)"
    if off > LEGS_AXIS_WARN_DEG:
        note += "; the legs are far from every lab axis: vertical uncertain"
    return snapped, note


def _axis_name(up: np.ndarray) -> str:
    k = int(np.argmax(np.abs(up)))
    if abs(abs(up[k]) - 1.0) > 1e-12:
        return "lab vertical"
    return f"lab {'+' if up[k] > 0 else '-'}{'XYZ'[k]}"


def _moving_mean_rows(x: np.ndarray, size: int) -> np.ndarray:
    """``uniform_filter1d(x, size, axis=0, mode="nearest")`` of an (N, k) array, bit for bit,
    run on its contiguous transpose (each column one contiguous line: ~2x faster for N >> k).

    >>> x = np.random.default_rng(0).normal(size=(50, 3))
    >>> np.array_equal(_moving_mean_rows(x, 7), uniform_filter1d(x, 7, axis=0, mode="nearest"))
    True
    """
    return uniform_filter1d(np.ascontiguousarray(x.T), size, axis=1, mode="nearest").T


def _window_tilt_spread_deg(up: np.ndarray, rate_hz: float) -> np.ndarray:
    """RMS angular deviation (deg) of unit vectors from their mean over a centred
    :data:`QUIET_WINDOW_S` window, after a :data:`QUIET_SMOOTH_S` moving average (so that
    sensor noise, e.g. ~1 deg per frame for a 5 cm marker triad, does not count as motion);
    inf where a window has a missing sample."""
    ok = finite_rows(up)
    u = np.where(ok[:, None], up, 0.0)
    sm = max(1, int(round(QUIET_SMOOTH_S * float(rate_hz))))
    u = unit_rows(_moving_mean_rows(u, sm))
    win = _window(rate_hz)
    m = _moving_mean_rows(np.nan_to_num(u), win)
    frac = uniform_filter1d(ok.astype(float), win + sm, mode="nearest")
    r = row_norms(m)
    spread = np.degrees(np.sqrt(np.clip(2.0 * (1.0 - r), 0.0, None)))
    return np.where(frac > 0.999, spread, np.inf)


def _window(rate_hz: float) -> int:
    return max(3, int(round(QUIET_WINDOW_S * float(rate_hz))))


def vertical_from_orientations(
    d_g_a: np.ndarray,
    d_g_b: np.ndarray,
    up_g: np.ndarray,
    rate_hz: float,
    source: str,
    *,
    quiet_test: bool = True,
) -> Vertical:
    """The vertical ``up_g`` (G) in each sensor frame through the orientations, ``D^T up_g``.

    Markers: exact at every frame (the triad orientation in the lab). Quiet where each
    segment's vertical moves by less than :data:`QUIET_MAX_TILT_DEG` RMS over a
    :data:`QUIET_WINDOW_S` window. d_g_a, d_g_b : (N, 3, 3) sensor -> G; up_g : (3,).
    ``quiet_test=False`` skips that test and declares no sample quiet (``quiet`` all False),
    for a caller that takes stillness from the accelerometers
    (:func:`vertical_from_accelerometers`) and reads only the directions here.

    >>> d = np.broadcast_to(np.eye(3), (4, 3, 3))
    >>> v = vertical_from_orientations(d, d, (0, 0, 1), 100.0, "lab", quiet_test=False)
    >>> v.up_a[0].tolist(), bool(v.quiet.any())
    ([0.0, 0.0, 1.0], False)
    """
    up = np.asarray(up_g, float) / np.linalg.norm(up_g)
    ua = np.einsum("kji,j->ki", np.asarray(d_g_a, float), up)
    ub = np.einsum("kji,j->ki", np.asarray(d_g_b, float), up)
    if not quiet_test:
        return Vertical(ua, ub, np.zeros(ua.shape[0], bool), float(rate_hz), source)
    quiet = (_window_tilt_spread_deg(ua, rate_hz) < QUIET_MAX_TILT_DEG) & (
        _window_tilt_spread_deg(ub, rate_hz) < QUIET_MAX_TILT_DEG
    )
    return Vertical(ua, ub, quiet, float(rate_hz), source)


def vertical_from_accelerometers(
    acc_a_m_s2: np.ndarray,
    acc_b_m_s2: np.ndarray,
    gyro_a_rad_s: np.ndarray,
    gyro_b_rad_s: np.ndarray,
    rate_hz: float,
) -> Vertical:
    """The vertical from the accelerometers: specific force points up when a sensor is still.

    Quiet where, over a :data:`QUIET_WINDOW_S` window, each accelerometer's direction moves by
    less than :data:`QUIET_MAX_TILT_DEG` RMS, its mean magnitude is within
    :data:`QUIET_MAX_ACC_DEV_M_S2` of g, and each gyroscope's RMS rate is below
    :data:`QUIET_MAX_GYRO_RAD_S`. Body-frame inputs, (N, 3), m/s^2 and rad/s.
    """
    win = _window(rate_hz)
    quiet = np.ones(np.shape(acc_a_m_s2)[0], dtype=bool)
    ups = []
    for acc, gyro in ((acc_a_m_s2, gyro_a_rad_s), (acc_b_m_s2, gyro_b_rad_s)):
        acc = np.asarray(acc, float)
        gyro = np.asarray(gyro, float)
        up = unit_rows(acc)
        mag = uniform_filter1d(np.nan_to_num(row_norms(acc), nan=0.0), win)
        rate2 = uniform_filter1d(np.nan_to_num(np.sum(gyro**2, axis=1), nan=1e6), win)
        quiet &= _window_tilt_spread_deg(up, rate_hz) < QUIET_MAX_TILT_DEG
        quiet &= np.abs(mag - G_M_S2) < QUIET_MAX_ACC_DEV_M_S2
        quiet &= np.sqrt(np.clip(rate2, 0.0, None)) < QUIET_MAX_GYRO_RAD_S  # filter round-off
        ups.append(up)
    return Vertical(ups[0], ups[1], quiet, float(rate_hz), "accelerometer")


def upright_mask(vertical: Vertical, u_a: np.ndarray, u_b: np.ndarray) -> np.ndarray:
    """Samples where knee -> thigh sensor points up and knee -> shank sensor points down,
    each within :data:`UPRIGHT_MAX_DEG` of the vertical (quiet-upright stance of the datum,
    :func:`analysis.core.datum.resolve.standing_evidence`)."""
    c = np.cos(np.deg2rad(UPRIGHT_MAX_DEG))
    ua = np.asarray(u_a, float) / np.linalg.norm(u_a)
    ub = np.asarray(u_b, float) / np.linalg.norm(u_b)
    with np.errstate(invalid="ignore"):
        return (vertical.up_a @ ua >= c) & (-(vertical.up_b @ ub) >= c)
