"""Orientation of the two IMUs from their raw signals: the options of the measured-IMU path.

The paper's method needs both sensors' orientations in one common global frame (section 2,
eq. 1 and eq. 3); its conclusion (section 5) is that accuracy is gained "through improving IMU
orientation estimation". This module provides the orientation sources that
:func:`analysis.core.estimate.flexion_from_imus` accepts as ``orientation=``:

* ``"onboard"``: the file's own orientation (``/Processed/<id>/Orientation``, the
  manufacturer's filter; section 3.3), checked against the sensor's gyroscope and
  accelerometer first (:func:`analysis.core.sensors.onboard.check_onboard`: a segment frame stored
  beside sensor-frame raw signals is realigned, a global frame that is not Z up is rotated,
  an orientation that does not follow its gyroscope is a warning); unchanged when it passes.
* ``"vqf-offline"``: VQF's offline (forward-backward, acausal) 9D estimate from the raw
  gyroscope, accelerometer and magnetometer of each sensor (Laidig & Seel 2023, "VQF: Highly
  accurate IMU orientation estimation with bias estimation and magnetic disturbance
  rejection", Information Fusion 91:187-204; ``vqf.offlineVQF``). Both sensors' headings come
  from the magnetometer, so the common frame is the (local) magnetic field.
* ``"vqf6d-heading"``: magnetometer-free 6D VQF for each sensor (each in its own Earth frame,
  vertical shared, heading arbitrary), then the relative heading of the two frames recovered
  from the hinge constraint (Laidig, Schauer & Seel 2017, "Exploiting kinematic constraints
  to compensate magnetometer disturbances when calculating joint angles", EMBC 2017): the
  knee axis, expressed in the global frame from the thigh (``D_E1_A j_A``) and from the shank
  (``D_E2_B j_B``), must be the same vector, so the rotation about the vertical between E2 and
  E1 is the one that aligns the two (:func:`heading_offset_from_hinge`). The axes ``j_A``,
  ``j_B`` come from the orientation-free estimator of Olsson et al. (2020,
  :func:`analysis.core.axis.olsson.olsson_axis`), whose accelerometer residual also fixes their
  sign pairing (a wrong pairing would put the heading 180 deg off), and are refined once with
  the PCA axis of the corrected orientations (:func:`refine_heading_with_pca`).

Conventions (docs/architecture.md): quaternions scalar first, sensor -> global; VQF's frames
are ENU-like (Z up), which is what every other module assumes of the IMU Earth frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import vqf
from scipy.spatial.transform import Rotation

from analysis.core.axis.olsson import olsson_axis
from analysis.core.axis.pca import estimate_axis
from analysis.core.kinematics.geometry import geometry_from_accelerometers
from analysis.core.kinematics.linalg import gemv, mtv, mv
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.sensors.onboard import OnboardCheck, check_onboard
from analysis.errors import AxisError, InputError

__all__ = [
    "ORIENTATIONS",
    "HEADING_WINDOW_S",
    "OrientationEstimate",
    "HeadingEstimate",
    "gyro_interval_mean",
    "vqf_offline_9d",
    "vqf_offline_6d",
    "rotate_heading",
    "heading_offset_from_hinge",
    "refine_heading_with_pca",
    "estimate_orientations",
]

#: the orientation sources of the measured-IMU path (module docstring)
ORIENTATIONS = ("onboard", "vqf-offline", "vqf6d-heading")

#: window of the relative-heading estimate (s): 6D VQF heading drifts by well under a degree a
#: minute with bias estimation, so a long window averages the hinge constraint's noise
HEADING_WINDOW_S = 20.0

#: windows whose mean horizontal-alignment information (|sum c + i s| / n, in [0, 1]) is below
#: this use the whole-record estimate instead (axis close to vertical: no heading information)
MIN_HEADING_INFORMATION = 0.2

#: the two candidate headings (180 deg apart) decide by their joint-position residuals when
#: these differ by at least this much (m/s^2; a wrong heading leaves about twice the knee's
#: horizontal acceleration, ~1-3 m/s^2 RMS in gait, in the residual)
MIN_PAIRING_MARGIN_M_S2 = 0.2

#: otherwise Olsson's accelerometer residual decides; its wrong pairing must cost at least this
#: many times the right one, else the result is flagged
MIN_PAIRING_RATIO = 1.5


@dataclass(frozen=True)
class HeadingEstimate:
    """Relative heading between two 6D Earth frames from the hinge constraint.

    delta_rad : (N,) rotation about the vertical that maps the shank's frame onto the thigh's
        (``D_E1_B = Rz(delta) D_E2_B``), rad.
    constant_rad : the whole-record estimate, rad.
    information : (N,) windowed information in [0, 1] (1 = axis horizontal and well aligned).
    residual_deg : median over samples of the angle between the two global axes after the
        correction (deg; 0 for an exact hinge with exact axes).
    n_fallback : samples whose window had too little information (whole-record value used).
    """

    delta_rad: np.ndarray
    constant_rad: float
    information: np.ndarray
    residual_deg: float
    n_fallback: int


@dataclass(frozen=True)
class OrientationEstimate:
    """Orientations of both sensors in one common frame, from :func:`estimate_orientations`.

    q_thigh_wxyz, q_shank_wxyz : (N, 4) scalar first, sensor -> common global frame.
    method : one of :data:`ORIENTATIONS`.
    info : diagnostics (JSON-serialisable numbers and strings), e.g. the heading figures.
    warnings : one-line caveats.
    onboard : the :class:`~analysis.core.sensors.onboard.OnboardCheck` (``"onboard"`` only):
        its constant rotations correct more samples of the same recording.
    """

    q_thigh_wxyz: np.ndarray
    q_shank_wxyz: np.ndarray
    method: str
    info: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    onboard: OnboardCheck | None = None


def _contiguous(x, name: str, where: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=float))
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(where, f"{name} must be (N, 3), got {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(where, f"{name} has NaN/inf samples: the filter needs every sample")
    return a


def gyro_interval_mean(gyro_rad_s: np.ndarray) -> np.ndarray:
    """Gyroscope samples as the mean rate over the interval ending at each sample (rad/s).

    VQF (like every strapdown integrator) propagates the orientation from sample k-1 to k with
    gyroscope sample k, i.e. it reads sample k as the mean rate over ``[t_k-1, t_k]``. Samples
    that are the *instantaneous* rate at ``t_k`` (the compendium's convention: a timestamp is
    the physical instant, docs/architecture.md; the cohort's sensors) are then integrated half
    a sample early and the estimate leads its timestamps by ``Ts / 2`` (0.6 deg of relative
    orientation at 100 Hz on a gait-like hinge). The trapezoidal mean
    ``(w_k-1 + w_k) / 2`` is the interval mean to second order; sample 0 is kept.
    """
    g = np.array(gyro_rad_s, dtype=float)
    g[1:] = 0.5 * (g[1:] + g[:-1])
    return g


def vqf_offline_9d(
    gyro_rad_s: np.ndarray,
    acc_m_s2: np.ndarray,
    mag_ut: np.ndarray,
    rate_hz: float,
    *,
    params: dict | None = None,
    instantaneous_gyro: bool = True,
    where: str = "imu",
) -> np.ndarray:
    """VQF offline 9D orientation (Laidig & Seel 2023, offline variant), sensor -> ENU Earth.

    Inputs (N, 3) body frame at a uniform ``rate_hz``: gyroscope rad/s, accelerometer m/s^2,
    magnetometer (µT; any unit). ``params`` are VQF parameters (defaults when None).
    ``instantaneous_gyro``: the gyroscope samples are instantaneous rates, converted with
    :func:`gyro_interval_mean` (False: they already are interval means). Returns (N, 4)
    scalar-first unit quaternions.
    """
    g = _contiguous(gyro_rad_s, "gyroscope", where)
    g = np.ascontiguousarray(gyro_interval_mean(g)) if instantaneous_gyro else g
    a = _contiguous(acc_m_s2, "accelerometer", where)
    m = _contiguous(mag_ut, "magnetometer", where)
    out = vqf.offlineVQF(g, a, m, 1.0 / float(rate_hz), params or None)
    q = np.asarray(out["quat9D"], float)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def vqf_offline_6d(
    gyro_rad_s: np.ndarray,
    acc_m_s2: np.ndarray,
    rate_hz: float,
    *,
    params: dict | None = None,
    instantaneous_gyro: bool = True,
    where: str = "imu",
) -> np.ndarray:
    """VQF offline 6D (magnetometer-free) orientation, sensor -> a Z-up frame of arbitrary
    heading (Laidig & Seel 2023). Inputs as :func:`vqf_offline_9d` without the magnetometer."""
    g = _contiguous(gyro_rad_s, "gyroscope", where)
    g = np.ascontiguousarray(gyro_interval_mean(g)) if instantaneous_gyro else g
    a = _contiguous(acc_m_s2, "accelerometer", where)
    out = vqf.offlineVQF(g, a, None, 1.0 / float(rate_hz), params or None)
    q = np.asarray(out["quat6D"], float)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rotate_heading(q_wxyz: np.ndarray, delta_rad: np.ndarray | float) -> np.ndarray:
    """``Rz(delta) ⊗ q``: the orientation re-expressed in a frame turned by ``delta`` (rad)
    about the vertical Z (scalar-first, sensor -> global; ``delta`` scalar or (N,))."""
    q = np.asarray(q_wxyz, float)
    d = np.broadcast_to(np.asarray(delta_rad, float), q.shape[:1])
    rz = Rotation.from_rotvec(np.column_stack([np.zeros_like(d), np.zeros_like(d), d]))
    return (rz * Rotation.from_quat(q, scalar_first=True)).as_quat(scalar_first=True)


def _window_sums(x: np.ndarray, half: int) -> np.ndarray:
    """Centred moving sums of ``x`` over ``2 half + 1`` samples (shrinking at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    n = x.size
    i = np.arange(n)
    return c[np.minimum(i + half + 1, n)] - c[np.maximum(i - half, 0)]


def heading_offset_from_hinge(
    q_thigh_wxyz: np.ndarray,
    q_shank_wxyz: np.ndarray,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    rate_hz: float,
    *,
    window_s: float | None = HEADING_WINDOW_S,
    min_information: float = MIN_HEADING_INFORMATION,
) -> HeadingEstimate:
    """Relative heading of two 6D frames from the hinge-axis constraint (Laidig et al. 2017).

    With ``v_k = D_E1_A,k j_A`` (thigh axis in the thigh's frame) and ``u_k = D_E2_B,k j_B``
    (shank axis in the shank's frame), the frames differ by ``Rz(delta)``, and ``delta``
    maximises ``sum_k v_k . Rz(delta) u_k = C cos(delta) + S sin(delta) + const`` with
    ``C = sum (u_x v_x + u_y v_y)``, ``S = sum (u_x v_y - u_y v_x)``: closed form
    ``delta = atan2(S, C)`` (each sample weighted by the product of the horizontal lengths, so
    a near-vertical axis carries no weight). ``window_s`` (None = one constant) gives a
    centred moving window, vectorised with cumulative sums, for a slowly drifting heading;
    windows with information ``|C + iS| / n`` below ``min_information`` use the whole-record
    value.

    Parameters: q_* (N, 4) scalar-first 6D orientations; axis_a, axis_b (3,) the paired knee
    axis in each sensor frame (same physical direction); rate_hz the sample rate.
    """
    ja = np.asarray(axis_a, float) / np.linalg.norm(axis_a)
    jb = np.asarray(axis_b, float) / np.linalg.norm(axis_b)
    v = gemv(quat_wxyz_to_matrix(q_thigh_wxyz), ja)
    u = gemv(quat_wxyz_to_matrix(q_shank_wxyz), jb)
    c = u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]
    s = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    ok = np.isfinite(c) & np.isfinite(s)
    c, s = np.where(ok, c, 0.0), np.where(ok, s, 0.0)
    n = c.size
    const = float(np.arctan2(s.sum(), c.sum()))
    if window_s is None:
        delta = np.full(n, const)
        info = np.full(n, np.hypot(s.sum(), c.sum()) / max(int(ok.sum()), 1))
        fallback = 0
    else:
        half = max(int(round(0.5 * window_s * rate_hz)), 1)
        cs, ss = _window_sums(c, half), _window_sums(s, half)
        cnt = _window_sums(ok.astype(float), half)
        info = np.hypot(cs, ss) / np.maximum(cnt, 1.0)
        weak = info < min_information
        delta = np.where(weak, const, np.arctan2(ss, cs))
        fallback = int(weak.sum())
    # residual: angle between v and Rz(delta) u
    cd, sd = np.cos(delta), np.sin(delta)
    ur = np.column_stack([cd * u[:, 0] - sd * u[:, 1], sd * u[:, 0] + cd * u[:, 1], u[:, 2]])
    cosang = np.clip(np.einsum("ki,ki->k", ur, v), -1.0, 1.0)
    res = float(np.degrees(np.median(np.arccos(cosang[ok])))) if ok.any() else float("nan")
    return HeadingEstimate(delta, const, info, res, fallback)


def refine_heading_with_pca(
    q_thigh_wxyz: np.ndarray,
    q_shank_6d_wxyz: np.ndarray,
    gyro_rad_s: tuple[np.ndarray, np.ndarray],
    heading: HeadingEstimate,
    axes: tuple[np.ndarray, np.ndarray],
    rate_hz: float,
    *,
    window_s: float | None = HEADING_WINDOW_S,
) -> tuple[HeadingEstimate, np.ndarray, np.ndarray]:
    """One refinement of the relative heading with the paper's PCA axis (section 2).

    With the shank re-expressed in the thigh's frame by ``heading``, the PCA axis of eq. 1 in
    A and in B (:func:`analysis.core.axis.pca.estimate_axis`, from the thigh and shank
    gyroscopes ``gyro_rad_s``, (N, 3) rad/s each), sign-matched to ``axes = (axis_a, axis_b)``,
    replaces the Olsson axes in :func:`heading_offset_from_hinge`. Returns the new heading
    estimate and the two axes used.
    """
    gyro_thigh_rad_s, gyro_shank_rad_s = gyro_rad_s
    axis_a, axis_b = axes
    q_b = rotate_heading(q_shank_6d_wxyz, heading.delta_rad)
    d_a, d_b = quat_wxyz_to_matrix(q_thigh_wxyz), quat_wxyz_to_matrix(q_b)
    w_g = mv(d_b, gyro_shank_rad_s) - mv(d_a, gyro_thigh_rad_s)
    pa = estimate_axis(mtv(d_a, w_g)).axis
    pb = estimate_axis(mtv(d_b, w_g)).axis
    pa = pa if pa @ axis_a >= 0 else -pa
    pb = pb if pb @ axis_b >= 0 else -pb
    new = heading_offset_from_hinge(
        q_thigh_wxyz, q_shank_6d_wxyz, pa, pb, rate_hz, window_s=window_s
    )
    return new, pa, pb


def _check_method(method: str, where: str) -> None:
    if method not in ORIENTATIONS:
        raise InputError(
            f"{where}:orientation",
            f"unknown orientation source {method!r}; expected one of {', '.join(ORIENTATIONS)}",
        )


def estimate_orientations(
    thigh,
    shank,
    rate_hz: float,
    method: str,
    *,
    heading_window_s: float | None = HEADING_WINDOW_S,
    vqf_params: dict | None = None,
    where: str = "imu",
) -> OrientationEstimate:
    """Both sensors' orientations in a common frame from one of :data:`ORIENTATIONS`.

    ``thigh``, ``shank`` : :class:`analysis.core.sensors.imu.ImuSeries` on the *same* uniform clock
    (paired samples) at ``rate_hz``; the raw signals are used for the VQF options, the
    file's ``quat_wxyz`` for ``"onboard"``. See the module docstring for the methods.
    A clock gap (a dropout: a step of more than 1.5 sample periods) is bridged by the VQF
    filters as one sample and reported in ``warnings``. Raises InputError for an unknown
    method, a missing orientation (``onboard``) or a missing or all-zero magnetometer
    (``vqf-offline``), NaN raw samples (VQF options).
    """
    _check_method(method, where)
    gap = _largest_gap_periods(thigh.time_s)
    if method != "onboard" and gap > 1.5:
        est = _estimate(thigh, shank, rate_hz, method, heading_window_s, vqf_params, where)
        note = (
            f"the raw signals have a gap of {gap:.0f} sample periods: the {method} filter "
            "bridges it as one sample (orientation error after the gap)"
        )
        return OrientationEstimate(
            est.q_thigh_wxyz, est.q_shank_wxyz, est.method, est.info, (*est.warnings, note)
        )
    return _estimate(thigh, shank, rate_hz, method, heading_window_s, vqf_params, where)


def _largest_gap_periods(time_s: np.ndarray) -> float:
    """Largest step between samples, in median sample periods (1 for a uniform clock)."""
    dt = np.diff(np.asarray(time_s, float))
    return float(dt.max() / np.median(dt)) if dt.size else 1.0


def _estimate(thigh, shank, rate_hz, method, heading_window_s, vqf_params, where):
    """:func:`estimate_orientations` without the clock check."""
    if method == "onboard":
        for name, s in (("thigh", thigh), ("shank", shank)):
            if s.quat_wxyz is None:
                raise InputError(where, f"the {name} sensor has no onboard orientation")
        chk = check_onboard(thigh, shank, rate_hz)
        return OrientationEstimate(
            chk.q_thigh_wxyz,
            chk.q_shank_wxyz,
            method,
            {"onboard_check": chk.info()},
            chk.notes + chk.warnings,
            chk,
        )
    if method == "vqf-offline":
        for name, s in (("thigh", thigh), ("shank", shank)):
            if s.mag_ut is None:
                raise InputError(
                    where,
                    f"orientation vqf-offline needs the magnetometer of the {name} sensor "
                    "(none in the input); use vqf6d-heading",
                )
            level = np.nanmedian(np.linalg.norm(np.asarray(s.mag_ut, float), axis=1))
            if not level > 1e-6:
                raise InputError(
                    where,
                    f"orientation vqf-offline needs the magnetometer of the {name} sensor, "
                    f"which reads {level:.3g} (no field); use vqf6d-heading",
                )
        q = [
            vqf_offline_9d(
                s.gyro_rad_s, s.acc_m_s2, s.mag_ut, rate_hz, params=vqf_params, where=where
            )
            for s in (thigh, shank)
        ]
        return OrientationEstimate(q[0], q[1], method)
    return _six_d_heading(thigh, shank, rate_hz, heading_window_s, vqf_params, where)


def _pairing_residuals(q_a, q_b6, delta_rad, thigh, shank, rate_hz) -> tuple[float, float]:
    """Joint-position residuals (m/s^2) of the heading ``delta`` and of ``delta + pi``.

    Flipping one axis of the pair turns the hinge-constraint heading by 180 deg, and for
    sagittal motion both headings satisfy the axis constraint equally well. The knee centre's
    acceleration does not: seen from the thigh and from the shank it must be the same vector in
    the common frame (:func:`analysis.core.kinematics.geometry.geometry_from_accelerometers`, Seel et al.
    2012); the horizontal part flips with the wrong heading.
    """
    d_a = quat_wxyz_to_matrix(q_a)
    out = []
    for extra in (0.0, np.pi):
        d_b = quat_wxyz_to_matrix(rotate_heading(q_b6, delta_rad + extra))
        try:
            geom = geometry_from_accelerometers(
                PairedSegments(
                    d_a,
                    d_b,
                    thigh.gyro_rad_s,
                    shank.gyro_rad_s,
                    rate_hz=rate_hz,
                    acc_thigh_m_s2=thigh.acc_m_s2,
                    acc_shank_m_s2=shank.acc_m_s2,
                )
            )
            out.append(float(geom.residual_rms))
        except AxisError:
            out.append(float("inf"))
    return out[0], out[1]


def _six_d_heading(thigh, shank, rate_hz, window_s, vqf_params, where) -> OrientationEstimate:
    """The ``vqf6d-heading`` option (module docstring): 6D VQF per sensor, Olsson axes, the
    hinge-constraint heading, its 180-deg ambiguity resolved by the joint-position residual,
    one PCA refinement."""
    q_a = vqf_offline_6d(thigh.gyro_rad_s, thigh.acc_m_s2, rate_hz, params=vqf_params, where=where)
    q_b6 = vqf_offline_6d(shank.gyro_rad_s, shank.acc_m_s2, rate_hz, params=vqf_params, where=where)
    ax = olsson_axis(
        thigh.gyro_rad_s, shank.gyro_rad_s, thigh.acc_m_s2, shank.acc_m_s2, where=where
    )
    ja, jb = ax.axis_A, ax.axis_B
    first = heading_offset_from_hinge(q_a, q_b6, ja, jb, rate_hz, window_s=window_s)
    keep_res, flip_res = _pairing_residuals(q_a, q_b6, first.delta_rad, thigh, shank, rate_hz)
    olsson_ratio = ax.flipped_cost / max(ax.cost, 1e-300)
    margin = abs(flip_res - keep_res)
    if margin >= MIN_PAIRING_MARGIN_M_S2:
        rule = "joint-position"
        flip = flip_res < keep_res
    else:  # no horizontal knee acceleration: keep Olsson's accelerometer pairing
        rule = "olsson-accelerometer"
        flip = False
    if flip:
        jb = -jb
        first = heading_offset_from_hinge(q_a, q_b6, ja, jb, rate_hz, window_s=window_s)
    heading, _, _ = refine_heading_with_pca(
        q_a, q_b6, (thigh.gyro_rad_s, shank.gyro_rad_s), first, (ja, jb), rate_hz, window_s=window_s
    )
    warnings = []
    if rule == "olsson-accelerometer" and not olsson_ratio >= MIN_PAIRING_RATIO:
        warnings.append(
            "hinge heading: neither the joint-position residual (difference "
            f"{margin:.3f} m/s^2) nor the accelerometer axis residual (cost ratio "
            f"{olsson_ratio:.2f}) decides the axis sign pairing; the relative heading may be "
            "180 deg off"
        )
    info = {
        "heading_constant_deg": float(np.degrees(heading.constant_rad)),
        "heading_first_pass_deg": float(np.degrees(first.constant_rad)),
        "heading_span_deg": float(np.degrees(np.ptp(np.unwrap(heading.delta_rad)))),
        "heading_residual_deg": heading.residual_deg,
        "heading_fallback_samples": heading.n_fallback,
        "heading_window_s": window_s,
        "heading_pairing_rule": rule,
        "heading_pairing_margin_m_s2": float(margin),
        "olsson_pairing_cost_ratio": float(olsson_ratio),
        "olsson_axis_sd_deg": float(ax.quality),
    }
    q_b = rotate_heading(q_b6, heading.delta_rad)
    return OrientationEstimate(q_a, q_b, "vqf6d-heading", info, tuple(warnings))
