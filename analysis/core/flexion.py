"""Knee flexion from two IMUs: the auto-calibrating PCA method end to end (section 2).

:func:`knee_flexion` chains, one function per step:

1. :func:`analysis.core.axis.pca.pca_axes` - eq. 1 in frames A and B, the PCA axis in each and
   their sign alignment;
2. eqs. 2-3 and the z-x-y angle (:func:`analysis.core.axis.pca.flexion_from_axes`);
3. the straight-leg angle of the joint geometry (:mod:`analysis.core.kinematics.geometry`);
4. :func:`analysis.core.motion.classify.classify_motion` - the motion classes of the samples (sign-free);
5. :func:`analysis.core.sign.decide.flexion_sign` - the whole sign decision in one call: every
   truth-free rule on the windows of its motion, their combination, the straight-leg veto, the
   never-confident fallbacks and the warnings.

It is shared by measured IMUs (filtered orientation + gyroscope) and simulated IMUs from marker
triads (:mod:`analysis.core.sensors.simimu`). Performance: all per-sample products are stacked
matrix-vector products or BLAS products with constant vectors (:mod:`analysis.core.kinematics.linalg`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from analysis.core.axis.pca import (
    HELPER_SWITCH_DEG,
    PcaAxes,
    PcaThresholds,
    flexion_from_axes,
    pca_axes,
    segment_frame,
)
from analysis.core.kinematics.geometry import straight_leg_angle
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.motion.classify import (
    MotionTimeline,
    classify_motion,
    motion_inputs_from_orientations,
)
from analysis.core.sign.decide import SignEvidence, SignOutcome, SignThresholds, flexion_sign

__all__ = ["FlexionResult", "FlexionThresholds", "knee_flexion"]


@dataclass(frozen=True)
class FlexionThresholds:
    """The method's thresholds in one record (:func:`knee_flexion`): ``pca`` when the data
    cannot define an axis (:class:`analysis.core.axis.pca.PcaThresholds`), ``sign`` the
    straight-leg rule's (:class:`analysis.core.sign.decide.SignThresholds`), and
    ``helper_switch_deg`` eq. 2's degenerate-case switch (:func:`segment_frame`)."""

    pca: PcaThresholds = PcaThresholds()
    sign: SignThresholds = SignThresholds()
    helper_switch_deg: float = HELPER_SWITCH_DEG


@dataclass(frozen=True)
class FlexionResult:
    """Output of :func:`knee_flexion`.

    flexion_deg : (N,) knee flexion, degrees, positive in flexion (when the sign rule could
        decide), paper's datum (not re-zeroed); NaN where an input sample is NaN.
    axis_A, axis_B : (3,) unit knee axis in the thigh IMU frame A and shank IMU frame B,
        consistent in sign with each other and with ``flexion_deg`` (right-hand rule).
    quality : PC1 explained-variance ratio in the chosen ``frame``; quality_A / quality_B both.
    n_used : finite samples in the PCA. frame : "A" or "B" (the sign reference, see
        :func:`knee_flexion`).
    axis_agreement : median over samples of ``(D_A_B a_B) . a_A`` (1 for a perfect hinge).
    sign_rule : ``"<rule>:<source>"`` of the rule that decided (:data:`analysis.core.sign.decide.
        PRECEDENCE`: "swing-flexion:gyroscope", "progression:<geometry source>",
        "gait-swing:gyroscope", "straight-leg:<geometry source>"), or a not-confident fallback:
        ``"<rule>-weak:<source>"`` (a rule's sub-threshold vote), "straight-leg-median:<source>"
        / "straight-leg-midrange:<source>"; "none" when nothing could decide.
    sign_margin_deg : straight-leg statistic in degrees: the bias-bounded margin when that rule
        decided, otherwise the margin of :func:`analysis.core.sign.decide.decide_flexion_sign` (NaN without geometry).
    sign_confident : a decisive rule decided and no decisive rule disagreed.
    straight_leg_deg : theta0 in the output's sign and datum (NaN if no geometry).
    sign_median_deg, sign_midrange_deg : median and 5-95 % mid-range of
        ``wrap(theta_out - theta0_out)`` (output sign), see :func:`analysis.core.sign.decide.decide_flexion_sign`.
    helper_A, helper_B : eq.-2 helper vector used ("x" = the paper's [1,0,0], "y" = [0,1,0]).
    warnings : human-readable caveats (one line each).
    sign_margin : margin of the deciding rule in ``sign_margin_unit`` (NaN if none decisive).
    sign_evidence : every rule's :class:`SignEvidence`, in precedence order, votes relative to
        the PCA sign (before the flip).
    sign_factor : +1 or -1, the factor applied to the PCA sign (``flexion_deg = sign_factor *``
        the PCA-signed angle), so that ``vote * sign_factor`` is a rule's vote on the output.
    motion : the motion classes of the samples (:func:`analysis.core.motion.classify.classify_motion`),
        which the sign rules and the datum read; None without a sample rate.
    """

    flexion_deg: np.ndarray
    axis_A: np.ndarray
    axis_B: np.ndarray
    quality: float
    quality_A: float
    quality_B: float
    n_used: int
    frame: str
    axis_agreement: float
    sign_rule: str
    sign_margin_deg: float
    sign_confident: bool
    straight_leg_deg: float
    sign_median_deg: float
    sign_midrange_deg: float
    helper_A: str
    helper_B: str
    warnings: tuple[str, ...] = field(default_factory=tuple)
    sign_margin: float = float("nan")
    sign_margin_unit: str = ""
    sign_evidence: tuple[SignEvidence, ...] = field(default_factory=tuple)
    sign_factor: int = 1
    motion: MotionTimeline | None = None


def _result(theta, ax: PcaAxes, helpers, theta0, sign: SignOutcome, motion) -> FlexionResult:
    """Assemble :class:`FlexionResult` from the steps of :func:`knee_flexion` (sign applied)."""
    s_, rule, deciding, dec = sign.factor, sign.rule, sign.deciding, sign.fallback
    margin_deg = deciding.margin if rule.startswith("straight-leg:") else dec.margin_deg
    return FlexionResult(
        flexion_deg=s_ * theta,
        axis_A=s_ * ax.axis_a,
        axis_B=s_ * ax.axis_b,
        quality=ax.quality,
        quality_A=ax.est_a.quality,
        quality_B=ax.est_b.quality,
        n_used=ax.est_b.n_used,
        frame=ax.frame,
        axis_agreement=ax.agreement,
        sign_rule=rule,
        sign_margin_deg=margin_deg,
        sign_confident=sign.confident,
        straight_leg_deg=float(s_ * theta0) if np.isfinite(theta0) else float("nan"),
        sign_median_deg=s_ * dec.median_deg,
        sign_midrange_deg=s_ * dec.midrange_deg,
        helper_A=helpers[0],
        helper_B=helpers[1],
        warnings=sign.warnings,
        sign_margin=deciding.margin if deciding is not None else float("nan"),
        sign_margin_unit=deciding.unit if deciding is not None else "",
        sign_evidence=sign.evidence,
        sign_factor=int(s_),
        motion=motion,
    )


def knee_flexion(
    segments: PairedSegments,
    *,
    frame: str = "B",
    thresholds: FlexionThresholds = FlexionThresholds(),
) -> FlexionResult:
    """Knee flexion/extension from two IMUs with the auto-calibrating PCA method (section 2).

    Steps (module docstring): :func:`pca_axes`; eqs. 2-3 and the z-x-y angle; the flexion
    sign from the truth-free rules (:func:`analysis.core.sign.decide.flexion_sign`,
    ``docs/sign-rule.md``).

    Parameters
    ----------
    segments : :class:`analysis.core.kinematics.segments.PairedSegments`, the two sensors on
        one clock (build it with ``PairedSegments.from_quaternions(q_thigh_wxyz, q_shank_wxyz,
        gyro_thigh_rad_s, gyro_shank_rad_s, ...)``): the orientations IMU frame (A / B) ->
        common global frame G, the body-frame angular velocities (rad/s); its ``geometry``
        (knee-centre -> sensor vectors and, from markers, the knee-centre path; None leaves only
        the gait rules) for the straight-leg and progression rules; its ``up_g``, the vertical
        of G (the motion classes; the progression rule); its ``rate_hz``, needed by the motion
        classes and the rules that read them (gait, tasks), which are left out when it is None;
        its specific forces (or None), the motion classes' impacts and free fall (jumps).
    frame : "B" (paper) or "A": the frame whose PCA axis is the sign reference and whose
        quality is reported as ``quality``.
    thresholds : :class:`FlexionThresholds` (the AxisError thresholds of :func:`estimate_axis`,
        the straight-leg rule's margin and placement bound, eq. 2's helper switch).

    Returns
    -------
    :class:`FlexionResult` (one output sample per input sample; NaN where not computable).

    Raises
    ------
    analysis.errors.AxisError : the data cannot define an axis.
    ValueError : an unknown ``frame`` (inconsistent shapes: when ``segments`` is built).
    """
    if frame not in ("A", "B"):
        raise ValueError(f"frame must be 'A' or 'B', got {frame!r}")
    seg = segments
    d_g_a, d_g_b = seg.d_g_a, seg.d_g_b
    ax = pca_axes(
        d_g_a, d_g_b, seg.gyro_thigh_rad_s, seg.gyro_shank_rad_s, frame, thresholds=thresholds.pca
    )
    switch = thresholds.helper_switch_deg
    theta, d_a_s1, d_b_s2 = flexion_from_axes(
        d_g_a, d_g_b, ax.axis_a, ax.axis_b, helper_switch_deg=switch
    )
    _, helper_a = segment_frame(ax.axis_a, helper_switch_deg=switch)
    _, helper_b = segment_frame(ax.axis_b, helper_switch_deg=switch)
    geometry = seg.geometry
    theta0 = straight_leg_angle(geometry, d_a_s1, d_b_s2) if geometry is not None else np.nan
    motion = None
    if seg.rate_hz is not None:
        inputs = motion_inputs_from_orientations(seg, ax.axis_a, ax.axis_b, theta)
        motion = classify_motion(inputs, seg.rate_hz)
    sign = flexion_sign(
        seg, theta, theta0, ax.axis_b, ax.axis_b_g, motion, thresholds=thresholds.sign
    )
    return _result(theta, ax, (helper_a, helper_b), theta0, sign, motion)
