"""The evidence of the absolute-angle datum: each a :class:`DatumEvidence` (value, one-sigma,
one line of numbers), read by :func:`analysis.core.datum.resolve.auto_datum` on the windows of the
motion it is valid for (:mod:`analysis.core.motion.classify`).

The common tool is :func:`vertical_angle_deg`: given one direction seen in each sensor frame
(``v_a`` in A, ``v_b`` in B), the eq.-3 angle of the pose in which those two directions
coincide in the plane perpendicular to the knee axis (``D_S1_S2 ~ Rz(theta)`` maps S2 to S1, so
``theta = angle(v_S1) - angle(v_S2)`` in that plane). ``theta_deg`` of the stride rules is the
eq.-3 angle in the output sign (flexion positive) and the paper's datum.

* :func:`standing_evidence` / :func:`quiet_upright_evidence` - quiet upright stance: the
  vertical's eq.-3 angle (the static datum's evidence too);
* :func:`walking_datum` - the stance extension of the walking (and turning) strides;
* :func:`running_datum` - the running windows' stride minimum as a function of cadence;
* :func:`sit_to_stand_datum` - the standing phase next to each rise and sit;
* :func:`standing_datum` - relaxed (not quiet) standing;
* :func:`jump_datum` - a jump gives none (flagged);
* :func:`most_extended_evidence`, :func:`geometry_evidence` - the flagged fallbacks.

The physics and the literature behind each value are in the docstring of
:mod:`analysis.core.datum.resolve` and in ``docs/motion.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from analysis.core.axis.pca import segment_frame
from analysis.core.kinematics.rotations import circular_median_deg, wrap_deg
from analysis.core.kinematics.vertical import (
    MIN_QUIET_UPRIGHT_S,
    Vertical,
    unit_rows,
    upright_mask,
)
from analysis.core.motion.classify import MotionTimeline
from analysis.core.motion.features import (
    LABELS,
    RUN_MIN_CADENCE_SPM,
    SHANK_UPRIGHT_MAX_DEG,
    true_runs,
    unwrapped,
)
from analysis.core.motion.features import UPRIGHT_MAX_DEG as SEGMENT_UPRIGHT_MAX_DEG

__all__ = [
    "DatumEvidence",
    "finite_or_none",
    "vertical_angle_deg",
    "standing_evidence",
    "quiet_upright_evidence",
    "walking_datum",
    "GAIT_STRIDE_LABELS",
    "running_datum",
    "running_min_flexion_deg",
    "sit_to_stand_datum",
    "standing_datum",
    "jump_datum",
    "most_extended_evidence",
    "geometry_evidence",
    "NOT_STANDING",
]

#: the motion windows whose strides the walking datum reads: a timed up-and-go's 3 m walks are
#: split by the classes into short walking windows around the turns, which leave one or two
#: whole strides; the turn's steps are strides too (the stance knee extends in them), and
#: reading them took the cohort's trials from 21 of 143 with no walking stride (the flagged
#: most-extended fallback) to every trial decided by gait (bench/datum_eval.py)
GAIT_STRIDE_LABELS = ("walking", "turn")

#: one-sigma of "standing = straight": relaxed standing knee flexion of healthy adults is a few
#: degrees (0-5 deg, Perry & Burnfield 2010), and people differ by about that much
STANDING_SD_DEG = 3.0
#: stride-minimum knee flexion in level walking: 0-5 deg (Perry & Burnfield 2010; Kadaba et al.
#: 1990), the middle of that range, and its one-sigma
WALK_EXTENSION_DEG = 2.5
WALK_EXTENSION_SD_DEG = 2.5
#: stride-minimum knee flexion in running and its one-sigma, calibrated on the real runs the
#: compendium has seen (docs/motion.md "Checked on real recordings"): stride minima of ~21 deg
#: at 3.5 m/s and ~28 deg sprinting (held-out trials, issue 18) and 4-16 deg (median ~10) on
#: the AddBiomechanics 5 m/s treadmill run; no cadence dependence holds across them (the
#: literature's 15-20 deg at foot strike and toe-off, Novacheck 1998, sits inside), so the prior
#: is their middle and the one-sigma the largest distance of a real stride minimum from it
#: (|4 - 17| = 13 deg; 9, the distance of their medians, was exceeded by 12 deg on the 5 m/s
#: run with a reordered left triad, docs/motion.md "Other cluster triads"): never confident
RUN_EXTENSION_DEG = 17.0
RUN_EXTENSION_SD_DEG = 13.0
#: a running swing with no stride around it (a lone swing: one swing of the leg in the
#: recording's run, as a lab's sprint across the capture volume gives) reads its minimum
#: within this many seconds of its peak (s): half the longest running stride, 120 /
#: RUN_MIN_CADENCE_SPM s, so the window holds the toe-off before the swing and the late
#: swing after it, where a running knee is most extended (Novacheck 1998), and no second stance
LONE_RUN_HALF_WINDOW_S = 60.0 / RUN_MIN_CADENCE_SPM
#: the estimate's own waveform error at full extension, one-sigma (soft-tissue artefact and
#: orientation error are largest there: the paper's Bland-Altman plots disagree most near full
#: extension, section 4.1)
EXTENSION_WAVEFORM_SD_DEG = 2.5
#: the vertical must make at least this angle with the knee axis to define an angle about it
MIN_OFF_AXIS_DEG = 30.0
#: one-sigma of the fallbacks, each the largest error it made where it applied on the real
#: trials with four cluster triads per leg, both paths (docs/motion.md, "Other cluster
#: triads"): most-extended 10.5 deg (it was 7, its largest error with one triad per leg, 6.9;
#: the other triads reached 10.5); the geometry's straight leg from a marker functional centre
#: 28 deg (30 kept), from an accelerometer joint centre 124 deg (median 16: on real motion it
#: tells little more than which half-circle, and says so)
MOST_EXTENDED_SD_DEG = 10.5
GEOMETRY_SD_DEG = 30.0
ACC_GEOMETRY_SD_DEG = 125.0
#: geometric straight-leg bias bound (sensors off the bone line), deg, for the fallback check
GEOMETRY_BIAS_BOUND_DEG = 60.0
#: relaxed standing (upright, slow, not quiet): weight shifts and a knee a few degrees more
#: flexed than in quiet stance; added in quadrature to the quiet stance's one-sigma
#: (engineering value)
RELAXED_STANDING_SD_DEG = 4.0
#: the end of a rise and the start of a sit: the knee at its most extended, as in standing
#: (0-5 deg, Perry & Burnfield 2010), within this of the event (s: the rise's end is detected
#: within a few tenths of a second)
STS_STANDING_FLEXION_DEG = 2.5
STS_STANDING_WINDOW_S = 1.0
#: a rise that does not pause in standing (repeated sit-to-stand: the legs turn back down
#: before they straighten) ends at this knee flexion, one-sigma: the real repeated
#: sit-to-stand trials' most extended knee per rise, from the expert IK, 6-32 deg (20 rises,
#: mean 16.7, SD 8.2; docs/motion.md); a rise followed by slow standing ends straight
#: (STS_STANDING_FLEXION_DEG)
STS_NO_PAUSE_FLEXION_DEG = 15.0
STS_NO_PAUSE_SD_DEG = 8.0


#: the motion classes in which a knee is straight at some point: quiet stance and standing, and
#: gait, turns and jumps (stance, take-off); without any of them, a recording that the classes
#: find seated gives the most-extended fallback no straight knee to take (a sit-to-stand that
#: never reaches standing: real single rises with weak legs ended 24-39 deg flexed,
#: docs/motion.md "Single cycles")
UPRIGHT_CLASSES = ("quiet-standing", "standing", "walking", "running", "turn", "jump")

#: the motion classes that are not standing (their samples never count as a standing datum)
NOT_STANDING = tuple(lab for lab in LABELS if lab not in ("unknown", "quiet-standing", "standing"))


def finite_or_none(x: float):
    """``x`` as a float, or None when it is not finite (JSON has no NaN)."""
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True)
class DatumEvidence:
    """One evidence for the datum: the eq.-3 angle of the straight leg it implies.

    rule : "quiet-upright", "gait-extension", "most-extended", "geometry", "static-file",
    "static-interval". applicable : its conditions hold. value_deg : the datum (deg, in the
    output's sign; subtracted from eq. 3). uncertainty_deg : one-sigma. n : samples (standing)
    or strides (gait) used. detail : one line of numbers.
    """

    rule: str
    applicable: bool
    value_deg: float
    uncertainty_deg: float
    n: int
    detail: str

    def as_dict(self) -> dict:
        """JSON-friendly dict (NaN -> None)."""
        return {
            "rule": self.rule,
            "applicable": self.applicable,
            "value_deg": finite_or_none(self.value_deg),
            "uncertainty_deg": finite_or_none(self.uncertainty_deg),
            "n": int(self.n),
            "detail": self.detail,
        }


# --------------------------------------------------------------------------------------------
# the eq.-3 angle of a direction seen in both frames
# --------------------------------------------------------------------------------------------
def vertical_angle_deg(
    v_a: np.ndarray, v_b: np.ndarray, axis_a: np.ndarray, axis_b: np.ndarray
) -> np.ndarray:
    """Eq.-3 angle (deg, (-180, 180]) of the pose in which ``v_a`` (frame A) and ``v_b``
    (frame B) point the same way about the knee axis (section 2, eqs. 2-3).

    The segment frames are eq. 2's (:func:`analysis.core.axis.pca.segment_frame`) for the given
    (signed) axes, so the result is in the same datum and sign as the flexion computed with
    those axes. ``v_S1 = D_A_S1^T v_a``, ``v_S2 = D_B_S2^T v_b``; with ``D_S1_S2 ~ Rz(theta)``,
    ``theta = atan2(v_S1) - atan2(v_S2)`` in the xy plane. Samples whose vector lies within
    :data:`MIN_OFF_AXIS_DEG` of the axis (the angle about the axis is ill-defined) are NaN.

    v_a, v_b : (N, 3) or (3,) vectors (any length). axis_a, axis_b : (3,) unit knee axis in A, B.
    """
    d_a_s1, _ = segment_frame(axis_a)
    d_b_s2, _ = segment_frame(axis_b)
    pa = unit_rows(np.atleast_2d(v_a)) @ d_a_s1  # rows: coordinates in S1
    pb = unit_rows(np.atleast_2d(v_b)) @ d_b_s2
    th = np.arctan2(pa[:, 1], pa[:, 0]) - np.arctan2(pb[:, 1], pb[:, 0])
    lim = np.sin(np.deg2rad(MIN_OFF_AXIS_DEG))
    ok = (np.hypot(pa[:, 0], pa[:, 1]) >= lim) & (np.hypot(pb[:, 0], pb[:, 1]) >= lim)
    return np.where(ok, wrap_deg(np.rad2deg(th)), np.nan)


def _finite_median(x: np.ndarray) -> float:
    """Median of the finite values of ``x``; NaN (without NumPy's all-NaN warning) when none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def _cadence_phrase(cads_spm: np.ndarray) -> str:
    """The strides' median cadence (steps/min) for a detail line, or "cadence unknown"."""
    c = _finite_median(cads_spm)
    return f"cadence {c:.0f} steps/min" if np.isfinite(c) else "cadence unknown"


def _robust_sd(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    if x.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


# --------------------------------------------------------------------------------------------
# the evidence
# --------------------------------------------------------------------------------------------
def standing_evidence(
    vertical: Vertical,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    *,
    rule: str = "quiet-upright",
    select: np.ndarray | None = None,
) -> DatumEvidence:
    """Quiet-upright evidence (module docstring): the eq.-3 angle of the vertical while standing.

    Uses the samples that are quiet (``vertical.quiet``), upright (:func:`upright_mask` with the
    knee-centre -> sensor vectors ``u_a``/``u_b``; not applied, and said so, when they are None)
    and inside ``select`` (a boolean mask, e.g. a static interval). Value: the median of
    :func:`vertical_angle_deg` over them; one-sigma: :data:`STANDING_SD_DEG` combined with their
    robust spread. Applicable with at least :data:`MIN_QUIET_UPRIGHT_S` of such samples.
    """
    n_all = vertical.quiet.shape[0]
    sel = np.ones(n_all, dtype=bool) if select is None else np.asarray(select, bool)
    theta_v = vertical_angle_deg(vertical.up_a, vertical.up_b, axis_a, axis_b)
    quiet = vertical.quiet & sel
    if u_a is not None and u_b is not None:
        upright = upright_mask(vertical, u_a, u_b) & sel
        note = ""
    else:
        upright = sel.copy()
        note = "; the joint geometry's upright test not applied"
    use = quiet & upright & np.isfinite(theta_v)
    rate = vertical.rate_hz
    dur = float(use.sum()) / rate
    value = circular_median_deg(theta_v[use])
    spread = _robust_sd(wrap_deg(theta_v[use] - value)) if use.any() else float("nan")
    unc = float(np.hypot(STANDING_SD_DEG, spread)) if use.any() else float("nan")
    detail = (
        f"{dur:.2f} s quiet and upright of {sel.sum() / rate:.2f} s ({quiet.sum() / rate:.2f} s "
        f"quiet, {upright.sum() / rate:.2f} s upright; vertical: {vertical.source}{note})"
    )
    if use.any():
        detail += f"; eq.-3 angle of the standing leg {value:+.1f} deg (spread {spread:.1f})"
    ok = dur >= MIN_QUIET_UPRIGHT_S
    return DatumEvidence(rule, bool(ok), value, unc, int(use.sum()), detail)


def geometry_evidence(
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    source: str = "",
) -> DatumEvidence:
    """Geometry evidence (last fallback): the eq.-3 angle at which the knee-centre -> sensor
    vectors are collinear (thigh sensor up the thigh, shank sensor down the shank), i.e.
    :func:`vertical_angle_deg` of ``u_a`` and ``-u_b``; biased by sensors off the bone line.
    One-sigma :data:`GEOMETRY_SD_DEG`, or :data:`ACC_GEOMETRY_SD_DEG` for an accelerometer
    joint centre (``source``)."""
    if u_a is None or u_b is None:
        return DatumEvidence("geometry", False, np.nan, np.nan, 0, "no joint geometry")
    v = float(vertical_angle_deg(u_a, -np.asarray(u_b, float), axis_a, axis_b)[0])
    ok = bool(np.isfinite(v))
    detail = f"straight-leg angle of the knee-centre -> sensor vectors ({source}) {v:+.1f} deg"
    if not ok:
        detail = "knee-centre -> sensor vectors along the knee axis: straight leg undefined"
    sd = ACC_GEOMETRY_SD_DEG if source == "accelerometer-joint-position" else GEOMETRY_SD_DEG
    return DatumEvidence("geometry", ok, v, sd, 1, detail)


def _seated_only(timeline: MotionTimeline | None) -> bool:
    """The motion classes find sitting and none of :data:`UPRIGHT_CLASSES` (False without a
    timeline)."""
    if timeline is None:
        return False
    return timeline.seconds("sitting") > 0 and timeline.seconds(*UPRIGHT_CLASSES) == 0


def _upright_by_classes(timeline: MotionTimeline | None) -> np.ndarray | None:
    """Samples whose segments the motion classes find upright (thigh within
    :data:`~analysis.core.motion.features.UPRIGHT_MAX_DEG`, shank within
    :data:`~analysis.core.motion.features.SHANK_UPRIGHT_MAX_DEG` of vertical, on the classes'
    long axes), or None when the timeline has no inclinations."""
    if timeline is None or timeline.thigh_inclination_deg is None:
        return None
    if timeline.shank_inclination_deg is None:
        return None
    with np.errstate(invalid="ignore"):
        return (np.asarray(timeline.thigh_inclination_deg) <= SEGMENT_UPRIGHT_MAX_DEG) & (
            np.asarray(timeline.shank_inclination_deg) <= SHANK_UPRIGHT_MAX_DEG
        )


def most_extended_evidence(
    theta_deg: np.ndarray,
    tilt: Vertical,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    geometric_deg: float,
    timeline: MotionTimeline | None = None,
) -> DatumEvidence:
    """Most-extended fallback: the 2nd percentile of the angle over upright samples is the
    straight leg; applicable only within :data:`GEOMETRY_BIAS_BOUND_DEG` of the geometric
    straight-leg angle ``geometric_deg``.

    Upright: the knee-centre -> sensor vectors up and down within :data:`UPRIGHT_MAX_DEG` of
    ``tilt`` (the lab vertical or the onboard orientation), or, when ``timeline`` has them, the
    motion classes' segment inclinations upright (their long axes are the joint geometry's or
    better: the mean vertical over gait or standing, the seated thigh's horizontal;
    docs/motion.md). Either test misses upright samples when its axes are tilted; neither
    passes a seated thigh. On short real jumps with virtual IMUs the accelerometer joint centre
    tilted the vectors so far that 0-0.2 s passed the vector test, against 1-1.6 s on the
    classes' axes (docs/motion.md, "Other cluster triads"). Not applicable when the classes
    find sitting and none of :data:`UPRIGHT_CLASSES`: the upright test admits a knee flexed
    by up to ~80 deg, and a rise that never reaches standing is no straight knee
    (docs/motion.md, "Single cycles")."""
    rule = "most-extended"
    if u_a is None or u_b is None:
        return DatumEvidence(rule, False, np.nan, np.nan, 0, "no joint geometry")
    x = np.asarray(theta_deg, float)
    by_classes = _upright_by_classes(timeline)
    up = upright_mask(tilt, u_a, u_b)
    if by_classes is not None:
        up = up | by_classes
    up &= np.isfinite(x)
    dur = up.sum() / tilt.rate_hz
    if dur < MIN_QUIET_UPRIGHT_S:
        return DatumEvidence(rule, False, np.nan, np.nan, int(up.sum()), f"{dur:.2f} s upright")
    if _seated_only(timeline):
        detail = (
            f"{dur:.2f} s pass the upright test, but the motion classes find "
            "sitting and no standing, gait, turn or jump: the most extended posture may be the "
            "top of a rise that never straightened"
        )
        return DatumEvidence(rule, False, np.nan, np.nan, int(up.sum()), detail)
    value = float(wrap_deg(np.percentile(x[up], 2.0)))
    gap = float(wrap_deg(value - geometric_deg)) if np.isfinite(geometric_deg) else np.nan
    ok = bool(np.isfinite(gap) and abs(gap) <= GEOMETRY_BIAS_BOUND_DEG)
    how = tilt.source if by_classes is None else f"{tilt.source} or the motion classes"
    detail = (
        f"most extended upright posture (P2 over {dur:.1f} s upright, {how}) {value:+.1f} "
        f"deg, {gap:+.1f} deg from the geometric straight leg"
    )
    return DatumEvidence(rule, ok, value, MOST_EXTENDED_SD_DEG, int(up.sum()), detail)


def running_min_flexion_deg(cadence_spm) -> np.ndarray:
    """The running stride's minimum knee flexion (deg) for a cadence (steps/min): the
    calibrated :data:`RUN_EXTENSION_DEG` at every cadence (a rise with cadence, the earlier
    engineering table, is contradicted by the real 5 m/s run; docs/motion.md)."""
    return np.full(np.shape(cadence_spm), RUN_EXTENSION_DEG, dtype=float)


def quiet_upright_evidence(
    vertical: Vertical,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    timeline: MotionTimeline | None,
) -> DatumEvidence:
    """Quiet standing anywhere in the recording (rule "quiet-upright"): :func:`standing_evidence`
    on the samples that are quiet and upright and that the motion classes do not place in
    another activity (:data:`NOT_STANDING`; a class can only take samples away, so a posture the
    classifier leaves unknown still counts), so that a still seated posture or a pause inside a
    squat can never pass for standing."""
    select = None if timeline is None else ~timeline.mask(*NOT_STANDING)
    if u_a is None or u_b is None:
        return DatumEvidence("quiet-upright", False, np.nan, np.nan, 0, "no joint geometry")
    return standing_evidence(vertical, axis_a, axis_b, u_a, u_b, select=select)


def _still(timeline: MotionTimeline, mask: np.ndarray) -> np.ndarray:
    """``mask`` and the timeline's slow samples (a standing that still moves, between two rises,
    is no datum)."""
    return mask if timeline.slow is None else mask & timeline.slow


def standing_datum(
    tilt: Vertical,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    u_a: np.ndarray | None,
    u_b: np.ndarray | None,
    timeline: MotionTimeline,
) -> DatumEvidence:
    """Relaxed standing: the same evidence on the quiet-standing and standing windows,
    without the quiet test, with the vertical ``tilt`` of every sample (the lab vertical
    through the triads, or the orientation's Earth Z: an accelerometer is not gravity while
    the body moves) and :data:`RELAXED_STANDING_SD_DEG` more uncertainty (rule "standing").
    Between tasks people rarely stand as still as the quiet test asks (1 deg RMS over 0.5 s):
    the TUG's standing before gait initiation lasts well under a second."""
    everywhere = replace(tilt, quiet=np.ones_like(tilt.quiet, dtype=bool))
    # the classes' standing is upright by their long axes (which check the joint geometry
    # against the vertical at rest); the geometry's own upright test is not repeated
    e = standing_evidence(
        everywhere, axis_a, axis_b, None, None, rule="standing",
        select=_still(timeline, timeline.mask("quiet-standing", "standing")),
    )  # fmt: skip
    return replace(
        e,
        uncertainty_deg=float(np.hypot(e.uncertainty_deg, RELAXED_STANDING_SD_DEG)),
        detail=e.detail + "; upright by the motion classes' standing",
    )


def _swing_peak_samples(timeline: MotionTimeline, n: int) -> np.ndarray:
    """Sample indices of the timeline's swing peaks (``events["swing_peak_s"]``, s) that lie
    in ``range(n)``, in time order."""
    rate = timeline.rate_hz
    pk = np.round(np.asarray(timeline.events.get("swing_peak_s", ()), float) * rate).astype(int)
    return pk[(pk >= 0) & (pk < n)]


def _stride_minima(theta_deg: np.ndarray, timeline: MotionTimeline, *labels: str):
    """(minimum angle, cadence) of each stride between consecutive swing peaks whose samples
    are all labelled one of ``labels``."""
    th = unwrapped(theta_deg)
    pk = _swing_peak_samples(timeline, th.size)
    mask = timeline.mask(*labels)
    cad = timeline.cadence_spm if timeline.cadence_spm is not None else np.full(th.size, np.nan)
    mins, cads = [], []
    for a, b in zip(pk[:-1], pk[1:], strict=True):  # loop over strides
        if mask[a : b + 1].all() and np.isfinite(th[a : b + 1]).any():
            mins.append(float(np.nanmin(th[a : b + 1])))
            cads.append(_finite_median(cad[a : b + 1]))  # a lone stride has no cadence
    return np.asarray(mins), np.asarray(cads)


def _lone_swing_minima(theta_deg: np.ndarray, timeline: MotionTimeline, label: str):
    """Minimum angle (deg) around each swing peak labelled ``label`` that is in no stride of
    :func:`_stride_minima` (neither interval to a neighbouring peak wholly ``label``): over
    :data:`LONE_RUN_HALF_WINDOW_S` either side of the peak, inside its run of ``label``."""
    rate = timeline.rate_hz
    pk = _swing_peak_samples(timeline, np.size(theta_deg))
    mask = timeline.mask(label)
    in_stride = np.zeros(pk.size, bool)
    for k, (a, b) in enumerate(zip(pk[:-1], pk[1:], strict=True)):  # loop over strides
        if mask[a : b + 1].all():
            in_stride[k] = in_stride[k + 1] = True
    lone = pk[~in_stride & mask[pk]]
    if lone.size == 0:  # the usual case: no unwrapping of a long recording for nothing
        return np.zeros(0)
    th = unwrapped(theta_deg)
    half = int(round(LONE_RUN_HALF_WINDOW_S * rate))
    starts, ends = true_runs(mask)
    mins = []
    for p in lone:  # loop over lone swings
        r = int(np.searchsorted(starts, p, side="right")) - 1
        seg = th[max(p - half, int(starts[r])) : min(p + half + 1, int(ends[r]))]
        if np.isfinite(seg).any():
            mins.append(float(np.nanmin(seg)))
    return np.asarray(mins)


def walking_datum(theta_deg: np.ndarray, timeline: MotionTimeline) -> DatumEvidence:
    """The stance extension of walking (rule "gait-extension:walking"): the median of the
    stride minima of the output-sign angle ``theta_deg`` (deg) between consecutive swing peaks
    inside the walking and turn windows (a turn is stepped, :data:`GAIT_STRIDE_LABELS`), taken
    as :data:`~analysis.core.datum.resolve.WALK_EXTENSION_DEG` (0-5 deg, Perry & Burnfield 2010; Kadaba
    et al. 1990); the one-sigma of :func:`analysis.core.datum.resolve.gait_extension_evidence`."""
    rule = "gait-extension:walking"
    mins, cads = _stride_minima(theta_deg, timeline, *GAIT_STRIDE_LABELS)
    if mins.size == 0:
        return DatumEvidence(rule, False, np.nan, np.nan, 0, "no walking stride")
    med, spread = float(np.median(mins)), _robust_sd(mins)
    unc = float(
        np.sqrt(WALK_EXTENSION_SD_DEG**2 + EXTENSION_WAVEFORM_SD_DEG**2 + spread**2 / mins.size)
    )
    detail = (
        f"{mins.size} walking strides ({_cadence_phrase(cads)}): stride-minimum "
        f"angle {med:+.1f} deg (spread {spread:.1f}) taken as {WALK_EXTENSION_DEG:g} deg flexion"
    )
    return DatumEvidence(
        rule, True, float(wrap_deg(med - WALK_EXTENSION_DEG)), unc, mins.size, detail
    )


def running_datum(theta_deg: np.ndarray, timeline: MotionTimeline) -> DatumEvidence:
    """The running windows' stride minimum as a function of cadence (rule
    "gait-extension:running"): each stride's minimum, and the minimum around each lone
    running swing (:func:`_lone_swing_minima`, cadence unknown), minus
    :func:`running_min_flexion_deg` of its cadence, the median over them; one-sigma
    :data:`~analysis.core.datum.resolve.RUN_EXTENSION_SD_DEG` with the waveform error and the spread."""
    rule = "gait-extension:running"
    mins, cads = _stride_minima(theta_deg, timeline, "running")
    lone = _lone_swing_minima(theta_deg, timeline, "running")
    n_lone = lone.size
    mins, cads = np.concatenate([mins, lone]), np.concatenate([cads, np.full(n_lone, np.nan)])
    if mins.size == 0:
        return DatumEvidence(rule, False, np.nan, np.nan, 0, "no running stride")
    prior = running_min_flexion_deg(cads)
    off = mins - prior
    med, spread = float(np.median(off)), _robust_sd(off)
    unc = float(
        np.sqrt(RUN_EXTENSION_SD_DEG**2 + EXTENSION_WAVEFORM_SD_DEG**2 + spread**2 / off.size)
    )
    detail = (
        f"{off.size} running strides"
        + (f" ({n_lone} of them lone swings, +-{LONE_RUN_HALF_WINDOW_S:.2f} s)" if n_lone else "")
        + f" ({_cadence_phrase(cads)}): stride minima "
        f"taken as {np.median(prior):.1f} deg flexion (cadence table, literature + engineering)"
    )
    return DatumEvidence(rule, True, float(wrap_deg(med)), unc, off.size, detail)


def sit_to_stand_datum(theta_deg: np.ndarray, timeline: MotionTimeline) -> DatumEvidence:
    """The standing phase of sit-to-stand (rule "sit-to-stand:standing"): the most extended
    output-sign angle within :data:`STS_STANDING_WINDOW_S` after each rise ends and before each
    sit starts (``timeline.events`` "rise_s" / "sit_s"; seated samples excluded), taken as
    :data:`STS_STANDING_FLEXION_DEG`: a repeated sit-to-stand test has no standing pause long
    enough for the standing evidence, but every rise ends at the standing posture."""
    rule = "sit-to-stand:standing"
    th = unwrapped(theta_deg)
    rate, w = timeline.rate_hz, int(round(STS_STANDING_WINDOW_S * timeline.rate_hz))
    seated = timeline.mask("sitting")
    ends = [int(round(t * rate)) for t in timeline.events.get("rise_s", ())]
    starts = [int(round(t * rate)) for t in timeline.events.get("sit_s", ())]
    spans = [(i, i + w) for i in ends] + [(i - w, i) for i in starts]
    mins = []
    for a, b in spans:  # loop over events
        a, b = max(0, a), min(th.size, b)
        x = th[a:b][~seated[a:b]]
        if np.isfinite(x).any():
            mins.append(float(np.nanmin(x)))
    if not mins:
        return DatumEvidence(rule, False, np.nan, np.nan, 0, "no sit-to-stand")
    m = np.asarray(mins)
    med, spread = float(np.median(m)), _robust_sd(m)
    paused = _paused(timeline, spans)
    prior, sd = (
        (STS_STANDING_FLEXION_DEG, STANDING_SD_DEG)
        if paused
        else (STS_NO_PAUSE_FLEXION_DEG, STS_NO_PAUSE_SD_DEG)
    )
    unc = float(np.sqrt(sd**2 + EXTENSION_WAVEFORM_SD_DEG**2 + spread**2 / m.size))
    detail = (
        f"{len(ends)} rise(s), {len(starts)} sit(s): most extended angle next to them {med:+.1f} "
        f"deg (spread {spread:.1f}) taken as {prior:g} deg flexion ("
        + (
            "they pause in slow standing)"
            if paused
            else "no standing pause: the legs need not straighten)"
        )
    )
    return DatumEvidence(rule, True, float(wrap_deg(med - prior)), unc, m.size, detail)


def _paused(timeline: MotionTimeline, spans: list[tuple[int, int]]) -> bool:
    """Whether the windows next to the rises and sits hold slow standing of at least
    :data:`~analysis.core.kinematics.vertical.MIN_QUIET_UPRIGHT_S` each (a standing pause)."""
    stand = _still(timeline, timeline.mask("quiet-standing", "standing"))
    need = MIN_QUIET_UPRIGHT_S * timeline.rate_hz
    return bool(spans) and all(
        stand[max(0, a) : min(stand.size, b)].sum() >= need for a, b in spans
    )


def jump_datum(timeline: MotionTimeline) -> DatumEvidence:
    """A jump alone gives no datum (rule "jump", never applicable; ``n`` = the jumps): take-off,
    flight and landing never hold the knee at a known angle (on real drop jumps the
    stride-minimum rule was 15-18 deg off, issue 18). When a recording's only evidence is this
    one (``n > 0``), the datum is undetermined and must be flagged."""
    n = sum(1 for w in timeline.windows if w[2] == "jump")
    detail = (
        f"{n} jump(s): a jump gives no datum (no known knee angle at take-off, in flight or on "
        "landing); flagged when nothing else applies"
        if n
        else "no jump"
    )
    return DatumEvidence("jump", False, np.nan, np.nan, n, detail)
