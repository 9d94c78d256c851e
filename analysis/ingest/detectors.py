"""Ingest checks (paper sections 3.2-3.3): trial bounds and the fault detectors.

Every threshold is in :data:`DEFAULT_PARAMS` with its rationale; every detector returns a
one-line reason (``"<category>: <detail>"``, category one of :data:`CATEGORIES`) or ``""``,
and the figure it measured, so that an exclusion is never silent.

* :func:`trial_bounds` - the head marker's vertical velocity crossing +-300 mm/s (section 3.3).
* incomplete data - :func:`timestamp_problem`, :func:`coverage_problem`,
  :func:`saturation_problem`.
* diverging onboard orientation - :func:`tilt_inconsistency` (gravity vs the filter's tilt in
  quasi-static windows), :func:`quat_gyro_inconsistency` (the orientation's own rate vs the
  gyroscope), :func:`triad_reference_check` (each IMU against its marker triad);
  :func:`hinge_axis_drift` is a diagnostic only.
"""

from __future__ import annotations

import numpy as np

from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ
from analysis.core.kinematics.rotations import body_angular_velocity, quat_wxyz_to_matrix

__all__ = [
    "G_M_S2",
    "DEFAULT_PARAMS",
    "CATEGORIES",
    "trial_bounds",
    "quasi_static_mask",
    "tilt_inconsistency",
    "quat_gyro_inconsistency",
    "hinge_axis_drift",
    "mounting_from_rates",
    "earth_from_lab_series",
    "triad_reference_check",
    "timestamp_problem",
    "saturation_problem",
    "coverage_problem",
]

G_M_S2 = 9.80665


#: Every threshold of the ingest, with its rationale.
DEFAULT_PARAMS: dict = {
    # -- markers (paper 3.3) --
    "lowpass_hz": PAPER_LOWPASS_HZ,  # paper 3.3
    "filter_order_single_pass": 3,  # x2 by sosfiltfilt = the paper's "6th order" (zero phase)
    "filter_correct_cutoff": True,  # combined response -3 dB at lowpass_hz
    "filter_min_run": 3,  # runs shorter than this are left unfiltered
    "gap_fill_max_frames": 10,  # 0.1 s at 100 Hz: a spline cannot be trusted over longer gaps
    "gap_fill_method": "cubic",
    # -- trial bounds (paper 3.3) --
    "head_label": "HEAD",
    "bound_up_mm_s": 300.0,  # start: first time head vertical velocity >= +300 mm/s
    "bound_down_mm_s": 300.0,  # end: last time head vertical velocity <= -300 mm/s
    # -- IMU completeness --
    "dropout_max_s": 0.1,  # > 12 missing samples at 128 Hz: the 100 Hz comparison breaks
    # APDM Opal full scale (paper 3.3): a sample at >= 99.9 % of it is clipped, its value unknown
    "gyro_range_rad_s": float(np.deg2rad(2000.0)),
    "acc_range_m_s2": 16.0 * 9.80665,
    "saturation_frac": 0.999,
    "coverage_tol_s": 0.02,  # the IMU must cover the bounded trial to within 2 samples
    # -- synchronisation --
    "xcorr_lag_window_s": (-5.0, 30.0),  # Vicon zero relative to the first Opal sample (s)
    "xcorr_min_overlap_frac": 0.5,  # at least half of the Vicon trial must overlap
    "xcorr_lowpass_hz": 4.0,  # |omega| and |g| are both low-passed (zero phase) before the
    # correlation: marker-noise differentiation and soft tissue live above a few Hz, while
    # the lag information (gait and sit-stand envelopes) is below it
    "xcorr_min_quality": 0.8,  # peak pooled Pearson r; |omega| and |g| of one rigid body
    # agree closely (r > 0.95 on clean data), so < 0.8 means the wrong lag or a broken signal
    "trigger_min_step_v": 0.5,  # a 'Trigger' step smaller than this is "no trigger"
    "trigger_annotation": "Trigger",
    # -- orientation divergence (thresholds well above a healthy filter's errors) --
    "static_acc_tol_m_s2": 0.4,  # quasi-static: ||acc| - g| below this ...
    "static_gyro_max_rad_s": 0.2,  # ... and |gyro| below this (about 11 deg/s)
    "tilt_window_s": 1.0,  # median over a 1 s window of quasi-static samples
    "tilt_max_deg": 15.0,  # healthy filter: <= 7.4 deg (windowed median) on four cohort seeds
    "tilt_min_static_frac": 0.5,  # a window counts when half of it is quasi-static
    "quat_gyro_window_s": 1.0,
    "quat_gyro_max_rad_s": 0.35,  # sustained (1 s median) |omega_q - g| (20 deg/s); clean
    # trials of four cohort seeds <= 0.27 rad/s
    "heading_window_s": 2.0,  # about 2 gait cycles
    "heading_min_rms_rad_s": 0.5,  # window must contain real knee flexion motion
    "heading_max_deg": 25.0,  # (diagnostic hinge_axis_drift only)
    # -- orientation vs the marker-triad reference (triad_reference_check) --
    "ref_drift_max_deg": 15.0,  # p95 of |E(t) E_mean^T| per sensor; on four cohort seeds
    # (20180619, 1, 2, 3) clean trials <= 5.5 deg, a knocked sensor's bias-step drift
    # 25.7-57 deg: 15 is near the geometric mean of the two
    "ref_relative_max_deg": 15.0,  # median thigh-vs-shank Earth-frame disagreement (the
    # room field's heading errors differ between the sensors' heights). Measured on four
    # cohort seeds (20180619, 1, 2, 3; the generator's distributed-steel room): clean trials
    # <= 12.3 deg (p99 of the default seed 6.4), magnetised-sensor faults 19.0-131 deg. The
    # margin on both sides is small (x1.2): a lab with a more disturbed floor needs its own
    "ref_min_samples": 200,  # valid synchronous samples needed for the check
    "analysed_trials": list(range(6, 16)),
    # -- per-subject overrides of the subjects table (None = use subjects.csv) --
    "side": None,
    "sync": None,
    "imu_thigh_label": None,
    "imu_shank_label": None,
    # -- the orientation source of the measured-IMU method (analysis.core.sensors.orientation
    # ORIENTATIONS): which signals a file must have, and whether the onboard orientation's
    # divergence checks apply (they check the filter the method uses) --
    "imu_orientation": "onboard",
    # -- marker triads of the two IMU housings (None = <side>TH1..3 / <side>SH1..3) --
    "thigh_triad": None,
    "shank_triad": None,
}


#: exclusion categories (the first word of every reason)
CATEGORIES = (
    "missing IMU data",
    "incomplete IMU data",
    "diverging orientation",
    "sync failed",
    "trial bounds",
)


def trial_bounds(
    head_z_mm: np.ndarray, rate_hz: float, up_mm_s: float = 300.0, down_mm_s: float = 300.0
) -> tuple[float, float, str]:
    """Trial start/end from the head marker's vertical velocity (paper section 3.3).

    The velocity is the central difference (:func:`numpy.gradient`) of the *filtered* head
    height, mm/s. Start = first time it reaches ``+up_mm_s`` (rising to stand), end = last time
    it reaches ``-down_mm_s`` (sitting down); both times are linearly interpolated to the
    threshold crossing (seconds, C3D clock, first frame = 0).

    Returns
    -------
    (start_s, end_s, reason): reason is ``""`` on success, otherwise a ``"trial bounds: ..."``
    string and the times are NaN.
    """
    z = np.asarray(head_z_mm, float)
    if z.size < 3 or not np.isfinite(z).any():
        return np.nan, np.nan, "trial bounds: head marker missing"
    v = np.gradient(z, 1.0 / rate_hz)
    up = np.flatnonzero(v >= up_mm_s)
    dn = np.flatnonzero(v <= -down_mm_s)
    if up.size == 0:
        return (
            np.nan,
            np.nan,
            f"trial bounds: head vertical velocity never reaches +{up_mm_s:g} mm/s",
        )
    if dn.size == 0:
        return (
            np.nan,
            np.nan,
            f"trial bounds: head vertical velocity never reaches -{down_mm_s:g} mm/s",
        )
    i, j = int(up[0]), int(dn[-1])

    def cross(k: int, thr: float) -> float:
        """Time of the threshold crossing between samples k and k + 1 (linear)."""
        if k < 0 or k + 1 >= v.size or not np.isfinite(v[k] + v[k + 1]) or v[k] == v[k + 1]:
            return float(np.clip(k, 0, v.size - 1)) / rate_hz
        return (k + (thr - v[k]) / (v[k + 1] - v[k])) / rate_hz

    start = cross(i - 1, up_mm_s) if i > 0 else 0.0
    end = cross(j, -down_mm_s) if j + 1 < v.size else j / rate_hz
    if not end > start:
        return np.nan, np.nan, "trial bounds: last downward crossing precedes first upward one"
    return float(start), float(end), ""


def _rolling_nanmedian(x: np.ndarray, win: int, min_count: int) -> np.ndarray:
    """Median of each full window of ``win`` samples (NaN ignored; NaN if < min_count valid)."""
    x = np.asarray(x, float)
    if x.size < win or win < 1:
        return np.full(0, np.nan)
    w = np.lib.stride_tricks.sliding_window_view(x, win)
    cnt = np.isfinite(w).sum(axis=1)
    med = np.full(w.shape[0], np.nan)
    ok = cnt >= max(1, min_count)
    if ok.any():
        med[ok] = np.nanmedian(w[ok], axis=1)
    return med


def quasi_static_mask(
    acc_m_s2: np.ndarray, gyro_rad_s: np.ndarray, acc_tol_m_s2: float, gyro_max_rad_s: float
) -> np.ndarray:
    """Samples where the accelerometer measures (almost) only gravity: ``||a| - g| < tol`` and
    ``|gyro| < gyro_max`` (sensor frame, m/s², rad/s). Used by the tilt check."""
    a = np.linalg.norm(acc_m_s2, axis=1)
    g = np.linalg.norm(gyro_rad_s, axis=1)
    return (np.abs(a - G_M_S2) < acc_tol_m_s2) & (g < gyro_max_rad_s)


def tilt_inconsistency(
    quat_wxyz: np.ndarray, acc_m_s2: np.ndarray, gyro_rad_s: np.ndarray, rate_hz: float, p: dict
) -> tuple[str, float]:
    """(a) Onboard tilt vs accelerometer during quasi-static samples (section 3.2 divergence).

    The orientation (sensor -> Earth, Z up) predicts the "up" direction in the sensor frame,
    ``R^T [0, 0, 1]``; a quasi-static accelerometer measures the specific force, also pointing
    up. Their angle (deg) is median-filtered over ``tilt_window_s`` (windows at least
    ``tilt_min_static_frac`` quasi-static); the detector fires when the largest windowed median
    exceeds ``tilt_max_deg``. Returns (reason or "", largest windowed median in deg).
    """
    r = quat_wxyz_to_matrix(quat_wxyz)
    up_s = r[:, 2, :]  # R^T e_z = third row of R
    a = np.asarray(acc_m_s2, float)
    an = a / np.linalg.norm(a, axis=1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", up_s, an), -1, 1)))
    st = quasi_static_mask(a, gyro_rad_s, p["static_acc_tol_m_s2"], p["static_gyro_max_rad_s"])
    ang = np.where(st, ang, np.nan)
    win = max(1, int(round(p["tilt_window_s"] * rate_hz)))
    med = _rolling_nanmedian(ang, win, int(np.ceil(p["tilt_min_static_frac"] * win)))
    worst = float(np.nanmax(med)) if np.isfinite(med).any() else np.nan
    if np.isfinite(worst) and worst > p["tilt_max_deg"]:
        return (
            f"diverging orientation: onboard tilt disagrees with the accelerometer by "
            f"{worst:.1f} deg (> {p['tilt_max_deg']:g} deg)",
            worst,
        )
    return "", worst


def quat_gyro_inconsistency(
    quat_wxyz: np.ndarray, gyro_rad_s: np.ndarray, rate_hz: float, p: dict
) -> tuple[str, float]:
    """(b) Angular velocity implied by consecutive onboard quaternions vs the gyroscope.

    ``omega_q`` = central-difference body angular velocity of the orientation series
    (:func:`analysis.core.kinematics.rotations.body_angular_velocity`, rad/s, sensor frame); the detector
    fires when the median of ``|omega_q - gyro|`` over ``quat_gyro_window_s`` exceeds
    ``quat_gyro_max_rad_s`` anywhere. Returns (reason or "", largest windowed median).
    """
    w = body_angular_velocity(quat_wxyz_to_matrix(quat_wxyz), rate_hz)
    d = np.linalg.norm(w - np.asarray(gyro_rad_s, float), axis=1)
    win = max(1, int(round(p["quat_gyro_window_s"] * rate_hz)))
    med = _rolling_nanmedian(d, win, win // 2)
    worst = float(np.nanmax(med)) if np.isfinite(med).any() else np.nan
    if np.isfinite(worst) and worst > p["quat_gyro_max_rad_s"]:
        return (
            f"diverging orientation: onboard orientation rate disagrees with the gyroscope by "
            f"{worst:.2f} rad/s (> {p['quat_gyro_max_rad_s']:g})",
            worst,
        )
    return "", worst


def _windowed_axis(w: np.ndarray, win: int) -> tuple[np.ndarray, np.ndarray]:
    """Principal direction (unit, sign-free) and RMS of a (N, 3) vector series per full window.

    Uses the uncentred second-moment matrix ``sum w w^T / n`` of every window (cumulative sums,
    then a batched :func:`numpy.linalg.eigh`). NaN rows are ignored.
    """
    ok = np.isfinite(w).all(axis=1)
    w0 = np.where(ok[:, None], w, 0.0)
    outer = (w0[:, :, None] * w0[:, None, :]).reshape(-1, 9)
    c = np.vstack([np.zeros((1, 9)), np.cumsum(outer, axis=0)])
    cn = np.concatenate([[0.0], np.cumsum(ok.astype(float))])
    n = np.maximum(cn[win:] - cn[:-win], 1.0)
    m = ((c[win:] - c[:-win]) / n[:, None]).reshape(-1, 3, 3)
    vals, vecs = np.linalg.eigh(m)
    return vecs[:, :, -1], np.sqrt(np.clip(vals.sum(axis=1), 0, None))


def hinge_axis_drift(
    quat_thigh: np.ndarray,
    gyro_thigh: np.ndarray,
    quat_shank: np.ndarray,
    gyro_shank: np.ndarray,
    rate_hz: float,
    p: dict,
) -> tuple[str, float]:
    """Diagnostic only: thigh-vs-shank relative orientation vs a fixed hinge axis.

    Not used for exclusion: on the synthetic cohort it reaches 3-37 deg on clean trials
    (soft tissue, non-hinge knee motion in sit-to-stand), overlapping the faults; the
    marker-referenced :func:`triad_reference_check` separates them instead.


    With both onboard orientations in their common Earth frame, the shank's angular velocity
    expressed in the thigh sensor frame minus the thigh's own gyroscope,
    ``w_rel = R_t^T R_s g_s - g_t`` (rad/s, thigh frame), is the knee's relative angular
    velocity (paper eq. 1). For a hinge-like knee it stays along one axis fixed in the thigh
    frame (the basis of the PCA method, section 2). A relative heading (or tilt) error between
    the two filters adds ``R_t^T (E - I) R_s g_s`` and turns that axis. The detector takes the
    principal axis of ``w_rel`` over every ``heading_window_s`` window where the knee moves
    (RMS > ``heading_min_rms_rad_s``) and fires when one deviates from the whole-trial axis by
    more than ``heading_max_deg``. It is insensitive to whole-body turns (only the *relative*
    orientation enters). Samples must be simultaneous (same index = same time).
    Returns (reason or "", largest deviation in deg).
    """
    rt = quat_wxyz_to_matrix(quat_thigh)
    rs = quat_wxyz_to_matrix(quat_shank)
    ws_g = np.einsum("nij,nj->ni", rs, np.asarray(gyro_shank, float))
    wrel = np.einsum("nji,nj->ni", rt, ws_g) - np.asarray(gyro_thigh, float)
    win = max(2, int(round(p["heading_window_s"] * rate_hz)))
    if wrel.shape[0] < win:
        return "", np.nan
    ax, rms = _windowed_axis(wrel, win)
    ax_all, _ = _windowed_axis(wrel, wrel.shape[0])
    ang = np.degrees(np.arccos(np.clip(np.abs(ax @ ax_all[0]), 0.0, 1.0)))
    ok = rms > p["heading_min_rms_rad_s"]
    if not ok.any():
        return "", np.nan
    worst = float(ang[ok].max())
    if worst > p["heading_max_deg"]:
        return (
            f"diverging orientation: thigh/shank relative orientation drifts, knee axis turns "
            f"by {worst:.0f} deg (> {p['heading_max_deg']:g} deg)",
            worst,
        )
    return "", worst


def mounting_from_rates(omega_tri_rad_s: np.ndarray, gyro_rad_s: np.ndarray) -> np.ndarray:
    """Constant rotation ``M`` (triad frame -> sensor frame coordinates) with
    ``gyro ~ M^T omega_tri`` ... returned as the matrix ``A`` with ``gyro ~ A @ omega_tri``.

    Least squares over all finite synchronous pairs (Kabsch / Wahba problem,
    :meth:`scipy.spatial.transform.Rotation.align_vectors`), rad/s in, (3, 3) out. Both
    are body-frame angular velocities of the same rigid housing (section 3.3 simulated IMU).
    """
    from scipy.spatial.transform import Rotation

    ok = np.isfinite(omega_tri_rad_s).all(axis=1) & np.isfinite(gyro_rad_s).all(axis=1)
    r, _ = Rotation.align_vectors(gyro_rad_s[ok], omega_tri_rad_s[ok])
    return r.as_matrix()


def earth_from_lab_series(
    quat_imu_wxyz: np.ndarray, d_lab_tri: np.ndarray, a_sensor_tri: np.ndarray
) -> np.ndarray:
    """Lab -> Earth rotation implied at every sample: ``E = R_imu A R_tri^T`` (N, 3, 3).

    ``R_imu`` is the onboard orientation (sensor -> Earth), ``R_tri`` the triad frame
    (triad -> lab), ``A`` from :func:`mounting_from_rates` (triad -> sensor coordinates, so
    ``R_sensor->lab = R_tri A^T``). For a correct onboard filter ``E`` is constant, the
    same for both sensors of a trial (they share the Earth frame, the triads the lab frame).
    """
    r_imu = quat_wxyz_to_matrix(quat_imu_wxyz)
    return np.einsum("nij,jk,nlk->nil", r_imu, a_sensor_tri, d_lab_tri)


def _angle_deg(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) of ``R_a R_b^T`` per sample."""
    tr = np.einsum("nij,nij->n", r_a, r_b)
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))


def _mean_rotation(r: np.ndarray) -> np.ndarray:
    """Chordal mean of rotation matrices (NaN rows ignored), (3, 3)."""
    from scipy.spatial.transform import Rotation

    ok = np.isfinite(r.reshape(len(r), -1)).all(axis=1)
    return Rotation.from_matrix(r[ok]).mean().as_matrix()


def triad_reference_check(
    seg: dict[str, dict[str, np.ndarray]], p: dict
) -> tuple[str, dict[str, float]]:
    """(c') Onboard orientation vs the marker-triad reference (paper 3.2 divergence, 3.3 triads).

    ``seg`` = {"thigh"|"shank": {"quat_wxyz" (N,4) onboard, "gyro_rad_s" (N,3),
    "d_lab_tri" (N,3,3) triad frame, "omega_tri_rad_s" (N,3) simulated-IMU rate}} all on the
    same (Vicon) time grid after synchronisation. Per sensor the mounting is fitted from the
    angular rates (:func:`mounting_from_rates`), then ``E(t)``
    (:func:`earth_from_lab_series`) must be constant:

    * drift: the 95th percentile of the angle between ``E(t)`` and its mean exceeds
      ``ref_drift_max_deg`` (a filter that drifts, e.g. after a gyro-bias step);
    * relative heading: the median angle between the thigh's and the shank's ``E`` exceeds
      ``ref_relative_max_deg`` (the two filters disagree about the shared Earth frame, e.g.
      a magnetised sensor; a constant disagreement is invisible to the orientation alone).

    Returns (reason or "", figures in deg: ``ref_drift_<seg>_deg``, ``ref_relative_deg``).
    """
    figs: dict[str, float] = {}
    es = {}
    for name, d in seg.items():
        ok = (
            np.isfinite(d["quat_wxyz"]).all(axis=1)
            & np.isfinite(d["gyro_rad_s"]).all(axis=1)
            & np.isfinite(d["omega_tri_rad_s"]).all(axis=1)
            & np.isfinite(d["d_lab_tri"].reshape(len(d["d_lab_tri"]), -1)).all(axis=1)
        )
        if ok.sum() < p["ref_min_samples"]:
            continue
        a = mounting_from_rates(d["omega_tri_rad_s"][ok], d["gyro_rad_s"][ok])
        e = np.full((len(ok), 3, 3), np.nan)
        e[ok] = earth_from_lab_series(d["quat_wxyz"][ok], d["d_lab_tri"][ok], a)
        es[name] = e
        ang = _angle_deg(e[ok], np.broadcast_to(_mean_rotation(e[ok]), e[ok].shape))
        figs[f"ref_drift_{name}_deg"] = float(np.percentile(ang, 95))
    reason = ""
    for name in sorted(es):
        v = figs[f"ref_drift_{name}_deg"]
        if v > p["ref_drift_max_deg"] and not reason:
            reason = (
                f"diverging orientation: {name} onboard orientation drifts {v:.0f} deg against "
                f"its marker triad (> {p['ref_drift_max_deg']:g} deg)"
            )
    if len(es) == 2:
        et, esh = es["thigh"], es["shank"]
        both = np.isfinite(et.reshape(len(et), -1)).all(1) & np.isfinite(
            esh.reshape(len(esh), -1)
        ).all(1)
        if both.sum() >= p["ref_min_samples"]:
            rel = float(np.median(_angle_deg(et[both], esh[both])))
            figs["ref_relative_deg"] = rel
            if rel > p["ref_relative_max_deg"] and not reason:
                reason = (
                    f"diverging orientation: thigh and shank onboard orientations disagree by "
                    f"{rel:.0f} deg about the shared Earth frame (> {p['ref_relative_max_deg']:g} deg)"
                )
    return reason, figs


def timestamp_problem(time_us: np.ndarray, arrays: list[np.ndarray], label: str) -> str:
    """Reason string for non-monotonic timestamps or NaN samples of one Opal sensor, or ""."""
    t = np.asarray(time_us).astype(np.int64)
    if t.size < 2:
        return f"incomplete IMU data: {label} has {t.size} samples"
    if np.any(np.diff(t) <= 0):
        return f"incomplete IMU data: {label} timestamps are not strictly increasing"
    for a in arrays:
        if a is not None and not np.isfinite(a).all():
            return f"incomplete IMU data: {label} has NaN samples"
    return ""


def saturation_problem(gyro_rad_s, acc_m_s2, label: str, p: dict) -> str:
    """Reason string when any gyroscope or accelerometer axis reaches its full scale, or "".

    A clipped sample's true value is unknown and corrupts both the onboard orientation and the
    relative angular velocity of eq. 1, so the trial is excluded with the count (section 3.2's
    "incomplete IMU data").
    """
    for name, x, fs in (
        ("gyroscope", gyro_rad_s, p["gyro_range_rad_s"]),
        ("accelerometer", acc_m_s2, p["acc_range_m_s2"]),
    ):
        if x is None:
            continue
        n = int(np.sum(np.abs(np.asarray(x, float)) >= p["saturation_frac"] * fs))
        if n:
            return f"incomplete IMU data: {label} {name} saturated in {n} samples"
    return ""


def coverage_problem(
    t_vicon_s: np.ndarray, start_s: float, end_s: float, label: str, p: dict
) -> str:
    """Reason string when one sensor (times on the Vicon clock, s) does not cover
    [start_s, end_s] to within ``coverage_tol_s`` or has a gap > ``dropout_max_s`` inside."""
    t = np.asarray(t_vicon_s, float)
    tol = p["coverage_tol_s"]
    if t[0] > start_s + tol or t[-1] < end_s - tol:
        return (
            f"incomplete IMU data: {label} covers {t[0]:.2f}-{t[-1]:.2f} s of the bounded trial "
            f"{start_s:.2f}-{end_s:.2f} s"
        )
    i0 = max(int(np.searchsorted(t, start_s)) - 1, 0)
    i1 = min(int(np.searchsorted(t, end_s)) + 1, t.size)
    dt = np.diff(t[i0:i1])
    if dt.size and dt.max() > p["dropout_max_s"]:
        k = int(np.argmax(dt))
        return (
            f"incomplete IMU data: {label} dropout of {dt[k]:.2f} s at {t[i0 + k]:.2f} s "
            f"(> {p['dropout_max_s']:g} s)"
        )
    return ""
