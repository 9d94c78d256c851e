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
    MIN_QUALITY,
    MIN_RMS_SPEED_RAD_S,
    MIN_SAMPLES,
    PcaAxes,
    flexion_from_axes,
    pca_axes,
    segment_frame,
)
from analysis.core.kinematics.geometry import SegmentGeometry, straight_leg_angle
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.core.motion.classify import (
    MotionTimeline,
    classify_motion,
    motion_inputs_from_orientations,
)
from analysis.core.sign.decide import (
    MAX_SENSOR_BIAS_DEG,
    MIN_SIGN_MARGIN_DEG,
    SignEvidence,
    SignOutcome,
    flexion_sign,
)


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


def _result(theta, ax: PcaAxes, frame, helpers, theta0, sign: SignOutcome, motion) -> FlexionResult:
    """Assemble :class:`FlexionResult` from the steps of :func:`knee_flexion` (sign applied)."""
    s_, rule, deciding, dec = sign.factor, sign.rule, sign.deciding, sign.fallback
    margin_deg = deciding.margin if rule.startswith("straight-leg:") else dec.margin_deg
    return FlexionResult(
        flexion_deg=s_ * theta,
        axis_A=s_ * ax.axis_a,
        axis_B=s_ * ax.axis_b,
        quality=ax.est_b.quality if frame == "B" else ax.est_a.quality,
        quality_A=ax.est_a.quality,
        quality_B=ax.est_b.quality,
        n_used=ax.est_b.n_used,
        frame=frame,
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


def _as_inputs(q_thigh_wxyz, q_shank_wxyz, gyro_thigh_rad_s, gyro_shank_rad_s, d_g_a, d_g_b):
    """Shape checks of :func:`knee_flexion`; returns (d_g_a, d_g_b, w_a, w_b) as arrays."""
    q_a = np.atleast_2d(np.asarray(q_thigh_wxyz, float))
    q_b = np.atleast_2d(np.asarray(q_shank_wxyz, float))
    w_a = np.atleast_2d(np.asarray(gyro_thigh_rad_s, float))
    w_b = np.atleast_2d(np.asarray(gyro_shank_rad_s, float))
    n = q_a.shape[0]
    if q_a.shape != (n, 4) or q_b.shape != (n, 4) or w_a.shape != (n, 3) or w_b.shape != (n, 3):
        raise ValueError(
            "shapes must be (N,4),(N,4),(N,3),(N,3); got "
            f"{q_a.shape}, {q_b.shape}, {w_a.shape}, {w_b.shape}"
        )
    d_g_a = quat_wxyz_to_matrix(q_a) if d_g_a is None else np.asarray(d_g_a, float)
    d_g_b = quat_wxyz_to_matrix(q_b) if d_g_b is None else np.asarray(d_g_b, float)
    if d_g_a.shape != (n, 3, 3) or d_g_b.shape != (n, 3, 3):
        raise ValueError(f"d_g_a/d_g_b must be ({n}, 3, 3); got {d_g_a.shape}, {d_g_b.shape}")
    return d_g_a, d_g_b, w_a, w_b


def knee_flexion(
    q_thigh_wxyz: np.ndarray,
    q_shank_wxyz: np.ndarray,
    gyro_thigh_rad_s: np.ndarray,
    gyro_shank_rad_s: np.ndarray,
    *,
    frame: str = "B",
    geometry: SegmentGeometry | None = None,
    min_samples: int = MIN_SAMPLES,
    min_rms_speed_rad_s: float = MIN_RMS_SPEED_RAD_S,
    min_quality: float = MIN_QUALITY,
    min_sign_margin_deg: float = MIN_SIGN_MARGIN_DEG,
    helper_switch_deg: float = HELPER_SWITCH_DEG,
    d_g_a: np.ndarray | None = None,
    d_g_b: np.ndarray | None = None,
    max_sensor_bias_deg: float = MAX_SENSOR_BIAS_DEG,
    up_g: np.ndarray = (0.0, 0.0, 1.0),
    rate_hz: float | None = None,
    acc_thigh_m_s2: np.ndarray | None = None,
    acc_shank_m_s2: np.ndarray | None = None,
) -> FlexionResult:
    """Knee flexion/extension from two IMUs with the auto-calibrating PCA method (section 2).

    Steps (module docstring): :func:`pca_axes`; eqs. 2-3 and the z-x-y angle; the flexion
    sign from the truth-free rules (:func:`analysis.core.sign.decide.flexion_sign`,
    ``docs/sign-rule.md``).

    Parameters
    ----------
    q_thigh_wxyz, q_shank_wxyz : (N, 4) scalar-first quaternions, IMU frame (A / B) -> common
        global frame G (Z up).
    gyro_thigh_rad_s, gyro_shank_rad_s : (N, 3) body-frame angular velocity, rad/s.
    frame : "B" (paper) or "A": the frame whose PCA axis is the sign reference and whose
        quality is reported as ``quality``.
    geometry : knee-centre -> sensor vectors (and, from markers, the knee-centre path) for the
        straight-leg and progression rules (:func:`geometry_from_poses` or
        :func:`geometry_from_accelerometers`); None leaves only the gait rules.
    min_samples, min_rms_speed_rad_s, min_quality : AxisError thresholds (:func:`estimate_axis`).
    min_sign_margin_deg : straight-leg margins below this are not decisive.
    helper_switch_deg : eq.-2 degenerate-case switch (:func:`segment_frame`).
    d_g_a, d_g_b : optional precomputed ``quat_wxyz_to_matrix(q_*)`` (N, 3, 3), to avoid
        converting twice when the caller already has them (the quaternions are then unused
        except for their shape check).
    max_sensor_bias_deg : placement bound of the straight-leg reference bias
        (:func:`straight_leg_bound_evidence`; the geometry estimator's error is added).
    up_g : the vertical of G (the motion classes; the progression rule).
    rate_hz : sample rate, Hz, of the (evenly sampled) series; needed by the motion classes
        and the rules that read them (gait, tasks), which are left out when it is None.
    acc_thigh_m_s2, acc_shank_m_s2 : (N, 3) body-frame specific force, or None: the motion
        classes' impacts and free fall (jumps).

    Returns
    -------
    :class:`FlexionResult` (one output sample per input sample; NaN where not computable).

    Raises
    ------
    analysis.errors.AxisError : the data cannot define an axis.
    ValueError : inconsistent array shapes or an unknown ``frame``.
    """
    if frame not in ("A", "B"):
        raise ValueError(f"frame must be 'A' or 'B', got {frame!r}")
    d_g_a, d_g_b, w_a, w_b = _as_inputs(
        q_thigh_wxyz, q_shank_wxyz, gyro_thigh_rad_s, gyro_shank_rad_s, d_g_a, d_g_b
    )
    ax = pca_axes(
        d_g_a,
        d_g_b,
        w_a,
        w_b,
        frame,
        min_samples=min_samples,
        min_rms_speed_rad_s=min_rms_speed_rad_s,
        min_quality=min_quality,
    )
    theta, d_a_s1, d_b_s2 = flexion_from_axes(
        d_g_a, d_g_b, ax.axis_a, ax.axis_b, helper_switch_deg=helper_switch_deg
    )
    _, helper_a = segment_frame(ax.axis_a, helper_switch_deg=helper_switch_deg)
    _, helper_b = segment_frame(ax.axis_b, helper_switch_deg=helper_switch_deg)
    theta0 = straight_leg_angle(geometry, d_a_s1, d_b_s2) if geometry is not None else np.nan
    motion = None
    if rate_hz is not None:
        inputs = motion_inputs_from_orientations(
            d_g_a, d_g_b, w_a, w_b, ax.axis_a, ax.axis_b, theta, up_g=up_g,
            acc_a_m_s2=acc_thigh_m_s2, acc_b_m_s2=acc_shank_m_s2,
            u_a=None if geometry is None else geometry.u_a,
            u_b=None if geometry is None else geometry.u_b,
        )  # fmt: skip
        motion = classify_motion(inputs, rate_hz)
    sign = flexion_sign(
        theta, ax.axis_b, ax.axis_b_g, w_b, d_g_a, d_g_b, theta0, geometry, rate_hz, motion,
        max_sensor_bias_deg=max_sensor_bias_deg, min_sign_margin_deg=min_sign_margin_deg,
        up_g=up_g,
    )  # fmt: skip
    return _result(theta, ax, frame, (helper_a, helper_b), theta0, sign, motion)
