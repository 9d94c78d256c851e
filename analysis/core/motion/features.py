"""The features of the motion classes (:mod:`analysis.core.motion.classify`), one function each.

All sign-free (the classes are computed before the flexion sign and the datum), vectorised,
on what both paths have (:class:`MotionInputs`): the swing strides of gait
(:func:`gait_strides`: the shank's fastest rotations about the knee axis, Aminian et al. 2002,
Salarian et al. 2004), the segments' inclination from vertical (:func:`segment_long_axes`,
:func:`inclination_deg`), the posture passages between seated and upright dwells
(:func:`posture_passages`), stillness (:func:`stillness`), the free fall of a jump's flight
(:func:`flights`) and the heading rate of turns (:func:`heading_rate_deg_s`, :func:`turns`).
Each threshold is a named constant with its source (docs/motion.md has the margins).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d
from scipy.signal import find_peaks

from analysis.core.kinematics.filtering import LowpassedPair, lowpass, lowpassed_pair
from analysis.core.kinematics.linalg import row_norms
from analysis.core.kinematics.vertical import (
    G_M_S2,
    QUIET_MAX_ACC_DEV_M_S2,
    QUIET_MAX_GYRO_RAD_S,
    QUIET_WINDOW_S,
)

__all__ = [
    "LABELS",
    "CODE",
    "SWING_LOWPASS_HZ",
    "MIN_SWING_PEAK_RAD_S",
    "MIN_SWING_SKEW",
    "POSTURE_LOWPASS_HZ",
    "HEADING_LOWPASS_HZ",
    "ACC_LOWPASS_HZ",
    "SWING_MIN_SEPARATION_S",
    "SWING_LOCAL_FRACTION",
    "SWING_LOCAL_S",
    "STRIDE_S",
    "GAIT_MIN_KNEE_RANGE_DEG",
    "GAIT_MIN_STRIDES",
    "RUN_MIN_CADENCE_SPM",
    "REFINE_MIN_STRIDES",
    "REFINE_MIN_STANDING_S",
    "KNEE_AXIS_MAX_TILT_DEG",
    "UPRIGHT_MAX_DEG",
    "SEATED_MIN_DEG",
    "SHANK_UPRIGHT_MAX_DEG",
    "SIT_MIN_S",
    "SIT_MIN_STILL_S",
    "UPRIGHT_MIN_S",
    "STS_MIN_THIGH_CHANGE_DEG",
    "MAX_PASSAGE_S",
    "SQUAT_MIN_KNEE_RANGE_DEG",
    "SQUAT_MIN_THIGH_DEG",
    "MOVING_DEG_S",
    "MOVING_BRIDGE_S",
    "STANDING_MAX_GYRO_RAD_S",
    "STANDING_MAX_KNEE_RANGE_DEG",
    "FREE_FALL_MAX_M_S2",
    "FLIGHT_MIN_S",
    "FLIGHT_MAX_S",
    "JUMP_MARGIN_S",
    "TURN_MIN_DEG",
    "TURN_MIN_RATE_DEG_S",
    "MotionInputs",
    "lowpass",
    "win_samples",
    "true_runs",
    "label_runs",
    "unit",
    "unwrapped",
    "moving_range",
    "moving_rms",
    "segment_long_axes",
    "inclination_deg",
    "mean_vertical_axes",
    "sagittal_pitch_deg",
    "swing_rate",
    "gait_strides",
    "gait_labels",
    "posture_passages",
    "stillness",
    "force_magnitudes",
    "lowpassed_gyros",
    "flights",
    "jump_mask",
    "heading_rate_deg_s",
    "turns",
]

#: the motion classes; a sample's code is its index here ("unknown" = 0)
LABELS = (
    "unknown",
    "quiet-standing",
    "standing",
    "sitting",
    "walking",
    "running",
    "sit-to-stand",
    "stand-to-sit",
    "squat",
    "jump",
    "turn",
)
CODE = {name: i for i, name in enumerate(LABELS)}

# ----------------------------------------------------------------------- the shank's swing
#: low-pass (Hz, zero phase) of the shank rate used by the gait features and the gait sign
#: rules: keeps the swing (< 5 Hz content in walking and running), removes strap vibration and
#: heel-strike soft-tissue ringing (10-25 Hz)
SWING_LOWPASS_HZ = 6.0
#: the shank's fastest rotation about the knee axis in gait reaches this (rad/s; mid swing
#: 3.5-8 rad/s even in slow gait; squats and sit-to-stand stay around 1 rad/s)
MIN_SWING_PEAK_RAD_S = 2.0
#: gait's shank rate is asymmetric: the cubic asymmetry sum(y^3)/sum(|y|^3) over a stride (a fast
#: forward swing, a slow stance) reaches this in magnitude (gait: 0.4-0.75 on the synthetic
#: cohort and real walking; a symmetric oscillation, cycling or a seated leg swing, gives 0)
MIN_SWING_SKEW = 0.2

# ------------------------------------------------------------------------------- filters
#: low-pass (Hz) of the segment inclinations: posture changes (a 0.8-s rise has its energy
#: below ~1.5 Hz); removes the stride's and the soft tissue's faster wobble
POSTURE_LOWPASS_HZ = 2.0
#: low-pass (Hz) of the heading rate (zero phase, 2nd order each way): the hip's axial
#: rotation puts the stride frequency (0.8-1.2 Hz in walking, Perry & Burnfield 2010) into the
#: thigh's yaw rate, kept to 0.38 of it at 0.9 Hz and 0.16 at 1.2 Hz; a 180-deg turn in 1.5-3 s
#: is mostly below it (0.5 Hz instead widened the cohort's turns by ~0.5 s at each end)
HEADING_LOWPASS_HZ = 0.8
#: low-pass (Hz) of the specific-force magnitude for stillness and free fall (a triad's
#: twice-differentiated marker noise is mostly above it)
ACC_LOWPASS_HZ = 5.0

# ---------------------------------------------------------------------------------- gait
#: swing peaks at least this far apart (s): the shortest stride, a ~9 m/s sprint's, is about
#: 0.45 s (about 4-4.5 steps/s at top speed, Weyand et al. 2000, J Appl Physiol 89:1991)
SWING_MIN_SEPARATION_S = 0.3
#: a swing peak is at least this fraction of the largest within +-SWING_LOCAL_S (the mid-swing
#: peak of each stride, not the stance-phase bumps of running, ~0.25 of it; engineering)
SWING_LOCAL_FRACTION = 0.6
SWING_LOCAL_S = 1.0
#: stride times accepted (s): 0.35 (sprint margin) to 2.0 (slow gait, ~60 steps/min)
STRIDE_S = (0.35, 2.0)
#: knee excursion over a stride (deg): ~60 in walking (Perry & Burnfield 2010), more in
#: running; half of a slow gait's ~45-50 as the margin (engineering)
GAIT_MIN_KNEE_RANGE_DEG = 25.0
#: a gait bout has at least this many consecutive strides (one: two swing peaks; the real
#: marker walks of the compendium's test data have complete stretches of only 2.0-2.4 s)
GAIT_MIN_STRIDES = 1
#: a lone swing (a swing peak with no neighbour a stride away: a walk of one stride, 1-2 s,
#: as the real short walks of docs/motion.md) is gait when, over LONE_SWING_S = (before,
#: after) it, the rate's cubic asymmetry reaches MIN_SWING_SKEW, the knee's excursion
#: GAIT_MIN_KNEE_RANGE_DEG and the thigh stays upright (UPRIGHT_MAX_DEG: a rise from a chair
#: swings the shank fast too, with the thigh horizontal); it is labelled walking there. The
#: mid-swing peak comes ~80 % into a ~1.1-s stride (Perry & Burnfield 2010): the window is a
#: stride each way (the stance and swing before it; the swing's end, the stance through the
#: other leg's swing and the next push-off after it), stopped short at quiet samples (a walk
#: that starts or ends in standing). Its cadence is unknown: it is running only by the
#: swing itself (LONE_RUN_MIN_RATE_RAD_S below).
LONE_SWING_S = (1.1, 1.1)
#: a lone swing is a running swing, whatever its window's asymmetry, when its peak rate
#: reaches LONE_RUN_MIN_RATE_RAD_S and the knee's excursion over its window
#: LONE_RUN_MIN_KNEE_RANGE_DEG, with the thigh's median inclination there below
#: SEATED_MIN_DEG (upright). A lab's overground run or sprint crosses the capture volume in
#: 1-2 s, one or two swings per leg: a lone swing, whose cadence is unknown. The knee flexes
#: 90-130 deg in a running swing and ~60-65 in a walking one (Novacheck 1998, Gait Posture
#: 7:77; Perry & Burnfield 2010); the shank's mid-swing rate is ~5-7 rad/s in walking
#: (Aminian et al. 2002) and twice that running. The real short walks' lone swings: 6.3-7.6
#: rad/s, 63-77 deg; the real 5 m/s run's swings: 11.5-12.5 rad/s, 120-130 deg; the real drop
#: jumps' and rises' peaks 2.1-6.6 rad/s (docs/motion.md, "Lone running swings"). Both
#: bounds between them (engineering). The window's asymmetry is not asked: around one
#: running swing it is 0.07-0.47 on the real run (the backswing is fast too), and it is there
#: to tell gait from symmetric pedalling, which neither bound nor the upright thigh lets in.
LONE_RUN_MIN_RATE_RAD_S = 9.0
LONE_RUN_MIN_KNEE_RANGE_DEG = 90.0
#: cadence (steps/min) at or above which a stride is running: walking 100-130 (Perry &
#: Burnfield 2010), distance running usually 150-200 and sprinting higher (Novacheck 1998,
#: Gait Posture 7:77, reviews running); 145 is between them (engineering: fast walking reaches
#: ~140, slow jogging ~150)
RUN_MIN_CADENCE_SPM = 145.0
#: gait strides needed to re-estimate the long axes from the mean vertical in gait
REFINE_MIN_STRIDES = 4
#: quiet upright standing (s) needed to re-estimate the long axes from its mean vertical
REFINE_MIN_STANDING_S = 1.0
#: slow seated samples (s, in all) needed to re-estimate the thigh's long axis as the
#: horizontal perpendicular to the knee axis (:func:`seated_thigh_axis`)
REFINE_MIN_SEATED_S = 0.5
#: the knee's flexion axis is mediolateral, horizontal in standing, sitting and gait (within
#: the thigh's ~10 deg of ab-/adduction); a median tilt above this (deg) says the axis or the
#: vertical is wrong (a side-lying subject, a wrong frame), and the postures are left unknown
KNEE_AXIS_MAX_TILT_DEG = 30.0

# ------------------------------------------------------------------------------- posture
#: thigh inclination (deg) at or below which the thigh is upright (standing, walking) and at
#: or above which it is seated (~90 deg on a chair, Schenkman et al. 1990; Janssen et al.
#: 2002), with the long axis' placement bias (up to ~30 deg toward the other zone) in between
UPRIGHT_MAX_DEG = 35.0
SEATED_MIN_DEG = 55.0
#: at rest, standing or seated on a chair (knee 90-110 deg), the shank is within ~30 deg of
#: vertical (Schenkman et al. 1990; the real sit-to-stand trials, docs/motion.md): a joint
#: geometry whose shank long axis is more than this (deg) from the mean vertical of the
#: slow samples is wrong (an accelerometer joint centre a few cm from the sensor, found
#: from too little rotation), and that mean vertical is the shank's long axis instead. 30 deg:
#: right geometries lay within 23 deg of that vertical (the real trials' marker functional
#: centres with four cluster triads per leg, the synthetic motions on both paths), while the
#: accelerometer joint centres of the real sit-to-stand and squat trials that were 20-125 deg
#: off lay 31-149 deg from it (docs/motion.md, "Other cluster triads"); 60 let 31-36 through
SHANK_REST_MAX_DEG = 30.0
#: ... and with at least this much rest (s, slow samples in all; as REFINE_MIN_SEATED_S) the
#: mean vertical is the shank's long axis whatever the geometry: it is within the rest
#: postures' shank inclination of it (standing 0-5 deg, seated on a chair 14-20 on the real
#: trials), while an accelerometer joint centre that lay 29 deg from it on a real
#: sit-to-stand resampled to 60 Hz (33 deg at 100 Hz) failed the seated test, and one with
#: sensor noise was classed a squat (bench/realdata_robustness.py, docs/motion.md)
SHANK_REST_MIN_S = 0.5
#: a seated dwell has the shank within this (deg) of vertical (median): on a chair the feet
#: are under or just in front of the knees (the real trials' seated shank: 14-20 deg, the
#: synthetic cohort's 3 deg), while a deep squat's bottom tilts it forward as the knees travel
#: over the toes (the synthetic 120-deg squat: 34 deg)
SEATED_MAX_SHANK_DEG = 30.0
#: shank inclination (deg) at or below which the shank is upright (standing)
SHANK_UPRIGHT_MAX_DEG = 45.0
#: a seated dwell lasts at least SIT_MIN_S (s; SIT_MIN_EDGE_S where it touches the start or
#: the end of the recording, a dwell cut short) with the thigh turning slower than
#: SIT_STILL_DEG_S for at least SIT_MIN_STILL_S of it in all: the thigh rests on the seat
#: while the trunk leans and the knee moves; a squat's bottom is the thigh's turning point. On
#: the real sit-to-stand trials (docs/motion.md) seated dwells last 0.9-2.1 s, 0.3-1.4 s of it
#: slow; the real squats' bottoms pass the seated zone in 0.1-0.7 s, under 0.1 s of it slow
SIT_MIN_S = 0.9
SIT_MIN_EDGE_S = 0.5
SIT_STILL_DEG_S = 10.0
SIT_MIN_STILL_S = 0.25
#: an upright dwell lasts at least this (s), so that a rhythm through the zones (cycling) has no
#: dwells
UPRIGHT_MIN_S = 0.5
#: a sit-to-stand / stand-to-sit changes the thigh inclination by at least this (deg): ~80-90
#: from a chair (engineering margin)
STS_MIN_THIGH_CHANGE_DEG = 45.0
#: a posture passage longer than this (s) is not one transition or squat
MAX_PASSAGE_S = 8.0
#: a squat's knee excursion (deg): squats to 90-120 deg (engineering margin: 40)
SQUAT_MIN_KNEE_RANGE_DEG = 40.0
#: and turns the thigh by at least this from upright (deg): ~60 at a 90-deg squat (the
#: synthetic squats, thigh = knee + shank pitch); gait swings it ~20 each way (Perry &
#: Burnfield 2010); 30 is between (engineering)
SQUAT_MIN_THIGH_DEG = 30.0
#: the thigh or the knee turning at least this fast (deg/s, low-passed at POSTURE_LOWPASS_HZ)
#: is "moving": the edges of a transition or a squat (quiet-stance sway is < 1 deg/s)
MOVING_DEG_S = 10.0
#: a passage reaches at most this far (s) into an upright dwell: once the thigh is upright
#: the subject stands, though the knee and thigh still settle (the real trials' standing,
#: knees below 30 deg and the hip below 45, begins within ~0.2 s of it; docs/motion.md)
UPRIGHT_EXTEND_S = 0.2
#: a squat between two upright dwells ends where the legs rest for this long (s)
UPRIGHT_MIN_REST_S = 0.15
#: pauses shorter than this (s) inside a movement are bridged (the momentary stop of the
#: thigh at seat-off, engineering)
MOVING_BRIDGE_S = 0.3

# ----------------------------------------------------------------------------- stillness
#: relaxed standing: RMS angular rate below this (rad/s, each segment) and a knee excursion
#: below STANDING_MAX_KNEE_RANGE_DEG over QUIET_WINDOW_S (weight shifts, not steps; the real
#: squats stand 1.1-1.3 s between squats, docs/motion.md; engineering values)
STANDING_MAX_GYRO_RAD_S = 1.0
STANDING_MAX_KNEE_RANGE_DEG = 10.0

# --------------------------------------------------------------------------------- jumps
#: free fall: both specific forces below this (m/s^2; 0.5 g: the segments' own rotation in
#: flight adds ~0.2-0.4 g at sensors 0.2-0.6 m from the hip, engineering margin)
FREE_FALL_MAX_M_S2 = 0.5 * G_M_S2
#: a flight lasts at least this (s): a 3-cm jump (t = 2 sqrt(2h/g)); running flights are
#: shorter (~0.1-0.13 s, Weyand et al. 2000) and the swinging leg is not in free fall
FLIGHT_MIN_S = 0.15
#: a longer free fall is not a jump (a fall, a thrown sensor)
FLIGHT_MAX_S = 1.2
#: a jump window reaches back from take-off / on from landing at most this far (s), to where
#: both segments are still (countermovement 0.5-0.9 s, Bobbert et al. 1996, MSSE 28:1402)
JUMP_MARGIN_S = 1.5

# --------------------------------------------------------------------------------- turns
#: a turn adds up to at least this heading change (deg): the usual minimum of turn detection
#: (El-Gohary et al. 2014, Sensors 14:356)
TURN_MIN_DEG = 45.0
#: the heading rate of a turn's samples (deg/s): clinical 180-deg turns take 2-3 s (60-90 deg/s
#: on average, Salarian et al. 2010, IEEE TNSRE 18:303); 30 deg/s is an engineering margin
#: above the low-passed stride oscillation of the thigh's yaw rate
TURN_MIN_RATE_DEG_S = 30.0


# ------------------------------------------------------------------------------ records
@dataclass(frozen=True)
class MotionInputs:
    """What both paths have, before the sign and the datum (module docstring).

    gyro_a_rad_s, gyro_b_rad_s : (N, 3) thigh (A) and shank (B) angular velocity, body frame.
    up_a, up_b : (N, 3) unit upward vertical in each sensor frame (marker path: the lab
        vertical through the triad orientation; IMU path: the orientation's Earth Z).
    axis_a, axis_b : (3,) knee axis in A and B (any sign: only sign-free features use it).
    theta_deg : (N,) eq.-3 angle, any sign and datum (only its excursions and rates are used).
    acc_a_m_s2, acc_b_m_s2 : (N, 3) specific force, body frame, or None (no jumps then).
    u_a, u_b : (3,) knee centre -> sensor vectors (any length unit), or None.
    gyro_lowpassed : ``gyro_a_rad_s`` and ``gyro_b_rad_s`` low-passed already by the caller
        (:class:`analysis.core.kinematics.filtering.LowpassedPair`), reused when it is the
        features' :data:`SWING_LOWPASS_HZ` low-pass, or None.
    NaN samples are allowed (they are "unknown").
    """

    gyro_a_rad_s: np.ndarray
    gyro_b_rad_s: np.ndarray
    up_a: np.ndarray
    up_b: np.ndarray
    axis_a: np.ndarray
    axis_b: np.ndarray
    theta_deg: np.ndarray
    acc_a_m_s2: np.ndarray | None = None
    acc_b_m_s2: np.ndarray | None = None
    u_a: np.ndarray | None = None
    u_b: np.ndarray | None = None
    gyro_lowpassed: LowpassedPair | None = None

    def __post_init__(self):
        n = np.shape(self.theta_deg)[0] if np.ndim(self.theta_deg) == 1 else -1
        lp = self.gyro_lowpassed
        if lp is not None and (np.shape(lp.thigh) != (n, 3) or np.shape(lp.shank) != (n, 3)):
            raise ValueError(f"MotionInputs.gyro_lowpassed: not two ({n}, 3) series")
        rows = ("gyro_a_rad_s", "gyro_b_rad_s", "up_a", "up_b", "acc_a_m_s2", "acc_b_m_s2")
        for name in rows:
            v = getattr(self, name)
            if v is not None and np.shape(v) != (n, 3):
                raise ValueError(f"MotionInputs.{name}: shape {np.shape(v)}, expected ({n}, 3)")
        for name in ("axis_a", "axis_b", "u_a", "u_b"):
            v = getattr(self, name)
            if v is not None and np.shape(v) != (3,):
                raise ValueError(f"MotionInputs.{name}: shape {np.shape(v)}, expected (3,)")
        if (self.acc_a_m_s2 is None) != (self.acc_b_m_s2 is None):
            raise ValueError("MotionInputs: give both specific forces or neither")

    @property
    def n(self) -> int:
        """Number of samples N."""
        return int(np.shape(self.theta_deg)[0])


# ------------------------------------------------------------------------------ helpers
def win_samples(seconds: float, rate_hz: float) -> int:
    return max(1, int(round(seconds * rate_hz)))


def true_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and (exclusive) ends of the True runs of a boolean array."""
    d = np.diff(np.concatenate([[0], np.asarray(mask, np.int8), [0]]))
    return np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]


def label_runs(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and exclusive ends of the runs of equal values of an integer array."""
    if codes.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    cut = np.nonzero(np.diff(codes) != 0)[0] + 1
    return np.concatenate([[0], cut]), np.concatenate([cut, [codes.size]])


def unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / row_norms(v, keepdims=True)


def unwrapped(theta_deg: np.ndarray) -> np.ndarray:
    """The angle unwrapped over its finite samples (period 360 deg), NaN kept."""
    x = np.asarray(theta_deg, float).copy()
    ok = np.isfinite(x)
    if ok.any():
        x[ok] = np.unwrap(x[ok], period=360.0)
    return x


def moving_range(x: np.ndarray, win: int) -> np.ndarray:
    """Centred moving max - min over ``win`` samples (NaN treated as the neighbours' range)."""
    ok = np.isfinite(x)
    hi = maximum_filter1d(np.where(ok, x, -np.inf), win, mode="nearest")
    lo = minimum_filter1d(np.where(ok, x, np.inf), win, mode="nearest")
    return np.where(np.isfinite(hi - lo), hi - lo, np.nan)


def moving_rms(x: np.ndarray, win: int) -> np.ndarray:
    """Centred moving RMS of the rows' norms (inf where a window touches a NaN)."""
    sq = np.sum(np.asarray(x, float) ** 2, axis=1)
    bad = uniform_filter1d((~np.isfinite(sq)).astype(float), win, mode="nearest") > 0
    ms = uniform_filter1d(np.nan_to_num(sq, nan=0.0), win, mode="nearest")
    return np.where(bad, np.inf, np.sqrt(np.clip(ms, 0.0, None)))


# ------------------------------------------------------------------ segment inclination
def segment_long_axes(
    axis_a: np.ndarray, axis_b: np.ndarray, u_a: np.ndarray | None, u_b: np.ndarray | None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Each segment's upward long axis in its own sensor frame, from the joint geometry.

    The thigh's is the knee-centre -> thigh-sensor vector ``u_a`` and the shank's the
    sensor -> knee-centre vector ``-u_b``, each projected perpendicular to its knee axis (a
    segment's long axis is perpendicular to the knee axis, so a lateral sensor offset drops
    out; an anterior offset ``d`` at height ``h`` tilts it by ``atan(d/h)``, the placement
    bias of docs/sign-rule.md). Sign-free: the projection does not depend on the axis sign.
    Returns unit (3,) vectors, or None where the geometry is missing or along the axis.
    """
    out = []
    for axis, u, s in ((axis_a, u_a, 1.0), (axis_b, u_b, -1.0)):
        if u is None:
            out.append(None)
            continue
        a = unit(axis)
        v = s * (np.asarray(u, float) - (np.asarray(u, float) @ a) * a)
        nv = float(np.linalg.norm(v))
        ok = np.isfinite(nv) and nv > 0.2 * float(np.linalg.norm(u))
        out.append(v / nv if ok else None)
    return out[0], out[1]


def inclination_deg(up: np.ndarray, long_axis: np.ndarray | None) -> np.ndarray:
    """Per-sample angle (deg, 0-180) between the upward vertical ``up`` (N, 3) and a segment's
    upward long axis (3,) in the same sensor frame: 0 upright, 90 horizontal (a seated
    thigh). NaN without an axis."""
    n = np.shape(up)[0]
    if long_axis is None:
        return np.full(n, np.nan)
    c = unit(up) @ unit(long_axis)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def mean_vertical_axes(inputs: MotionInputs, select: np.ndarray):
    """The long axes as the mean vertical over the ``select`` samples, each projected
    perpendicular to its knee axis (sign-free; module docstring)."""
    out = []
    for up, axis in ((inputs.up_a, inputs.axis_a), (inputs.up_b, inputs.axis_b)):
        m = np.nanmean(np.asarray(up, float)[select], axis=0)
        a = unit(axis)
        v = m - (m @ a) * a
        out.append(v / np.linalg.norm(v) if np.linalg.norm(v) > 0.3 else None)
    return out[0], out[1]


def seated_thigh_axis(
    inputs: MotionInputs, select: np.ndarray, toward: np.ndarray | None
) -> np.ndarray | None:
    """The thigh's upward long axis (thigh sensor frame) from seated rest: on a chair the thigh
    is horizontal (seated thigh inclination ~90 deg, Schenkman et al. 1990; 86-88 deg on the
    real sit-to-stand trials of docs/motion.md) and its long axis perpendicular to the knee
    axis, so it is the unit ``axis_a x v`` with ``v`` the mean vertical of the ``select``
    samples, signed to point within 90 deg of ``toward`` (the joint geometry's thigh axis,
    whose placement bias is at most ~30 deg). A seat that tilts the thigh by ``e`` deg tilts
    this axis by ``e``. None without ``toward`` or when the vertical lies along the knee axis."""
    if toward is None or not np.any(select):
        return None
    a = unit(inputs.axis_a)
    m = np.nanmean(np.asarray(inputs.up_a, float)[select], axis=0)
    v = m - (m @ a) * a
    if not np.linalg.norm(v) > 0.3:
        return None
    out = np.cross(a, v / np.linalg.norm(v))
    return out if out @ toward >= 0 else -out


def sagittal_pitch_deg(up: np.ndarray, axis: np.ndarray, long_axis: np.ndarray | None):
    """Signed angle (deg) of the vertical about the knee ``axis`` from a segment's ``long_axis``
    (frame of one sensor): its sign flips with the axis sign, its *differences* between two
    samples do not, and, unlike :func:`inclination_deg`, they are free of the long axis'
    placement bias (the seated-minus-standing thigh change is ~86 deg whatever the bias)."""
    n = np.shape(up)[0]
    if long_axis is None:
        return np.full(n, np.nan)
    e1 = unit(long_axis)
    e2 = np.cross(unit(axis), e1)
    u = unit(up)
    return np.degrees(np.arctan2(u @ e2, u @ e1))


# ------------------------------------------------------------------------------- strides
def swing_rate(
    inputs: MotionInputs, rate_hz: float, *, gyro_b_lp: np.ndarray | None = None
) -> np.ndarray:
    """The shank's angular rate about the knee axis (rad/s, low-passed at the gait rules'
    6 Hz), in the polarity of its fastest rotations (the mid-swing peaks of gait: Aminian et
    al. 2002; Salarian et al. 2004): whichever sign's 99th percentile is larger is made
    positive, so the result does not depend on the axis sign (and a backward walk's swing is
    found as a forward walk's). ``gyro_b_lp``: the shank's angular velocity already low-passed
    so (:func:`stillness` filters the same signal)."""
    g = gyro_b_lp
    if g is None:
        g = lowpass(np.asarray(inputs.gyro_b_rad_s, float), SWING_LOWPASS_HZ, rate_hz)
    y = g @ unit(inputs.axis_b)
    if not np.isfinite(y).any():
        return y
    hi, lo = np.nanpercentile(y, 99.0), np.nanpercentile(-y, 99.0)
    s = np.sign(hi - lo) or np.sign(np.nansum(y**3)) or 1.0
    return s * y


def _segment_stat(x: np.ndarray, starts: np.ndarray, how: str) -> np.ndarray:
    """max or min of ``x`` over the segments [starts[k], starts[k+1]) (NaN-aware; one value
    fewer than ``starts``)."""
    ok = np.isfinite(x)
    if how == "max":
        return np.maximum.reduceat(np.where(ok, x, -np.inf), starts)[:-1]
    return np.minimum.reduceat(np.where(ok, x, np.inf), starts)[:-1]


def gait_strides(
    z_rad_s: np.ndarray, knee_deg: np.ndarray, rate_hz: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Swing peaks and which of the intervals between them are gait strides.

    Peaks of ``z_rad_s`` (:func:`swing_rate`) of at least the gait rules' 2 rad/s, at least
    :data:`SWING_MIN_SEPARATION_S` apart and :data:`SWING_LOCAL_FRACTION` of the largest within
    +-:data:`SWING_LOCAL_S`; the interval from one to the next is a stride when
    its duration is in :data:`STRIDE_S`, the knee's excursion over it (``knee_deg``,
    unwrapped, any sign and datum) reaches :data:`GAIT_MIN_KNEE_RANGE_DEG` and the
    rate's cubic asymmetry ``sum z^3 / sum |z|^3`` over the stride reaches the gait-swing
    rule's :data:`~analysis.core.sign.decide.MIN_SWING_SKEW` (a fast swing and a slow stance: gait
    0.4-0.75, docs/sign-rule.md; seated cycling and stepping on the spot are symmetric, ~0).
    No segment inclination is used: the gait must be found without the joint geometry, whose
    long axes can be far off on real IMU recordings (docs/motion.md), and it is the gait that
    then gives the long axes.
    Returns ``(peaks (K,), valid (K-1,), stride_s (K-1,))``.
    """
    z = np.nan_to_num(np.asarray(z_rad_s, float), nan=0.0)
    pk, _ = find_peaks(
        z, height=MIN_SWING_PEAK_RAD_S, distance=win_samples(SWING_MIN_SEPARATION_S, rate_hz)
    )
    local = maximum_filter1d(z, 2 * win_samples(SWING_LOCAL_S, rate_hz) + 1, mode="nearest")
    pk = pk[z[pk] >= SWING_LOCAL_FRACTION * local[pk]]
    if pk.size < 2:
        return pk, np.zeros(0, bool), np.zeros(0)
    dt = np.diff(pk) / float(rate_hz)
    k_range = _segment_stat(knee_deg, pk, "max") - _segment_stat(knee_deg, pk, "min")
    valid = (dt >= STRIDE_S[0]) & (dt <= STRIDE_S[1]) & (k_range >= GAIT_MIN_KNEE_RANGE_DEG)
    z3 = np.add.reduceat(z**3, pk)[:-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        valid &= z3 / np.add.reduceat(np.abs(z) ** 3, pk)[:-1] >= MIN_SWING_SKEW
    return pk, valid, dt


def lone_swing_window(peak: int, quiet: np.ndarray, rate_hz: float) -> slice:
    """The samples a lone swing's walk covers: :data:`LONE_SWING_S` around ``peak``, short of
    the nearest ``quiet`` (N,) samples on either side."""
    n = quiet.size
    before, after = (win_samples(x, rate_hz) for x in LONE_SWING_S)
    a, b = max(0, peak - before), min(n, peak + after + 1)
    q = np.nonzero(quiet[a:peak])[0]
    a = a + int(q[-1]) + 1 if q.size else a
    q = np.nonzero(quiet[peak:b])[0]
    b = peak + int(q[0]) if q.size else b
    return slice(a, b)


def lone_swings(
    z_rad_s: np.ndarray,
    knee_deg: np.ndarray,
    thigh_deg: np.ndarray,
    strides: tuple[np.ndarray, np.ndarray],
    quiet: np.ndarray,
    rate_hz: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The swing peaks of :func:`gait_strides` (``strides = (peaks, valid)``) that belong to
    no valid stride and look like one gait swing (:data:`LONE_SWING_S`: a fast, asymmetric
    shank rotation, the knee flexing :data:`GAIT_MIN_KNEE_RANGE_DEG`, the thigh upright;
    Aminian et al. 2002's mid-swing peak), and which of them are running swings
    (:data:`LONE_RUN_MIN_RATE_RAD_S`: the rate and the knee's excursion of a run, the thigh's
    median upright). Upright for a walking swing: the thigh never reaches the seated zone
    over the window (inclination below :data:`SEATED_MIN_DEG`). :data:`UPRIGHT_MAX_DEG` is
    too tight a bound for the largest inclination of a stride: a walking thigh swings 25-30 deg
    forward of vertical at the end of its swing (Perry & Burnfield 2010), and with the long
    axis' placement bias it reached 36-43 deg on the real walks with some cluster triads
    (docs/motion.md), whereas a window that holds a rise or a sit reaches 65; a sprinting
    thigh swings further (hip flexion ~60-70 deg), hence the median for a running swing.
    Returns ``(peaks (K,), running (K,) bool)``, sample indices in time order."""
    pk, valid = strides
    pk = np.asarray(pk, int)
    in_stride = np.zeros(pk.size, bool)
    if pk.size > 1:
        in_stride[:-1] |= valid
        in_stride[1:] |= valid
    z = np.nan_to_num(np.asarray(z_rad_s, float), nan=0.0)
    out, running = [], []
    for p in pk[~in_stride]:  # loop over lone peaks
        seg = lone_swing_window(int(p), quiet, rate_hz)
        k = np.asarray(knee_deg[seg], float)
        k = k[np.isfinite(k)]
        th = np.asarray(thigh_deg[seg], float)
        th = th[np.isfinite(th)]
        k_range = float(np.ptp(k)) if k.size else 0.0
        run = bool(
            th.size
            and np.median(th) < SEATED_MIN_DEG
            and z[p] >= LONE_RUN_MIN_RATE_RAD_S
            and k_range >= LONE_RUN_MIN_KNEE_RANGE_DEG
        )
        upright = bool(th.size) and float(np.max(th)) < SEATED_MIN_DEG
        denom = float(np.sum(np.abs(z[seg]) ** 3))
        skew = float(np.sum(z[seg] ** 3)) / denom if denom > 0 else 0.0
        walk = upright and k_range >= GAIT_MIN_KNEE_RANGE_DEG and skew >= MIN_SWING_SKEW
        if run or walk:
            out.append(int(p))
            running.append(run)
    return np.asarray(out, int), np.asarray(running, bool)


def gait_labels(pk, valid, dt, n, rate_hz):
    """Per-sample walking/running codes and cadence of the gait bouts (runs of at least
    :data:`GAIT_MIN_STRIDES` valid strides), each bout extended by half a stride at each end;
    a stride's cadence is the median of its own and its neighbours' in the bout."""
    codes, cadence = np.zeros(n, np.int8), np.full(n, np.nan)
    peaks, strides = [], 0
    for s0, s1 in zip(*true_runs(valid), strict=True):  # loop over bouts
        if s1 - s0 < GAIT_MIN_STRIDES:
            continue
        spm = 120.0 / dt[s0:s1]
        padded = np.concatenate([spm[:1], spm, spm[-1:]])
        smooth = np.median(np.stack([padded[:-2], padded[1:-1], padded[2:]]), axis=0)
        lab = np.where(smooth >= RUN_MIN_CADENCE_SPM, CODE["running"], CODE["walking"])
        edges = pk[s0 : s1 + 1].copy()
        for k in range(s1 - s0):  # loop over strides
            codes[edges[k] : edges[k + 1]] = lab[k]
            cadence[edges[k] : edges[k + 1]] = smooth[k]
        half0, half1 = (int(0.5 * dt[s] * rate_hz) for s in (s0, s1 - 1))
        a, b = max(0, edges[0] - half0), min(n, edges[-1] + half1)
        codes[a : edges[0]], cadence[a : edges[0]] = lab[0], smooth[0]
        codes[edges[-1] : b], cadence[edges[-1] : b] = lab[-1], smooth[-1]
        peaks.append(edges)
        strides += s1 - s0
    peaks = np.concatenate(peaks) if peaks else np.zeros(0, int)
    return codes, cadence, peaks, strides


# ------------------------------------------------------------------------------- posture
@dataclass(frozen=True)
class _Passage:
    """A posture passage between two dwells (sample indices, end exclusive)."""

    start: int
    end: int
    label: str
    before: str
    after: str


def _zones(
    thigh_deg: np.ndarray,
    thigh_still: np.ndarray,
    rate_hz: float,
    shank_deg: np.ndarray | None = None,
):
    """Runs of the thigh's posture zone (seated >= :data:`SEATED_MIN_DEG`, upright <=
    :data:`UPRIGHT_MAX_DEG`, between, unknown) and their dwell kind: "S" (seated for at least
    :data:`SIT_MIN_S`, or :data:`SIT_MIN_EDGE_S` at an end of the recording, with
    ``thigh_still`` (the thigh slower than :data:`SIT_STILL_DEG_S`) for
    :data:`SIT_MIN_STILL_S` of it: the thigh rests on the seat while the trunk and the knee
    may move; a squat's bottom is a turning point of the thigh, not a seat; and, with
    ``shank_deg``, the shank within :data:`SEATED_MAX_SHANK_DEG` of vertical), "U" (upright for at least :data:`UPRIGHT_MIN_S`), "X" (no inclination) or "P"
    (part of a passage)."""
    x = np.asarray(thigh_deg, float)
    zone = np.where(x >= SEATED_MIN_DEG, 1, np.where(x <= UPRIGHT_MAX_DEG, -1, 0))
    zone = np.where(np.isfinite(x), zone, 2)
    st, en = label_runs(zone)
    if st.size == 0:
        return st, en, []
    dur = (en - st) / float(rate_hz)
    still = np.add.reduceat(thigh_still.astype(float), st) / float(rate_hz)
    z = zone[st]
    kind = np.full(st.size, "P", dtype="<U1")
    edge = (st == 0) | (en == zone.size)
    long_enough = (dur >= SIT_MIN_S) | (edge & (dur >= SIT_MIN_EDGE_S))
    seat = (z == 1) & long_enough & (still >= SIT_MIN_STILL_S)
    if shank_deg is not None:
        for k in np.nonzero(seat)[0]:  # loop over seated dwells
            sh = np.asarray(shank_deg[st[k] : en[k]], float)
            seat[k] = bool(np.isfinite(sh).any()) and np.nanmedian(sh) <= SEATED_MAX_SHANK_DEG
    kind[seat] = "S"
    kind[(z == -1) & (dur >= UPRIGHT_MIN_S)] = "U"
    kind[z == 2] = "X"
    return st, en, list(kind)


def _passages(st, en, kind) -> list[tuple[int, int, str, str]]:
    """Consecutive "P" runs merged into passages ``(start, end, before, after)``, with the
    dwell kinds on either side ("" at the ends of the recording)."""
    out, i = [], 0
    while i < len(kind):  # loop over zone runs
        if kind[i] != "P":
            i += 1
            continue
        j = i
        while j + 1 < len(kind) and kind[j + 1] == "P":
            j += 1
        before = kind[i - 1] if i > 0 else ""
        after = kind[j + 1] if j + 1 < len(kind) else ""
        out.append((int(st[i]), int(en[j]), before, after))
        i = j + 1
    return out


def _extend(
    start: int, end: int, moving: tuple[np.ndarray, np.ndarray], limits: tuple[int, int]
) -> tuple[int, int, bool]:
    """A passage extended into its dwells while ``moving = (before, after)`` (N,) bool says
    the segments move on that side (at most ``limits = (before, after)`` samples each way),
    and whether it stopped at a still sample or at half of a dwell at both ends (a movement
    that never stops within its limit, e.g. pedalling between no dwells, is no transition)."""
    before, after = moving
    a0 = max(0, start - limits[0])
    still = np.nonzero(~before[a0:start])[0]
    a = a0 + int(still[-1]) + 1 if still.size else a0
    found = bool(still.size) or a0 == 0
    b1 = min(after.size, end + limits[1])
    still = np.nonzero(~after[end:b1])[0]
    b = end + int(still[0]) if still.size else b1
    return a, b, found and (bool(still.size) or b1 == after.size)


def _dwell_limits(p0: int, p1: int, zones, cap: int, upright: int) -> tuple[int, int]:
    """How far a passage ``[p0, p1)`` may extend into the dwells next to it (``zones = (st,
    en, kind)`` of :func:`_zones`): half of each dwell (a dwell is never taken by the passages
    on both its sides), at most ``cap`` samples, and into an upright dwell at most
    ``upright`` samples (:data:`UPRIGHT_EXTEND_S`)."""
    st, en, kind = zones

    def limit(k: int) -> int:
        if kind[k] == "S":
            return min(cap, (en[k] - st[k]) // 2)
        if kind[k] == "U":
            return min(cap, upright)
        return cap

    i = int(np.searchsorted(en, p0))  # the zone run that ends at p0 is the dwell before
    before = limit(i) if i < len(kind) and en[i] == p0 else cap
    j = int(np.searchsorted(st, p1))
    after = limit(j) if j < len(kind) and st[j] == p1 else cap
    return before, after


def _passage_label(p, ext, thigh, knee, rate_hz) -> str:
    """What a passage ``p = (start, end, before, after)`` is, ``ext = (a, b)`` its extent
    extended into its dwells: sit-to-stand (seated -> upright) and stand-to-sit (upright ->
    seated) when the thigh changes by :data:`STS_MIN_THIGH_CHANGE_DEG` between the half
    seconds of the two dwells next to it, "rise-and-sit" (seated -> seated through a rise that
    changes the thigh by as much but never stands for an upright dwell: a sit-to-stand then a
    stand-to-sit, split where the thigh is most upright), squat (upright -> upright) with the knee's excursion
    over the extent and the thigh turning :data:`SQUAT_MIN_THIGH_DEG` from the upright dwell
    before it (not a stride: the thigh swings ~20 deg each way), or "" (none of them)."""
    p0, p1, before, after = p
    a, b = ext
    if (b - a) / rate_hz > MAX_PASSAGE_S:
        return ""
    w = win_samples(0.5, rate_hz)
    if {before, after} == {"S", "U"}:
        t0, t1 = thigh[max(0, p0 - w) : p0], thigh[p1 : p1 + w]
        if not (np.isfinite(t0).any() and np.isfinite(t1).any()):
            return ""
        if abs(np.nanmedian(t1) - np.nanmedian(t0)) >= STS_MIN_THIGH_CHANGE_DEG:
            return "sit-to-stand" if before == "S" else "stand-to-sit"
        return ""
    if before == "S" and after == "S":
        t0, t1 = thigh[max(0, p0 - w) : p0], thigh[p1 : p1 + w]
        inside = np.asarray(thigh[p0:p1], float)
        if not (np.isfinite(t0).any() and np.isfinite(t1).any() and np.isfinite(inside).any()):
            return ""
        # the rise from each seat, sign-free: ``thigh`` may be the signed pitch, whose sign
        # is the knee axis' (the inclination's upright is its minimum, the pitch's either end)
        rise = min(
            np.nanmax(np.abs(inside - np.nanmedian(t0))),
            np.nanmax(np.abs(inside - np.nanmedian(t1))),
        )
        return "rise-and-sit" if rise >= STS_MIN_THIGH_CHANGE_DEG else ""
    if before != "U" or after != "U":
        return ""
    k = knee[a:b][np.isfinite(knee[a:b])]
    t0 = thigh[max(0, p0 - w) : p0]
    if not (k.size and np.isfinite(t0).any() and np.isfinite(thigh[a:b]).any()):
        return ""
    dive = float(np.nanmax(np.abs(thigh[a:b] - np.nanmedian(t0))))
    if np.ptp(k) >= SQUAT_MIN_KNEE_RANGE_DEG and dive >= SQUAT_MIN_THIGH_DEG:
        return "squat"
    return ""


def posture_passages(
    thigh_deg: np.ndarray,
    knee_deg: np.ndarray,
    gait: np.ndarray,
    rate_hz: float,
    turning: np.ndarray | None = None,
    pitch_deg: np.ndarray | None = None,
    shank_deg: np.ndarray | None = None,
) -> tuple[dict[str, np.ndarray], list[_Passage]]:
    """Seated and upright dwells, sit-to-stand, stand-to-sit and squats from the thigh's
    inclination (module docstring; Schenkman et al. 1990, Janssen et al. 2002 for the rise).

    ``thigh_deg`` (N,) inclination; ``knee_deg`` (N,) the unwrapped eq.-3 angle (any sign and
    datum: its excursion only); ``gait`` (N,) bool samples of gait bouts; ``turning`` (N,) bool
    samples of turns, or None. A passage with gait samples is none of them; the others are
    extended into their dwells while the thigh or the knee turns faster than
    :data:`MOVING_DEG_S` (into a seated dwell: while the knee does), but not into gait or a
    turn (a TUG's last turn precedes its sit).
    ``pitch_deg`` (:func:`sagittal_pitch_deg`), when given, measures a transition's thigh
    change free of the long axis' placement bias (else ``thigh_deg`` does). ``shank_deg`` (N,)
    the shank's inclination, when given, keeps a deep squat's bottom from a seat. Returns masks ``seated``, ``upright`` (dwells) and one per passage
    label, and the passages.
    """
    n = np.shape(thigh_deg)[0]
    masks = {k: np.zeros(n, bool) for k in ("seated", "upright", *LABELS[6:9])}
    dps = float(rate_hz)
    knee_lp = lowpass(np.asarray(knee_deg, float)[:, None], POSTURE_LOWPASS_HZ, rate_hz)[:, 0]
    thigh_rate = np.abs(np.gradient(np.nan_to_num(thigh_deg))) * dps  # deg/s
    thigh_moving = thigh_rate >= MOVING_DEG_S
    knee_moving = np.abs(np.gradient(np.nan_to_num(knee_lp))) * dps >= MOVING_DEG_S
    moving = thigh_moving | knee_moving
    # a pause shorter than MOVING_BRIDGE_S (seat-off, the bottom of a squat) is still moving
    bridge = win_samples(MOVING_BRIDGE_S, rate_hz)
    # ... but to tell a movement that comes to rest from one that never does (pedalling),
    # a rest of UPRIGHT_MIN_REST_S in an upright dwell is enough (between two real squats the
    # legs rest for 0.2-0.3 s)
    resting = ~maximum_filter1d(moving, win_samples(UPRIGHT_MIN_REST_S, rate_hz), mode="nearest")
    moving = maximum_filter1d(moving, bridge, mode="nearest")
    knee_moving = maximum_filter1d(knee_moving, bridge, mode="nearest")
    thigh_slow = thigh_rate < SIT_STILL_DEG_S
    st, en, kind = _zones(thigh_deg, thigh_slow, rate_hz, shank_deg)
    for s, e, k in zip(st, en, kind, strict=True):
        if k in ("S", "U"):
            masks["seated" if k == "S" else "upright"][s:e] = True
    barrier = gait if turning is None else gait | turning
    into_other, into_seat = moving & ~barrier, knee_moving & ~barrier
    until_rest = ~resting & ~barrier
    out = []
    for p0, p1, before, after in _passages(st, en, kind):
        if gait[p0:p1].any():
            continue
        cap = win_samples(MAX_PASSAGE_S / 2, rate_hz)
        seat = _dwell_limits(p0, p1, (st, en, kind), cap, cap)
        # into a seat only the knee's motion extends it: a seated thigh turns with the pelvis
        # while the trunk leans before seat-off and after touch-down (the flexion-momentum
        # phase, Schenkman et al. 1990), the knee extends at seat-off
        side = (
            into_seat if before == "S" else into_other,
            into_seat if after == "S" else into_other,
        )
        a, b, bounded = _extend(p0, p1, side, seat)
        if not bounded and before == "U" and after == "U":
            a, b, bounded = _extend(p0, p1, (until_rest, until_rest), seat)
        # a transition from or to a seat may stop at half of its dwell (a seated thigh moves
        # with the trunk); anything else must come to rest (pedalling never does)
        bounded = bounded or ("S" in (before, after) and seat != (cap, cap))
        # what it is is judged over its whole extent; it is labelled at most
        # UPRIGHT_EXTEND_S into an upright dwell
        change = thigh_deg if pitch_deg is None else pitch_deg
        p = (p0, p1, before, after)
        label = _passage_label(p, (a, b), change, knee_deg, rate_hz) if bounded else ""
        up = _dwell_limits(p0, p1, (st, en, kind), cap, win_samples(UPRIGHT_EXTEND_S, rate_hz))
        a, b = max(a, p0 - up[0]), min(b, p1 + up[1])
        if label == "rise-and-sit":  # a rise that sits back down before standing still
            top = p0 + int(np.nanargmin(np.asarray(thigh_deg[p0:p1], float)))
            masks["sit-to-stand"][a:top] = masks["stand-to-sit"][top:b] = True
            out.append(_Passage(a, top, "sit-to-stand", before, ""))
            out.append(_Passage(top, b, "stand-to-sit", "", after))
        elif label:
            masks[label][a:b] = True
            out.append(_Passage(a, b, label, before, after))
    for lab in LABELS[6:9]:
        masks["seated"] &= ~masks[lab]
        masks["upright"] &= ~masks[lab]
    return masks, out


# ----------------------------------------------------------------------------- stillness
def stillness(
    inputs: MotionInputs,
    rate_hz: float,
    knee_deg: np.ndarray,
    *,
    gyro_lp: tuple | None = None,
    force: list | None = None,
):
    """``(quiet, slow)`` (N,) bool: over a :data:`QUIET_WINDOW_S` window each segment's RMS
    angular rate is below the datum's :data:`~analysis.core.datum.resolve.QUIET_MAX_GYRO_RAD_S`
    (quiet; and, with specific forces, their mean magnitude within
    :data:`~analysis.core.datum.resolve.QUIET_MAX_ACC_DEV_M_S2` of g) or below
    :data:`STANDING_MAX_GYRO_RAD_S` with a knee excursion under
    :data:`STANDING_MAX_KNEE_RANGE_DEG` over 1 s (slow: relaxed standing, weight shifts).
    ``gyro_lp`` (both angular velocities low-passed at :data:`SWING_LOWPASS_HZ`) and ``force``
    (:func:`force_magnitudes`): the filtered signals when the caller has them already."""
    win = win_samples(QUIET_WINDOW_S, rate_hz)
    quiet, slow = np.ones(inputs.n, bool), np.ones(inputs.n, bool)
    if gyro_lp is None:
        gyro_lp = lowpassed_gyros(inputs, rate_hz)
    for g in gyro_lp:
        rms = moving_rms(g, win)
        quiet &= rms <= QUIET_MAX_GYRO_RAD_S
        slow &= rms <= STANDING_MAX_GYRO_RAD_S
    slow &= ~(moving_range(knee_deg, win) > STANDING_MAX_KNEE_RANGE_DEG)
    if inputs.acc_a_m_s2 is not None:
        for f in force_magnitudes(inputs, rate_hz) if force is None else force:
            bad = uniform_filter1d((~np.isfinite(f)).astype(float), win, mode="nearest") > 0
            mean = uniform_filter1d(np.nan_to_num(f, nan=0.0), win, mode="nearest")
            quiet &= ~bad & (np.abs(mean - G_M_S2) <= QUIET_MAX_ACC_DEV_M_S2)
    return quiet, slow


def lowpassed_gyros(inputs: MotionInputs, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Both segments' angular velocities (rad/s, (N, 3)) low-passed at the gait rules'
    :data:`SWING_LOWPASS_HZ` (what :func:`stillness` and :func:`swing_rate` read): the
    inputs' ``gyro_lowpassed`` when it is that low-pass, else made here."""
    lp = inputs.gyro_lowpassed
    if lp is None or not lp.is_lowpass(SWING_LOWPASS_HZ, rate_hz):
        g_a, g_b = (np.asarray(g, float) for g in (inputs.gyro_a_rad_s, inputs.gyro_b_rad_s))
        lp = lowpassed_pair(g_a, g_b, SWING_LOWPASS_HZ, rate_hz)
    return lp.thigh, lp.shank


def force_magnitudes(inputs: MotionInputs, rate_hz: float) -> list[np.ndarray]:
    """Each segment's specific-force magnitude (m/s^2), low-passed at :data:`ACC_LOWPASS_HZ`."""
    out = []
    for acc in (inputs.acc_a_m_s2, inputs.acc_b_m_s2):
        m = row_norms(np.asarray(acc, float))[:, None]
        out.append(lowpass(m, ACC_LOWPASS_HZ, rate_hz)[:, 0])
    return out


# ---------------------------------------------------------------------------- jumps, turns
def flights(
    inputs: MotionInputs, rate_hz: float, *, force: list | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Take-off and landing sample indices of the flights: both segments' specific force
    (magnitude, low-passed at :data:`ACC_LOWPASS_HZ`) below :data:`FREE_FALL_MAX_M_S2` for
    :data:`FLIGHT_MIN_S` to :data:`FLIGHT_MAX_S` (free fall: in flight the hip's path is
    ballistic and the sensors feel only the segments' own rotation). None without specific
    forces. ``force``: :func:`force_magnitudes` when the caller has it already."""
    if inputs.acc_a_m_s2 is None:
        return np.zeros(0, int), np.zeros(0, int)
    fa, fb = force_magnitudes(inputs, rate_hz) if force is None else force
    st, en = true_runs((fa < FREE_FALL_MAX_M_S2) & (fb < FREE_FALL_MAX_M_S2))
    dur = (en - st) / float(rate_hz)
    keep = (dur >= FLIGHT_MIN_S) & (dur <= FLIGHT_MAX_S)
    return st[keep], en[keep]


def jump_mask(takeoff, landing, quiet, rate_hz) -> np.ndarray:
    """Jump windows: each flight extended back from take-off and on from landing to the
    nearest quiet sample, at most :data:`JUMP_MARGIN_S` (countermovement, landing, recovery)."""
    mask = np.zeros(quiet.size, bool)
    lim, moving = win_samples(JUMP_MARGIN_S, rate_hz), ~np.asarray(quiet, bool)
    for a, b in zip(takeoff, landing, strict=True):  # loop over flights
        a, b, _ = _extend(int(a), int(b), (moving, moving), (lim, lim))
        mask[a:b] = True
    return mask


def heading_rate_deg_s(inputs: MotionInputs, rate_hz: float) -> np.ndarray:
    """The legs' rotation about the vertical (deg/s): the mean over both segments of
    ``omega . up`` in each sensor frame (sign-free: no knee axis), low-passed at
    :data:`HEADING_LOWPASS_HZ` (below the stride frequency)."""
    h = 0.5 * (
        np.einsum("ki,ki->k", np.asarray(inputs.gyro_a_rad_s, float), unit(inputs.up_a))
        + np.einsum("ki,ki->k", np.asarray(inputs.gyro_b_rad_s, float), unit(inputs.up_b))
    )
    return np.degrees(lowpass(h[:, None], HEADING_LOWPASS_HZ, rate_hz)[:, 0])


def turns(heading_deg_s: np.ndarray, rate_hz: float) -> list[tuple[int, int, float]]:
    """Turns: runs of ``|heading rate| >= TURN_MIN_RATE_DEG_S`` whose heading change adds up
    to at least :data:`TURN_MIN_DEG` (El-Gohary et al. 2014). Returns ``(start, end, deg)``."""
    h = np.nan_to_num(np.asarray(heading_deg_s, float), nan=0.0)
    out = []
    for a, b in zip(*true_runs(np.abs(h) >= TURN_MIN_RATE_DEG_S), strict=True):
        change = float(h[a:b].sum()) / float(rate_hz)
        if abs(change) >= TURN_MIN_DEG:
            out.append((int(a), int(b), change))
    return out
