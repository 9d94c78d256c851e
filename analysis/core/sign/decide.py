"""The flexion sign, decided from the data alone (no truth): the whole decision.

The PCA axis sign, and therefore the sign of the eq.-3 angle, is arbitrary (section 2).
Flipping both axes negates the z-x-y first angle exactly, so choosing the sign is choosing
``s in {+1, -1}`` for ``theta_out = s * theta``. With the right sign the output axis
(right-hand rule, shank relative to thigh) points to the subject's LEFT for either leg.

A sign is a mirror choice (forward <-> backward in the sagittal plane), so only evidence that
tells forward from backward, or flexion from extension, can decide it; gravity alone cannot.
The rules are in :mod:`analysis.core.sign.rules` (one function each, a :class:`SignEvidence`);
this module runs each on the windows of the motion it is valid for
(:func:`analysis.core.motion.classify.classify_motion`: swing-flexion on walking, running and turns,
gait-swing on walking and running, progression everywhere but rising, squatting and jumping, the
thigh-inclination rule on sit-to-stand and squats, the seated-knee rule on sitting and standing,
the landing rule on jumps; a rule with no valid window abstains and says so), combines them in
the order of :data:`PRECEDENCE`, applies the straight-leg **veto** (a sign that puts the knee
further beyond straight than the measured placement-bias bound is never kept, whatever rule
proposed it: :func:`decide_sign`) and the never-confident fallbacks. Confident only when a rule
valid for the motion decides and no valid rule disagrees. :func:`flexion_sign` is the one entry
point (:func:`analysis.core.flexion.knee_flexion` calls it once). The physics, the assumptions
and the measured evidence behind the thresholds and the precedence are in
``docs/sign-rule.md`` and ``docs/motion.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from analysis.core.kinematics.geometry import SegmentGeometry
from analysis.core.kinematics.rotations import wrap_deg
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.kinematics.vertical import legs_vertical
from analysis.core.motion.classify import MotionTimeline
from analysis.core.motion.features import MIN_SWING_PEAK_RAD_S, MIN_SWING_SKEW, SWING_LOWPASS_HZ
from analysis.core.sign.rules import (
    GEOMETRY_ERROR_DEG,
    MAX_HYPEREXTENSION_DEG,
    MAX_SENSOR_BIAS_DEG,
    MIN_GAIT_EXCURSION_DEG,
    MIN_LANDING_FLEXION_DEG,
    MIN_PROGRESSION_COS,
    MIN_SEATED_CHANGE_DEG,
    MIN_SIGN_MARGIN_DEG,
    MIN_SWING_CONSISTENCY,
    MIN_SWING_FLEXION_DEG,
    MIN_TASK_CORR,
    SignEvidence,
    landing_sign_evidence,
    progression_sign_evidence,
    seated_knee_sign_evidence,
    straight_leg_bound_evidence,
    swing_flexion_evidence,
    swing_sign_evidence,
    thigh_inclination_sign_evidence,
)

__all__ = [
    "SignThresholds",
    "SignDecision",
    "SignEvidence",
    "SignOutcome",
    "PRECEDENCE",
    "GAIT_MOTIONS",
    "SWING_MOTIONS",
    "VETO_SOURCES",
    "flexion_sign",
    "collect_sign_evidence",
    "decide_sign",
    "combine_sign_evidence",
    "decide_flexion_sign",
    "weak_vote",
    "sign_agreement",
    # thresholds the rest of the compendium reads
    "GEOMETRY_ERROR_DEG",
    "MAX_HYPEREXTENSION_DEG",
    "MAX_SENSOR_BIAS_DEG",
    "MIN_SIGN_MARGIN_DEG",
    "MIN_SWING_CONSISTENCY",
    "MIN_SWING_PEAK_RAD_S",
    "SWING_LOWPASS_HZ",
    # the rules (analysis.core.sign.rules), named here for callers of the decision
    "straight_leg_bound_evidence",
    "swing_flexion_evidence",
    "swing_sign_evidence",
    "progression_sign_evidence",
]

#: the motion classes the gait rules read: gait-swing on walking and running (a forward swing),
#: swing-flexion also on turns (a turn is stepped, and a stepping knee flexes in swing: foot
#: clearance; a TUG's turns hold a third of its strides)
GAIT_MOTIONS = ("walking", "running")
SWING_MOTIONS = (*GAIT_MOTIONS, "turn")
#: the motion classes whose knee-centre displacement is not walking (the progression rule
#: leaves them out)
NOT_PROGRESSION = ("sitting", "sit-to-stand", "stand-to-sit", "squat", "jump")

#: each rule's decisive threshold (in its unit); a sub-threshold vote of at least
#: WEAK_FRACTION of it is "weak evidence", used (never confidently) when nothing is decisive.
DECISIVE_MARGIN = {
    "swing-flexion": MIN_SWING_FLEXION_DEG,
    "progression": MIN_PROGRESSION_COS,
    "gait-swing": MIN_SWING_SKEW,
    "thigh-inclination": MIN_TASK_CORR,
    "seated-knee": MIN_SEATED_CHANGE_DEG,
    "landing-flexion": MIN_LANDING_FLEXION_DEG,
    "straight-leg": MIN_SIGN_MARGIN_DEG,
}
WEAK_FRACTION = 0.5


#: the order in which decisive rules set the sign (docs/sign-rule.md: why), and, for each rule,
#: why it is kept when a later one disagrees (quoted in the conflict warning). The straight-leg
#: bound is last in the precedence but, as a veto, overrules any rule it contradicts on a
#: geometry of :data:`VETO_SOURCES`.
PRECEDENCE = (
    "swing-flexion",
    "progression",
    "gait-swing",
    "thigh-inclination",
    "seated-knee",
    "landing-flexion",
    "straight-leg",
)
KEPT_BECAUSE = {
    "swing-flexion": "it needs neither the walking direction nor the sensor placement "
    "(a backward walk reverses progression and gait-swing)",
    "progression": "it measures the walking direction directly (gait-swing infers it from "
    "the shank's rotation; the straight-leg bound depends on the sensor placement)",
    "gait-swing": "it does not depend on the sensor placement (the straight-leg bound does)",
    "thigh-inclination": "the knee flexing as the thigh approaches horizontal needs neither "
    "the walking direction nor the sensor placement nor a datum",
    "seated-knee": "the seated knee is ~90 deg more flexed than the standing one whatever the "
    "sensor placement",
    "landing-flexion": "a landing knee flexes whatever the sensor placement and the datum",
    "straight-leg": "it is the only decisive rule left",
}
#: the straight-leg bound vetoes a sign only on the geometries whose bias bound was measured to
#: hold (docs/sign-rule.md): the marker functional knee centre. On the accelerometer joint
#: position the straight-leg rule was decisive and wrong in 23 of 3,348 factorial estimates
#: (sit-to-stand with a disturbed field or a 6D heading), so there it votes but never vetoes.
VETO_SOURCES = ("marker-functional-centre",)


@dataclass(frozen=True)
class SignDecision:
    """Result of :func:`decide_flexion_sign` (all angles in degrees, in the *input* sign).

    sign : +1 or -1, the factor that makes flexion positive. statistic : "median" (the
    straight-leg rule), "midrange" (tie-breaker, see below) or "none" (undecidable).
    margin_deg : |value| of the deciding statistic. median_deg / midrange_deg : signed
    ``median`` and 5-95 % mid-range of ``wrap(theta - theta0)``. confident : margin_deg >=
    the threshold.
    """

    sign: int
    statistic: str
    margin_deg: float
    median_deg: float
    midrange_deg: float
    confident: bool


def decide_flexion_sign(
    theta_deg: np.ndarray, theta0_deg: float, min_margin_deg: float = MIN_SIGN_MARGIN_DEG
) -> SignDecision:
    """Straight-leg median statistic: ``s`` such that ``median wrap(s*theta - s*theta0) > 0``.

    Only the *last fallback* of :func:`analysis.core.flexion.knee_flexion` (used, flagged not
    confident, when no rule votes at all) and the source of the reported ``sign_median_deg`` /
    ``sign_midrange_deg``; its own ``confident`` flag ignores the placement bias of ``theta0``
    (up to :data:`MAX_SENSOR_BIAS_DEG` toward flexion), which exceeds the median flexion of
    level gait.

    ``d_k = wrap(theta_k - theta0)`` is the angle beyond the straight leg (either direction).
    The rule: ``s = sign(median d)``, margin ``|median d|``. Tie-breaker when that margin is
    below ``min_margin_deg``: the 5-95 % mid-range ``(P5(d) + P95(d)) / 2`` decides if *its*
    magnitude reaches ``min_margin_deg`` (the knee goes tens of degrees beyond straight on the
    flexion side and only a few on the extension side). Otherwise the median's sign is kept;
    ``confident`` is False when the median margin is small or when the median and the
    mid-range point to opposite sides.
    """
    d = wrap_deg(np.asarray(theta_deg, float) - theta0_deg)
    d = d[np.isfinite(d)]
    if d.size == 0 or not np.isfinite(theta0_deg):
        return SignDecision(1, "none", float("nan"), float("nan"), float("nan"), False)
    med = float(np.median(d))
    mid = float(0.5 * (np.percentile(d, 5) + np.percentile(d, 95)))
    if abs(med) >= min_margin_deg or abs(mid) < min_margin_deg:
        stat, value = "median", med
        confident = abs(med) >= min_margin_deg and med * mid >= 0
    else:
        stat, value = "midrange", mid
        confident = True
    return SignDecision(
        sign=1 if value >= 0 else -1,
        statistic=stat,
        margin_deg=abs(value),
        median_deg=med,
        midrange_deg=mid,
        confident=bool(confident),
    )


def weak_vote(evidence: Sequence[SignEvidence]) -> SignEvidence | None:
    """The first non-decisive vote whose margin reaches :data:`WEAK_FRACTION` of its rule's
    decisive threshold (:data:`DECISIVE_MARGIN`), or None: the not-confident fallback of
    :func:`decide_sign` when no rule is decisive."""
    for e in evidence:
        if e.vote != 0 and e.margin >= WEAK_FRACTION * DECISIVE_MARGIN.get(e.rule, np.inf):
            return e
    return None


#: |correlation| between two estimates of the same knee's flexion above which their signs
#: are compared (a correct pair correlates at 0.95-1.0 on the synthetic cohort and on real gait).
MIN_AGREEMENT_CORR = 0.5


def sign_agreement(corr: float, min_abs_corr: float = MIN_AGREEMENT_CORR) -> str:
    """Truth-free agreement of two estimators' flexion signs on the same samples.

    ``corr`` is the Pearson correlation of the two flexion series (e.g. marker-triad simulated
    IMU and measured IMU of one trial, section 3.3): "agree" when ``corr >= min_abs_corr``,
    "disagree" when ``corr <= -min_abs_corr``, "undetermined" otherwise (or NaN).
    """
    if not np.isfinite(corr) or abs(corr) < min_abs_corr:
        return "undetermined"
    return "agree" if corr > 0 else "disagree"


def combine_sign_evidence(
    evidence: Sequence[SignEvidence], veto: SignEvidence | None = None
) -> tuple[int, str, bool, list[str]]:
    """Combine rule verdicts: the first *decisive* rule in the given order decides, unless the
    straight-leg ``veto`` (a decisive straight-leg verdict on a trusted geometry) excludes its
    sign: then the sign is the veto's.

    Returns ``(sign, rule name, confident, warnings)``. ``confident`` is True only when a
    decisive rule exists and no other decisive rule votes against it; a disagreement is never
    silent: the warning names both rules, their numbers, and why the kept one is preferred
    (:data:`KEPT_BECAUSE`), and the result is not confident (an abstention). Without a decisive
    rule the sign is 1 with rule "" (the caller falls back) and confident False.
    """
    decisive = [e for e in evidence if e.decisive and e.vote != 0]
    if not decisive:
        return 1, "", False, []
    first = decisive[0]
    if veto is not None and veto.vote != first.vote:
        warns = [
            f"flexion sign conflict, sign not confident: {first.rule} ({first.detail}) puts the "
            f"knee beyond straight by more than the placement-bias bound; the straight-leg veto "
            f"({veto.detail}) overrules it"
        ]
        return veto.vote, veto.rule, False, warns
    against = [e for e in decisive[1:] if e.vote != first.vote]
    warns = [
        f"flexion sign conflict, sign not confident: {first.rule} ({first.detail}) and "
        f"{e.rule} ({e.detail}) disagree; {first.rule} kept because "
        f"{KEPT_BECAUSE.get(first.rule, 'it comes first in the precedence')}"
        for e in against
    ]
    return first.vote, first.rule, not against, warns


# --------------------------------------------------------------------------------------------
# the decision (the whole sign step of analysis.core.flexion.knee_flexion)
# --------------------------------------------------------------------------------------------
#: source name of the rules that use the shank gyroscope only (``sign_rule`` suffix).
GYRO_SOURCE = "gyroscope"
#: the rules that read no joint geometry (``sign_rule`` source: the gyroscope, or the motion)
_NO_GEOMETRY = {"swing-flexion", "gait-swing"}
_MOTION_RULES = {"thigh-inclination", "seated-knee", "landing-flexion"}


def _no_window(rule: str, unit: str, what: str, timeline: MotionTimeline) -> SignEvidence:
    """The abstention of a rule whose motion the recording lacks (it says which)."""
    return SignEvidence(rule, 0, False, 0.0, unit, f"no {what} window ({timeline.summary()})")


def _gait_evidence(theta_deg, axis_b, w_b, rate_hz, timeline) -> list[SignEvidence]:
    """swing-flexion on the walking, running and turn windows, gait-swing on the walking and
    running ones (each abstains without its windows, and says so)."""
    gait, stepping = timeline.mask(*GAIT_MOTIONS), timeline.mask(*SWING_MOTIONS)
    if not stepping.any():
        return [
            _no_window("swing-flexion", "deg", "walking, running or turn", timeline),
            _no_window("gait-swing", "ratio", "walking or running", timeline),
        ]
    swing = swing_flexion_evidence(theta_deg, w_b, axis_b, rate_hz, mask=stepping)
    if not gait.any():
        return [swing, _no_window("gait-swing", "ratio", "walking or running", timeline)]
    # and, sign-free, the fastest shank rotations come with a knee excursion (seated leg swings
    # and cycling, whose forward and backward speeds are the subject's choice, do not vote)
    excursion = swing.vote != 0 and swing.margin >= MIN_GAIT_EXCURSION_DEG
    return [swing, swing_sign_evidence(w_b, axis_b, rate_hz, gait=excursion, mask=gait)]


def _progression_evidence(axis_b_g, d_g_a, d_g_b, geometry, up_g, timeline) -> SignEvidence:
    """The progression rule of a marker recording, outside the windows of the motions that
    move the knee centre without walking (:data:`NOT_PROGRESSION`: rising, squatting, jumping;
    on every sample when there are no motion classes, a caller without a sample rate). The
    rule's own gate (a path of several segment scales, a consistent direction) finds the
    walking; the classes only take away what is certainly not walking."""
    keep = None if timeline is None else ~timeline.mask(*NOT_PROGRESSION)
    scale = float(np.linalg.norm(geometry.u_a) + np.linalg.norm(geometry.u_b))
    up, note = legs_vertical(d_g_a, d_g_b, geometry.u_a, geometry.u_b, up_g)
    p = progression_sign_evidence(axis_b_g, geometry.centre_path, scale, up_g=up, mask=keep)
    extra = "" if np.allclose(up, up_g) else f"; vertical: {note}"
    return SignEvidence(p.rule, p.vote, p.decisive, p.margin, p.unit, p.detail + extra)


@dataclass(frozen=True)
class SignThresholds:
    """The straight-leg rule's thresholds (:func:`analysis.core.sign.rules.
    straight_leg_bound_evidence`): ``max_sensor_bias_deg`` the placement bound of the
    straight-leg reference bias (the geometry estimator's :data:`GEOMETRY_ERROR_DEG` is added),
    ``min_sign_margin_deg`` the margin below which it is not decisive (docs/sign-rule.md)."""

    max_sensor_bias_deg: float = MAX_SENSOR_BIAS_DEG
    min_sign_margin_deg: float = MIN_SIGN_MARGIN_DEG


def collect_sign_evidence(
    segments: PairedSegments,
    theta_deg: np.ndarray,
    theta0_deg: float,
    axis_b: np.ndarray,
    axis_b_g: np.ndarray,
    timeline: MotionTimeline | None,
    *,
    thresholds: SignThresholds = SignThresholds(),
) -> list[SignEvidence]:
    """Every sign rule's verdict on the PCA-signed angle, in precedence order (:data:`PRECEDENCE`),
    each on the windows of ``timeline`` it is valid for (module docstring).

    ``segments`` (:class:`analysis.core.kinematics.segments.PairedSegments`): the gait rules
    and the task rules need its ``rate_hz`` and the motion ``timeline``
    (:func:`analysis.core.motion.classify.classify_motion` of the same samples); progression needs the
    knee-centre path of a marker ``geometry``; the straight-leg bound needs ``geometry`` (its
    bias bound is ``thresholds.max_sensor_bias_deg`` plus :data:`GEOMETRY_ERROR_DEG`). Rules
    whose inputs are missing are left out. Angles in degrees; ``axis_b`` (3,) the PCA axis in B
    and ``axis_b_g`` (N, 3) it in G per sample (``D_G_B a_B``); the gait rules read the shank
    gyroscope; the vertical of G for the progression rule is ``segments.up_g`` unless the legs
    overrule it (:func:`analysis.core.kinematics.vertical.legs_vertical`).
    """
    geometry, rate_hz, up_g = segments.geometry, segments.rate_hz, segments.up_g
    w_b, d_g_a, d_g_b = segments.gyro_shank_rad_s, segments.d_g_a, segments.d_g_b
    n = theta_deg.shape[0]
    gait, tasks = [], []
    if rate_hz is not None and timeline is not None:
        gait = _gait_evidence(theta_deg, axis_b, w_b, rate_hz, timeline)
        tasks = [
            thigh_inclination_sign_evidence(theta_deg, timeline),
            seated_knee_sign_evidence(theta_deg, timeline),
            landing_sign_evidence(theta_deg, timeline),
        ]
    ev = gait[:1]
    if geometry is not None and geometry.centre_path is not None:
        if np.shape(geometry.centre_path) != (n, 3):
            raise ValueError(
                f"geometry.centre_path must be ({n}, 3), got {np.shape(geometry.centre_path)}"
            )
        ev.append(_progression_evidence(axis_b_g, d_g_a, d_g_b, geometry, up_g, timeline))
    ev += gait[1:] + tasks
    if geometry is not None:
        bias = thresholds.max_sensor_bias_deg + GEOMETRY_ERROR_DEG
        ev.append(
            straight_leg_bound_evidence(
                theta_deg,
                theta0_deg,
                max_bias_deg=bias,
                min_margin_deg=thresholds.min_sign_margin_deg,
            )
        )
    return ev


def _veto(evidence: list[SignEvidence], geometry: SegmentGeometry | None) -> SignEvidence | None:
    """The straight-leg verdict that vetoes the other sign: decisive, on a trusted geometry."""
    if geometry is None or geometry.source not in VETO_SOURCES:
        return None
    return next((e for e in evidence if e.rule == "straight-leg" and e.decisive), None)


def _source(rule: str, geometry: SegmentGeometry | None) -> str:
    if rule in _NO_GEOMETRY:
        return GYRO_SOURCE
    if rule in _MOTION_RULES:
        return "motion"
    return geometry.source if geometry is not None else ""


def decide_sign(
    evidence: list[SignEvidence], fallback: SignDecision, geometry: SegmentGeometry | None
) -> tuple[int, str, bool, list[str], SignEvidence | None]:
    """The sign factor, ``sign_rule``, confidence, warnings and the deciding evidence.

    The first decisive rule decides unless the straight-leg veto excludes its sign
    (:func:`combine_sign_evidence`, conflicts flagged). Without
    a decisive rule: the first sub-threshold vote of at least half its rule's threshold
    (:func:`weak_vote`), ``"<rule>-weak:<source>"``; else the straight-leg median ``fallback``; else the PCA sign
    (``"none"``); all three never confident and always with a warning.
    """
    s_, rule, confident, warnings = combine_sign_evidence(evidence, _veto(evidence, geometry))
    deciding = next((e for e in evidence if e.decisive and e.rule == rule), None)
    if rule == "straight-leg" and confident and not _corroborated(evidence, geometry):
        confident = False
        warnings.append(
            "flexion sign not confident: only the straight-leg rule decided, on the "
            "accelerometer joint position, which heading errors and motions without gait can "
            "corrupt beyond its bias bound (docs/sign-rule.md); no other rule agreed"
        )
    if rule:
        return s_, f"{rule}:{_source(rule, geometry)}", confident, warnings, deciding
    listing = "; ".join(f"{e.rule}: {e.detail}" for e in evidence) or "no rule applicable"
    weak = weak_vote(evidence)
    if weak is not None:
        warnings.append(
            f"flexion sign uncertain: no decisive rule ({listing}); the sub-threshold "
            f"{weak.rule} vote ({weak.margin:.2f} {weak.unit}) used"
        )
        return weak.vote, f"{weak.rule}-weak:{_source(weak.rule, geometry)}", False, warnings, None
    if fallback.statistic in ("median", "midrange"):
        warnings.append(
            f"flexion sign uncertain: no decisive rule ({listing}); straight-leg "
            f"{fallback.statistic} {fallback.margin_deg:.1f} deg used (biased by up to "
            f"{MAX_SENSOR_BIAS_DEG:.0f} deg toward flexion by sensor placement)"
        )
        rule = f"straight-leg-{fallback.statistic}:{_source('straight-leg', geometry)}"
        return fallback.sign, rule, False, warnings, None
    if geometry is None:
        warnings.append("flexion sign not determined (no joint geometry, no gait): PCA sign kept")
    else:
        warnings.append("straight-leg reference undefined (sensor on the axis?): sign kept")
    return 1, "none", False, warnings, None


def _corroborated(evidence: list[SignEvidence], geometry: SegmentGeometry | None) -> bool:
    """Whether a straight-leg verdict may stand alone as confident: yes on the marker path
    (the functional knee centre of two rigid triads); on the accelerometer joint position only
    when another rule also votes the same way. Measured in the designed factorial study: in
    sit-to-stand with a disturbed room or a 6D heading 180 deg off, the accelerometer fit put
    the shank sensor 1-4 cm from the knee axis (true: ~15 cm) and the straight-leg rule was
    decisive and wrong."""
    if geometry is None or geometry.source != "accelerometer-joint-position":
        return True
    sl = next((e for e in evidence if e.rule == "straight-leg" and e.decisive), None)
    return any(e.vote == sl.vote for e in evidence if e.rule != "straight-leg" and e.vote != 0)


@dataclass(frozen=True)
class SignOutcome:
    """The flexion sign of one recording (:func:`flexion_sign`).

    factor : +1 or -1, applied to the PCA-signed angle and axes. rule : ``"<rule>:<source>"``
    of the deciding rule or a not-confident fallback (see :class:`analysis.core.flexion.
    FlexionResult`). confident : a decisive rule decided and no decisive rule disagreed.
    warnings : one line each. deciding : the deciding rule's evidence (None for a fallback).
    evidence : every rule's evidence, in precedence order. fallback : the straight-leg
    median statistic (:func:`decide_flexion_sign`).
    """

    factor: int
    rule: str
    confident: bool
    warnings: tuple[str, ...]
    deciding: SignEvidence | None
    evidence: tuple[SignEvidence, ...]
    fallback: SignDecision


def flexion_sign(
    segments: PairedSegments,
    theta_deg: np.ndarray,
    theta0_deg: float,
    axis_b: np.ndarray,
    axis_b_g: np.ndarray,
    timeline: MotionTimeline | None = None,
    *,
    thresholds: SignThresholds = SignThresholds(),
) -> SignOutcome:
    """The whole sign decision (module docstring; docs/sign-rule.md): every rule's evidence on
    the windows of its motion (:func:`collect_sign_evidence`), the straight-leg median fallback
    (:func:`decide_flexion_sign`) and their combination with the veto (:func:`decide_sign`).
    Inputs as in :func:`collect_sign_evidence`; ``theta_deg`` the PCA-signed eq.-3 angle and
    ``theta0_deg`` its straight-leg angle (NaN without geometry)."""
    evidence = collect_sign_evidence(
        segments, theta_deg, theta0_deg, axis_b, axis_b_g, timeline, thresholds=thresholds
    )
    fallback = decide_flexion_sign(theta_deg, theta0_deg, thresholds.min_sign_margin_deg)
    factor, rule, confident, warnings, deciding = decide_sign(evidence, fallback, segments.geometry)
    return SignOutcome(
        int(factor), rule, bool(confident), tuple(warnings), deciding, tuple(evidence), fallback
    )
