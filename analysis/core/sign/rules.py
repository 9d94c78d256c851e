"""The truth-free rules of the flexion sign: one function per rule, each a :class:`SignEvidence`.

:mod:`analysis.core.sign.decide` combines them (precedence, the straight-leg veto, confidence); this
module holds the rules themselves, each run by the decision on the windows of the motion it is
valid for (:mod:`analysis.core.motion.classify`). ``theta_deg`` is always the eq.-3 angle in the
*candidate* sign: a vote +1 keeps it, -1 flips it. The physics, the assumptions and the measured
evidence behind the thresholds are in ``docs/sign-rule.md`` (gait and the straight leg) and
``docs/motion.md`` (the other tasks).

Gait (walking and running windows):

* :func:`swing_flexion_evidence` - at the shank's fastest rotations (mid swing) the knee is more
  flexed than over the surrounding stride: foot clearance. Needs no walking direction, no
  sensor placement and no angle datum.
* :func:`progression_sign_evidence` (marker path) - while walking forward, the knee centre's
  horizontal velocity is the subject's forward direction; the flexion-positive axis points left.
* :func:`swing_sign_evidence` - the shank's fastest rotation is the forward swing (Aminian et
  al. 2002; Salarian et al. 2004): forward walking.

Other tasks (their windows):

* :func:`thigh_inclination_sign_evidence` - in sit-to-stand, stand-to-sit and squats the knee
  flexes as the thigh approaches horizontal.
* :func:`seated_knee_sign_evidence` - seated, the knee is ~90 deg more flexed than standing.
* :func:`landing_sign_evidence` - a jump lands on a flexing knee.

Every motion:

* :func:`straight_leg_bound_evidence` - only the excursion beyond the straight leg that a
  bounded sensor-placement bias cannot explain votes (:mod:`analysis.core.sign.decide` reads the same
  bound as a veto: a sign that puts the knee further beyond straight is never kept).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import find_peaks

from analysis.core.axis.pca import MIN_SAMPLES
from analysis.core.kinematics.filtering import lowpass
from analysis.core.kinematics.rotations import circular_median_deg, wrap_deg
from analysis.core.motion.classify import MotionTimeline
from analysis.core.motion.features import (
    MIN_SWING_PEAK_RAD_S,
    MIN_SWING_SKEW,
    SWING_LOWPASS_HZ,
    unwrapped,
)

__all__ = [
    "SignEvidence",
    "shank_rate_about_right",
    "swing_peak_level",
    "swing_peaks",
    "swing_flexion_evidence",
    "progression_sign_evidence",
    "swing_sign_evidence",
    "straight_leg_bound_evidence",
    "thigh_inclination_sign_evidence",
    "seated_knee_sign_evidence",
    "landing_sign_evidence",
]

#: straight-leg sign-rule margins below this (deg) are flagged as not confident.
MIN_SIGN_MARGIN_DEG = 5.0


#: upper bound on the bias of the geometric straight-leg reference toward flexion caused by
#: sensor placement: sensors in front of the bone line, ``atan(d_T/h_T) + atan(d_S/h_S)``; an
#: anterior thigh sensor 9 cm in front of the femur line 15 cm above the knee (31 deg) plus an
#: anterior shank sensor 5 cm in front of the tibia line 10 cm below it (27 deg). With
#: GEOMETRY_ERROR_DEG the bound (85 deg) covers the effective bias measured on four synthetic
#: cohorts (up to ~70 deg, median ~35 deg; docs/sign-rule.md).
MAX_SENSOR_BIAS_DEG = 60.0


#: extra allowance (deg) for the error of the estimated straight-leg angle, either geometry
#: estimator: the housings move on the soft tissue and the knee is not a fixed hinge (femoral
#: rollback, screw-home rotation), so the functional / accelerometer knee centre is not the
#: bone's. Measured toward flexion on four synthetic cohorts (~573 trials per path, two
#: generator versions, docs/sign-rule.md): up to 23.5 deg (marker functional centre) and
#: 20.6 deg (accelerometer joint position, low-passed).
GEOMETRY_ERROR_DEG = 25.0


#: knee hyperextension beyond the straight leg that the straight-leg bound tolerates (deg).
MAX_HYPEREXTENSION_DEG = 5.0


#: the "fastest rotations" of the swing-flexion rule: local maxima of |shank rate| at least
#: this far apart (s: the highest of each stride, mid swing, not its toe-off and heel-strike
#: neighbours 0.1-0.3 s away, where the knee is less flexed) and above this fraction of the
#: 90th percentile of their heights, with the whole comparison window inside the data
#: (:func:`swing_peaks`).
SWING_PEAK_FRACTION = 0.7
SWING_PEAK_SEPARATION_S = 0.5


#: half-width (s) of the window around each peak whose median knee angle is the comparison
#: (about one stride: 0.9-1.4 s in walking).
SWING_WINDOW_S = 0.6


#: swing-flexion rule is decisive when the median (over peaks) knee-angle excess at the peaks
#: reaches this (deg) with at least MIN_SWING_PEAKS peaks of which MIN_SWING_CONSISTENCY agree.
MIN_SWING_FLEXION_DEG = 10.0
MIN_SWING_PEAKS = 2
MIN_SWING_CONSISTENCY = 0.75


#: the motion is gait (for the gait-swing rule's gate) when the swing-flexion statistic
#: reaches this in magnitude, either sign: the fastest shank rotations come with a knee
#: excursion (seated leg swings, cycling: ~0).
MIN_GAIT_EXCURSION_DEG = 5.0


#: the shank rate is clipped at this many reference swing peaks for the cubic asymmetry.
SWING_CLIP = 1.5


#: progression rule is decisive when the speed-weighted cosine between the knee axis and the
#: subject's leftward direction reaches this in magnitude (the knee axis is within ~60 deg of
#: mediolateral on average).
MIN_PROGRESSION_COS = 0.5


#: progression rule applies when the knee centre's horizontal path is at least this many
#: times the knee-to-sensor distances (|u_a| + |u_b|, ~0.35 m): a few steps of walking.
MIN_PROGRESSION_PATH_SCALES = 5.0


@dataclass(frozen=True)
class SignEvidence:
    """One rule's verdict on the flexion sign (see the module docstring).

    rule : "swing-flexion", "progression", "gait-swing", "straight-leg" (bias-bounded
        excursion). vote : +1 keep the input sign, -1 flip, 0 none (gate not met).
    decisive : the rule's applicability gate is met and its margin reaches its threshold.
    margin : size of the evidence (no sign) in ``unit`` ("deg" for swing-flexion: median knee
        angle excess at the fastest shank rotations, and for straight-leg: how far the other
        sign is excluded; "cos" for progression: speed-weighted mean cosine between the knee
        axis and the subject's leftward direction; "ratio" for gait-swing: cubic asymmetry).
    detail : one human-readable line (the numbers behind the verdict).
    """

    rule: str
    vote: int
    decisive: bool
    margin: float
    unit: str
    detail: str


def shank_rate_about_right(
    gyro_b_rad_s: np.ndarray, axis_b: np.ndarray, rate_hz: float
) -> np.ndarray:
    """Shank angular velocity about the candidate *rightward* axis, low-passed (rad/s, (N,)).

    ``y_k = -gyro_B_k . a_B`` (a flexion-positive axis points left, so ``-a`` points right;
    positive ``y`` = the foot swinging forward), zero-phase Butterworth at
    :data:`SWING_LOWPASS_HZ` (2nd order per pass, at most 0.4 of the rate), run by run of
    finite samples (:func:`analysis.core.kinematics.filtering.lowpass`); NaN where the gyroscope is.
    """
    y = -(np.asarray(gyro_b_rad_s, float) @ np.asarray(axis_b, float))
    return lowpass(y, SWING_LOWPASS_HZ, rate_hz)


def swing_peak_level(speed_rad_s: np.ndarray, rate_hz: float) -> tuple[np.ndarray, float]:
    """Candidate swing peaks and their reference height (rad/s).

    The candidates are the local maxima of ``speed_rad_s`` (|shank rate about the knee axis|,
    rad/s, NaN allowed) of at least :data:`MIN_SWING_PEAK_RAD_S`, at least
    :data:`SWING_PEAK_SEPARATION_S` apart (``scipy.signal.find_peaks`` keeps the highest of
    neighbours closer than that: in gait the mid-swing peak of every stride); the reference is
    the 90th percentile of their heights (a typical mid-swing peak, robust to a single knock or
    spike). Returns ``(indices, reference)``; NaN without peaks.
    """
    v = np.asarray(speed_rad_s, float)
    sep = max(1, int(SWING_PEAK_SEPARATION_S * rate_hz))
    pk, props = find_peaks(
        np.where(np.isfinite(v), v, 0.0), height=MIN_SWING_PEAK_RAD_S, distance=sep
    )
    if pk.size == 0:
        return pk, float("nan")
    return pk, float(np.percentile(props["peak_heights"], 90))


def swing_peaks(speed_rad_s: np.ndarray, theta_deg: np.ndarray, rate_hz: float) -> np.ndarray:
    """Indices of the shank's fastest rotations (the swing peaks of the gait rules).

    The candidates of :func:`swing_peak_level` of at least :data:`SWING_PEAK_FRACTION` times
    the reference height, whose +-:data:`SWING_WINDOW_S` window lies inside the record with at
    least 80 % finite knee angles (``theta_deg``), finite at the peak itself.
    """
    v = np.asarray(speed_rad_s, float)
    th = np.asarray(theta_deg, float)
    pk, level = swing_peak_level(v, rate_hz)
    if pk.size == 0:
        return pk
    pk = pk[v[pk] >= SWING_PEAK_FRACTION * level]
    w = int(round(SWING_WINDOW_S * rate_hz))
    pk = pk[(pk >= w) & (pk + w < v.size)]
    cover = np.cumsum(np.concatenate([[0], np.isfinite(th).astype(int)]))
    frac = (cover[pk + w + 1] - cover[pk - w]) / (2 * w + 1)
    return pk[(frac >= 0.8) & np.isfinite(th[pk])]


def swing_flexion_evidence(
    theta_deg: np.ndarray,
    gyro_b_rad_s: np.ndarray,
    axis_b: np.ndarray,
    rate_hz: float,
    *,
    min_flexion_deg: float = MIN_SWING_FLEXION_DEG,
    mask: np.ndarray | None = None,
) -> SignEvidence:
    """Swing-flexion rule (both paths): the knee is flexed when the shank swings fastest.

    In walking and running the shank's fastest rotation is the mid-swing swing, and the knee
    is then flexed (foot clearance: 40-65 deg walking, 80-110 running) far beyond its median
    over the surrounding stride (10-25 deg). For each swing peak ``k`` (:func:`swing_peaks`,
    found on ``|y|``, so independent of the axis sign and of the walking direction),
    ``D_k = d(t_k) - median(d over t_k +- SWING_WINDOW_S)`` with ``d = wrap(theta - circular
    mean)`` (no datum needed); the statistic is ``median_k D_k`` (positive for a correct
    sign). Applicable with at least :data:`MIN_SWING_PEAKS` peaks; decisive when
    ``|median| >= min_flexion_deg`` and at least :data:`MIN_SWING_CONSISTENCY` of the peaks
    agree. Independent of the sensor placement and of the angle datum; assumes a swing that
    flexes the knee (gait, running, stairs), so seated leg swings (symmetric) abstain.

    Parameters
    ----------
    theta_deg : (N,) eq.-3 angle in the candidate sign, deg. gyro_b_rad_s : (N, 3) shank
    gyroscope, body frame; axis_b : (3,) candidate axis in B; rate_hz : sample rate, Hz.
    mask : (N,) bool, the samples where a swing peak may lie (the walking and running windows
    of :mod:`analysis.core.motion.classify`: a sit-to-stand's fastest shank rotation is not a swing);
    None = everywhere.
    """
    th = np.asarray(theta_deg, float)
    y = shank_rate_about_right(gyro_b_rad_s, axis_b, rate_hz)
    speed = np.abs(y) if mask is None else np.where(mask, np.abs(y), np.nan)
    pk = swing_peaks(speed, th, rate_hz)
    if pk.size < MIN_SWING_PEAKS:
        return SignEvidence(
            "swing-flexion", 0, False, 0.0, "deg", f"{pk.size} swing peak(s): not gait"
        )
    fin = np.isfinite(th)
    ref = np.degrees(np.angle(np.mean(np.exp(1j * np.radians(th[fin])))))
    d = wrap_deg(th - ref)
    w = int(round(SWING_WINDOW_S * rate_hz))
    # each peak's +-w window as one row of a strided view (swing_peaks keeps them inside)
    windows = sliding_window_view(d, 2 * w + 1)[pk - w]
    excess = d[pk] - np.nanmedian(windows, axis=1)
    med = float(np.median(excess))
    agree = float(np.mean(np.sign(excess) == np.sign(med)))
    decisive = bool(abs(med) >= min_flexion_deg and agree >= MIN_SWING_CONSISTENCY)
    detail = (
        f"knee angle at {pk.size} swing peaks (|shank rate| {np.nanmin(np.abs(y[pk])):.1f}-"
        f"{np.nanmax(np.abs(y[pk])):.1f} rad/s) minus its +-{SWING_WINDOW_S:g} s median: "
        f"median {med:+.1f} deg, {agree:.0%} agree"
    )
    return SignEvidence("swing-flexion", int(np.sign(med)), decisive, abs(med), "deg", detail)


def progression_sign_evidence(
    axis_g: np.ndarray,
    centre_path: np.ndarray,
    length_scale: float,
    *,
    up_g: np.ndarray = (0.0, 0.0, 1.0),
    min_cos: float = MIN_PROGRESSION_COS,
    min_path_scales: float = MIN_PROGRESSION_PATH_SCALES,
    mask: np.ndarray | None = None,
) -> SignEvidence:
    """Progression rule (marker path): the knee axis must point to the subject's LEFT.

    ``f_k`` = unit horizontal velocity of the knee centre (central difference over +-2 frames
    of ``centre_path``), the subject's forward direction while walking; right
    ``r_k = f_k x up``. A flexion-positive axis (right-hand rule, shank relative to thigh)
    points to the subject's left for either leg, so the statistic
    ``C = -sum_k |v_k| (a_k . r_k) / sum_k |v_k|`` (speed-weighted) is +1 for a correctly
    signed axis. Applicable when the horizontal path length exceeds ``min_path_scales`` times
    ``length_scale`` (the knee-to-sensor distances) and decisive when ``|C| >= min_cos``; squats
    or sitting (no net progression, forward direction alternating) give ``|C| ~ 0``. Assumes
    forward walking.

    Parameters
    ----------
    axis_g : (N, 3) candidate knee axis in G per sample (``D_G_B a_B``).
    centre_path : (N, 3) knee-centre trajectory in G (any length unit, NaN allowed).
    length_scale : a segment length in the same unit (gate); up_g : G's vertical (Z up).
    """
    up = np.asarray(up_g, float) / np.linalg.norm(up_g)
    p = np.asarray(centre_path, float)
    n = p.shape[0]
    if n < 5:
        return SignEvidence("progression", 0, False, 0.0, "cos", "too few frames")
    v = np.full_like(p, np.nan)
    v[2:-2] = (p[4:] - p[:-4]) / 4.0
    v = v - np.outer(v @ up, up)
    speed = np.linalg.norm(v, axis=1)
    right = np.cross(v, up)  # |right| = speed: the weighting is built in
    c = np.einsum("ki,ki->k", np.asarray(axis_g, float), right)
    ok = np.isfinite(c) & np.isfinite(speed)
    if mask is not None:
        ok &= np.asarray(mask, bool)
    path = float(speed[ok].sum())
    if not ok.any() or path <= 0:
        return SignEvidence("progression", 0, False, 0.0, "cos", "no horizontal motion")
    stat = float(-c[ok].sum() / path)
    gate = path >= min_path_scales * float(length_scale)
    decisive = bool(gate and abs(stat) >= min_cos)
    detail = (
        f"knee-axis/leftward cosine {stat:+.2f} over a {path:.3g}-unit path "
        f"({path / max(float(length_scale), 1e-12):.1f} segment scales)"
    )
    return SignEvidence(
        "progression", int(np.sign(stat)) if gate else 0, decisive, abs(stat), "cos", detail
    )


def swing_sign_evidence(
    gyro_b_rad_s: np.ndarray,
    axis_b: np.ndarray,
    rate_hz: float,
    *,
    gait: bool = True,
    min_peak_rad_s: float = MIN_SWING_PEAK_RAD_S,
    min_skew: float = MIN_SWING_SKEW,
    mask: np.ndarray | None = None,
) -> SignEvidence:
    """Gait-swing rule (both paths): the shank's fastest rotation is the forward swing.

    ``y`` = :func:`shank_rate_about_right` (positive = foot forward if ``a_B`` is
    flexion-positive). In forward walking and running the shank rotates forward quickly in
    swing (mid-swing peak 4-8 rad/s walking) and backward slowly over the longer stance, so
    ``y`` has a heavy positive tail; the cubic asymmetry ``S = sum y^3 / sum |y|^3`` in
    [-1, 1] (dominated by the fastest rotations; a symmetric oscillation gives 0, a gyroscope
    bias ``b`` adds about ``3 b E[y^2] / E|y|^3`` ~ 0.02 for 1 deg/s) is positive for a correct
    sign (the basis of gyroscope gait-event detection: Aminian et al. 2002, Salarian et al.
    2004). Applicable when ``P99(|y|) >= min_peak_rad_s`` and ``gait`` (the caller's
    sign-free check that the motion is gait: the swing-flexion rule's peaks show a knee
    excursion, so that seated leg swings, whose forward and backward speeds are the
    subject's choice, do not vote); decisive when ``|S| >= min_skew``. Independent of the
    sensor placement (a rigid segment has one angular velocity) and of the joint geometry;
    assumes forward walking (a backward walk reverses it). ``mask`` (N,) bool: the samples it
    reads (the walking and running windows of :mod:`analysis.core.motion.classify`); None = all.
    """
    y = shank_rate_about_right(gyro_b_rad_s, axis_b, rate_hz)
    if mask is not None:
        y = np.where(mask, y, np.nan)
    _, level = swing_peak_level(np.abs(y), rate_hz)
    y = y[np.isfinite(y)]
    if y.size < MIN_SAMPLES or not np.isfinite(level):
        return SignEvidence("gait-swing", 0, False, 0.0, "ratio", "no swing peak")
    # winsorised at 1.5 typical swing peaks, so that one knock cannot outweigh the strides
    y = np.clip(y, -SWING_CLIP * level, SWING_CLIP * level)
    den = float(np.sum(np.abs(y) ** 3))
    skew = float(np.sum(y**3) / den) if den > 0 else 0.0
    gate = level >= min_peak_rad_s and gait
    detail = (
        f"shank rate about the candidate right axis: swing peaks {level:.2f} rad/s, cubic "
        f"asymmetry {skew:+.2f}" + ("" if gait else " (not gait: no swing-flexion excursion)")
    )
    decisive = bool(gate and abs(skew) >= min_skew)
    return SignEvidence(
        "gait-swing", int(np.sign(skew)) if gate else 0, decisive, abs(skew), "ratio", detail
    )


def straight_leg_bound_evidence(
    theta_deg: np.ndarray,
    theta0_deg: float,
    *,
    max_bias_deg: float = MAX_SENSOR_BIAS_DEG + GEOMETRY_ERROR_DEG,
    max_hyperextension_deg: float = MAX_HYPEREXTENSION_DEG,
    min_margin_deg: float = MIN_SIGN_MARGIN_DEG,
) -> SignEvidence:
    """Bias-bounded straight-leg rule: which sign is *compatible* with a bounded theta0 bias.

    ``d = wrap(theta - theta0)``. If the input sign is right, ``d = flexion - b`` with
    flexion >= ``-max_hyperextension_deg`` and the bias ``b <= max_bias_deg`` (toward flexion:
    sensors in front of the bone line, plus the geometry estimator's error), so
    ``P2(d) >= -(max_bias + max_hyperext)``; if it is wrong, ``d = b - flexion`` and
    ``P98(d) <= max_bias + max_hyperext``. Exactly one of the two compatible -> that sign,
    margin = how far the other is excluded (deg); decisive when the margin reaches
    ``min_margin_deg``. Both compatible (excursions smaller than the bound, e.g. level gait or
    a TUG with anterior sensors) -> no vote; neither -> inconsistent geometry, no vote.
    """
    d = wrap_deg(np.asarray(theta_deg, float) - theta0_deg)
    d = d[np.isfinite(d)]
    if d.size == 0 or not np.isfinite(theta0_deg):
        return SignEvidence("straight-leg", 0, False, 0.0, "deg", "straight leg undefined")
    lo, hi = np.percentile(d, [2.0, 98.0])
    lim = max_bias_deg + max_hyperextension_deg
    plus_ok, minus_ok = lo >= -lim, hi <= lim
    detail = (
        f"beyond straight: P2 {lo:+.1f}, P98 {hi:+.1f} deg (limit +-{lim:.0f} deg = bias bound "
        f"{max_bias_deg:.0f} + hyperextension {max_hyperextension_deg:.0f})"
    )
    if plus_ok and not minus_ok:
        vote, margin = 1, float(hi - lim)
    elif minus_ok and not plus_ok:
        vote, margin = -1, float(-lim - lo)
    else:
        why = "inconclusive" if plus_ok else "inconsistent geometry"
        return SignEvidence("straight-leg", 0, False, 0.0, "deg", f"{detail}: {why}")
    return SignEvidence("straight-leg", vote, margin >= min_margin_deg, margin, "deg", detail)


# ---------------------------------------------------------------------------------- sign
#: the motion classes whose windows the thigh-inclination rule reads
POSTURE_TASKS = ("sit-to-stand", "stand-to-sit", "squat")
#: thigh-inclination rule: applicable with at least this much of those windows (s) and a thigh
#: inclination range (5-95 %) of at least this (deg; a rise or a squat turns the thigh by
#: 50-90 deg); decisive at |r| >= MIN_TASK_CORR (the right sign gives 0.9-1.0 on the synthetic
#: motions and r = -0.997 was measured with the wrong sign on real fast sit-to-stand, issue 18;
#: 0.7 is an engineering margin)
MIN_TASK_S = 0.5
MIN_THIGH_RANGE_DEG = 30.0
MIN_TASK_CORR = 0.7
#: seated-knee rule: decisive when the seated-minus-standing change reaches this (deg). Seated
#: on a chair the knee is ~90-100 deg (Schenkman et al. 1990; Janssen et al. 2002), standing
#: 0-5 deg (Perry & Burnfield 2010): ~90 deg apart, ~70 from a walking reference (median
#: flexion over a stride ~20 deg); 40 is half that, an engineering margin for high seats
MIN_SEATED_CHANGE_DEG = 40.0
#: landing rule: the knee flexes by at least this (deg) from touch-down to 0.1-0.3 s later
#: (20-25 deg at touch-down to 60-90 deg at the lowest point of a drop-jump or jump landing,
#: Bobbert et al. 1987), with MIN_SWING_CONSISTENCY of the landings agreeing; 10 is a margin
MIN_LANDING_FLEXION_DEG = 10.0
LANDING_WINDOW_S = (0.1, 0.3)


def thigh_inclination_sign_evidence(
    theta_deg: np.ndarray, timeline: MotionTimeline, *, min_corr: float = MIN_TASK_CORR
) -> SignEvidence:
    """Thigh-inclination rule (both paths): the knee flexes as the thigh approaches horizontal.

    Over the sit-to-stand, stand-to-sit and squat windows of ``timeline``, the Pearson
    correlation ``r`` of the candidate angle ``theta_deg`` (N,) deg (unwrapped) with the
    thigh's inclination from vertical (``timeline.thigh_inclination_deg``, sign-free: module
    docstring): rising from a chair the thigh turns from horizontal to vertical while the knee
    extends from ~90 deg to ~0 (Schenkman et al. 1990; Janssen et al. 2002), and a squat flexes
    both together. ``r > 0`` keeps the sign. Applicable with :data:`MIN_TASK_S` of those
    windows and a thigh range of :data:`MIN_THIGH_RANGE_DEG`; decisive at ``|r| >= min_corr``.
    """
    rule = "thigh-inclination"
    incl = timeline.thigh_inclination_deg
    if incl is None:
        return SignEvidence(rule, 0, False, 0.0, "r", "no thigh inclination")
    th = unwrapped(theta_deg)
    m = timeline.mask(*POSTURE_TASKS) & np.isfinite(th) & np.isfinite(incl)
    sec = float(m.sum()) / timeline.rate_hz
    if sec < MIN_TASK_S:
        return SignEvidence(rule, 0, False, 0.0, "r", f"{sec:.2f} s of sit-to-stand or squat")
    lo, hi = np.percentile(incl[m], [5.0, 95.0])
    if hi - lo < MIN_THIGH_RANGE_DEG or np.ptp(th[m]) == 0:
        return SignEvidence(rule, 0, False, 0.0, "r", f"thigh range {hi - lo:.0f} deg: too small")
    r = float(np.corrcoef(th[m], incl[m])[0, 1])
    n_win = sum(1 for w in timeline.windows if w[2] in POSTURE_TASKS)
    detail = (
        f"knee angle vs thigh inclination over {n_win} sit-to-stand/squat windows ({sec:.1f} s, "
        f"thigh {lo:.0f}-{hi:.0f} deg from vertical): r = {r:+.3f}"
    )
    return SignEvidence(rule, int(np.sign(r)), abs(r) >= min_corr, abs(r), "r", detail)


def seated_knee_sign_evidence(
    theta_deg: np.ndarray,
    timeline: MotionTimeline,
    *,
    min_change_deg: float = MIN_SEATED_CHANGE_DEG,
) -> SignEvidence:
    """Seated-knee rule (both paths): seated, the knee is ~90 deg more flexed than standing.

    ``D = wrap(circular median of theta over the sitting windows - circular median over the
    quiet-standing and standing windows)`` (the walking windows when there is less than
    :data:`MIN_TASK_S` of standing), in the candidate sign (deg): a difference, so no datum is
    needed. ``D > 0`` keeps the sign; applicable with :data:`MIN_TASK_S` of each; decisive at
    ``|D| >= min_change_deg``.
    """
    rule = "seated-knee"
    th = np.asarray(theta_deg, float)
    rate = timeline.rate_hz
    sit = timeline.mask("sitting") & np.isfinite(th)
    ref = timeline.mask("quiet-standing", "standing") & np.isfinite(th)
    what = "standing"
    if ref.sum() / rate < MIN_TASK_S:
        ref, what = timeline.mask("walking") & np.isfinite(th), "walking"
    if sit.sum() / rate < MIN_TASK_S or ref.sum() / rate < MIN_TASK_S:
        return SignEvidence(
            rule,
            0,
            False,
            0.0,
            "deg",
            f"{sit.sum() / rate:.1f} s sitting, {ref.sum() / rate:.1f} s {what}: not both",
        )
    d = float(wrap_deg(circular_median_deg(th[sit]) - circular_median_deg(th[ref])))
    detail = (
        f"knee angle seated ({sit.sum() / rate:.1f} s) minus {what} ({ref.sum() / rate:.1f} s): "
        f"{d:+.1f} deg"
    )
    return SignEvidence(rule, int(np.sign(d)), abs(d) >= min_change_deg, abs(d), "deg", detail)


def landing_sign_evidence(
    theta_deg: np.ndarray,
    timeline: MotionTimeline,
    *,
    min_flexion_deg: float = MIN_LANDING_FLEXION_DEG,
) -> SignEvidence:
    """Landing rule (both paths, needs the specific force for the flights): a jump lands on a
    flexing knee.

    For each landing of ``timeline.events["landing_s"]`` (the end of a flight), ``D_k`` = the
    median candidate angle over :data:`LANDING_WINDOW_S` after it minus the median over the
    0.05 s before it (deg, unwrapped): the knee flexes from ~20-25 deg at touch-down to 60-90
    deg at the lowest point (Bobbert et al. 1987). The statistic is ``median_k D_k``; decisive
    when it reaches ``min_flexion_deg`` with :data:`~analysis.core.sign.decide.MIN_SWING_CONSISTENCY`
    of the landings agreeing.
    """
    rule = "landing-flexion"
    land = np.asarray(timeline.events.get("landing_s", ()), float)
    if land.size == 0:
        return SignEvidence(rule, 0, False, 0.0, "deg", "no jump landing")
    th = unwrapped(theta_deg)
    rate, n = timeline.rate_hz, th.size
    k = np.round(land * rate).astype(int)
    a, b = (int(round(x * rate)) for x in LANDING_WINDOW_S)
    pre = max(1, int(round(0.05 * rate)))
    after = [np.nanmedian(th[i + a : min(n, i + b + 1)]) if i + a < n else np.nan for i in k]
    before = [np.nanmedian(th[max(0, i - pre) : i + 1]) for i in k]
    d = np.asarray(after) - np.asarray(before)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return SignEvidence(rule, 0, False, 0.0, "deg", "landings at the end of the recording")
    med = float(np.median(d))
    agree = float(np.mean(np.sign(d) == np.sign(med)))
    detail = (
        f"knee angle {LANDING_WINDOW_S[0]:g}-{LANDING_WINDOW_S[1]:g} s after {d.size} landing(s) "
        f"minus just before: median {med:+.1f} deg, {agree:.0%} agree"
    )
    decisive = abs(med) >= min_flexion_deg and agree >= MIN_SWING_CONSISTENCY
    return SignEvidence(rule, int(np.sign(med)), bool(decisive), abs(med), "deg", detail)
