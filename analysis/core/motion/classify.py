"""Motion classes from the signals: which windows of a recording are which activity.

The flexion sign (:mod:`analysis.core.sign.decide`) and the datum (:mod:`analysis.core.datum.resolve`) each
rest on a motion: the swing of gait, quiet standing, the stride minimum of walking. This
module labels every sample of a recording as one of :data:`LABELS` (or "unknown", a legitimate
answer: a label is never forced) from what both paths have: the two segments' body-frame
angular velocities, the upward vertical seen in each sensor frame, the knee axis (arbitrary
sign) and the eq.-3 angle (arbitrary sign and datum), the specific forces (optional) and the
knee-centre -> sensor vectors (optional). The classes are computed **before** the sign and
the datum, so every feature is sign-free: flipping both knee axes and the angle gives the
same timeline (``tests/core/motion/test_classify.py``). The classes, their features and each threshold
with its source and the margins measured are in ``docs/motion.md``.

Features (all vectorised; per-event loops only):

* **swing strides**: peaks of the shank's angular rate about the knee axis (the polarity of
  the fastest rotations, whichever sign that is: the mid-swing peaks of gait, Aminian et al.
  2002, Salarian et al. 2004), their intervals (stride time, cadence), the knee excursion in
  each stride and the rate's asymmetry over it (a fast swing and a slow stance; cycling and
  stepping on the spot are symmetric). No geometry is needed;
* **segment inclination** from vertical: the angle between the vertical and each segment's
  long axis in its sensor frame. The long axis is the mean vertical over the gait strides when
  the recording has at least :data:`REFINE_MIN_STRIDES` of them (the thigh's and shank's mean
  inclinations in gait are ~10 deg: Perry & Burnfield 2010), else over quiet upright standing,
  else over slow upright standing (the pauses between squats or rises: too short or not still
  enough for the quiet test), else the knee-centre -> sensor vector projected perpendicular to
  the knee axis (a lateral offset does not bias it, an anterior one does, by ``atan(d/h)``: up
  to ~30 deg);
* **posture dwells and passages**: runs of the thigh inclination above :data:`SEATED_MIN_DEG`
  (seated), below :data:`UPRIGHT_MAX_DEG` (upright) and between; a passage between a seated and
  an upright dwell is a sit-to-stand or a stand-to-sit, one from upright back to upright with a
  large knee excursion a squat;
* **stillness**: RMS angular rate (and specific-force magnitude) over half a second;
* **flight**: both specific forces near zero (free fall) for at least :data:`FLIGHT_MIN_S`;
* **heading rate**: the segments' rotation about the vertical, ``omega . up`` (needs no knee
  axis), low-passed below the stride frequency; a turn is a run of it that adds up to at least
  :data:`TURN_MIN_DEG`.

Priority where classes overlap (one label per sample): jump, sit-to-stand / stand-to-sit,
squat, turn, running, walking, sitting, quiet-standing, standing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from analysis.core.kinematics.filtering import lowpass
from analysis.core.kinematics.linalg import finite_rows
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.kinematics.vertical import G_M_S2, MIN_QUIET_UPRIGHT_S
from analysis.core.motion.features import (
    CODE,
    KNEE_AXIS_MAX_TILT_DEG,
    LABELS,
    POSTURE_LOWPASS_HZ,
    REFINE_MIN_SEATED_S,
    REFINE_MIN_STANDING_S,
    REFINE_MIN_STRIDES,
    SEATED_MAX_SHANK_DEG,
    SEATED_MIN_DEG,
    SHANK_REST_MAX_DEG,
    SHANK_REST_MIN_S,
    SHANK_UPRIGHT_MAX_DEG,
    UPRIGHT_MAX_DEG,
    MotionInputs,
    flights,
    force_magnitudes,
    gait_labels,
    gait_strides,
    heading_rate_deg_s,
    inclination_deg,
    jump_mask,
    label_runs,
    lone_swing_window,
    lone_swings,
    lowpassed_gyros,
    mean_vertical_axes,
    posture_passages,
    sagittal_pitch_deg,
    seated_thigh_axis,
    segment_long_axes,
    stillness,
    swing_rate,
    true_runs,
    turns,
    unit,
    unwrapped,
    win_samples,
)

__all__ = [
    "LABELS",
    "MotionInputs",
    "MotionTimeline",
    "classify_motion",
    "motion_inputs_from_orientations",
    "segment_long_axes",
    "inclination_deg",
]


@dataclass(frozen=True)
class MotionTimeline:
    """The motion classes of one recording (:func:`classify_motion`).

    codes : (N,) int8 label codes (index into :data:`LABELS`), times ``k / rate_hz`` s.
    windows : ``(start_s, end_s, label, detail)`` per run of one label (end exclusive), in time
        order, consecutive samples merged. events : named event times (s): ``swing_peak_s``
        (mid-swing peaks of the gait strides), ``takeoff_s`` / ``landing_s`` (flights),
        ``rise_s`` / ``sit_s`` (the ends of sit-to-stand and the starts of stand-to-sit, where
        the subject stands). thigh_inclination_deg / shank_inclination_deg : (N,) the segment
        inclinations used (NaN without a long axis). cadence_spm : (N,) cadence of the gait
        stride a sample is in (NaN elsewhere). notes : one line each (long-axis source, what
        could not be classified and why). slow : (N,) bool, the samples whose segments turn
        slowly and whose knee moves little (relaxed standing's stillness, what a standing
        datum needs; None when not computed).
    """

    rate_hz: float
    codes: np.ndarray
    windows: tuple[tuple[float, float, str, str], ...]
    events: dict = field(default_factory=dict)
    thigh_inclination_deg: np.ndarray | None = None
    shank_inclination_deg: np.ndarray | None = None
    cadence_spm: np.ndarray | None = None
    notes: tuple[str, ...] = ()
    slow: np.ndarray | None = None

    def mask(self, *labels: str) -> np.ndarray:
        """(N,) bool: samples labelled one of ``labels`` (names of :data:`LABELS`)."""
        bad = [lab for lab in labels if lab not in CODE]
        if bad:
            raise ValueError(f"unknown motion label {bad[0]!r}; expected one of {LABELS}")
        return np.isin(self.codes, [CODE[lab] for lab in labels])

    def seconds(self, *labels: str) -> float:
        """Total duration (s) of the samples labelled one of ``labels``."""
        return float(self.mask(*labels).sum()) / self.rate_hz

    def as_dict(self) -> dict:
        """JSON-friendly dict for the sidecar: windows, events, notes, seconds per label."""
        return {
            "rate_hz": float(self.rate_hz),
            "windows": [
                {"start_s": round(a, 3), "end_s": round(b, 3), "label": lab, "detail": d}
                for a, b, lab, d in self.windows
            ],
            "events": {k: [round(float(x), 3) for x in v] for k, v in self.events.items()},
            "seconds": {lab: round(self.seconds(lab), 2) for lab in LABELS if self.seconds(lab)},
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        """One line: each label's total duration and number of windows, in order of first
        appearance, e.g. ``motion: sitting 6.3 s (2), sit-to-stand 1.4 s (1), ...``."""
        seen: dict[str, list[float]] = {}
        for a, b, lab, _ in self.windows:
            seen.setdefault(lab, []).append(b - a)
        parts = [f"{lab} {sum(d):.1f} s ({len(d)})" for lab, d in seen.items()]
        return "motion: " + (", ".join(parts) if parts else "no samples")


def motion_inputs_from_orientations(
    segments: PairedSegments, axis_a: np.ndarray, axis_b: np.ndarray, theta_deg: np.ndarray
) -> MotionInputs:
    """:class:`MotionInputs` from the two orientations of ``segments`` (sensor -> G, (N, 3, 3);
    :class:`analysis.core.kinematics.segments.PairedSegments`, with its gyroscopes, specific
    forces and geometry): the vertical ``segments.up_g`` of G seen in each sensor frame,
    ``D^T up_g`` (the marker path's lab vertical
    through the triad orientation, :func:`analysis.core.datum.resolve.vertical_from_orientations`;
    the IMU path's Earth Z through the onboard or estimated orientation, section 3.3)."""
    up_g, geometry = segments.up_g, segments.geometry
    acc_a_m_s2, acc_b_m_s2 = segments.acc_thigh_m_s2, segments.acc_shank_m_s2
    u_a = None if geometry is None else geometry.u_a
    u_b = None if geometry is None else geometry.u_b
    up = np.asarray(up_g, float) / np.linalg.norm(up_g)
    return MotionInputs(
        gyro_a_rad_s=np.asarray(segments.gyro_thigh_rad_s, float),
        gyro_b_rad_s=np.asarray(segments.gyro_shank_rad_s, float),
        up_a=np.einsum("kji,j->ki", np.asarray(segments.d_g_a, float), up),
        up_b=np.einsum("kji,j->ki", np.asarray(segments.d_g_b, float), up),
        axis_a=np.asarray(axis_a, float),
        axis_b=np.asarray(axis_b, float),
        theta_deg=np.asarray(theta_deg, float),
        acc_a_m_s2=None if acc_a_m_s2 is None else np.asarray(acc_a_m_s2, float),
        acc_b_m_s2=None if acc_b_m_s2 is None else np.asarray(acc_b_m_s2, float),
        u_a=None if u_a is None else np.asarray(u_a, float),
        u_b=None if u_b is None else np.asarray(u_b, float),
        gyro_lowpassed=segments.gyro_lowpassed,
    )


# ----------------------------------------------------------------------------- assembly
#: the shortest standing label (s): the standing between two rises of the real sit-to-stand
#: trials lasts 0.2-0.6 s (docs/motion.md); shorter runs are the edges of a passage
STANDING_MIN_S = 0.2


@dataclass(frozen=True)
class _Features:
    """Everything :func:`classify_motion` derives from the inputs (per sample unless said)."""

    knee: np.ndarray
    thigh: np.ndarray
    shank: np.ndarray
    swing: np.ndarray
    gait_codes: np.ndarray
    cadence: np.ndarray
    peaks: np.ndarray
    quiet: np.ndarray
    slow: np.ndarray
    posture: dict
    passages: list
    takeoff: np.ndarray
    landing: np.ndarray
    jump: np.ndarray
    heading: np.ndarray
    turns: list
    force: list | None
    notes: tuple


def _min_runs(mask: np.ndarray, min_len: int) -> np.ndarray:
    """``mask`` without its True runs shorter than ``min_len`` samples."""
    out = np.asarray(mask, bool).copy()
    for a, b in zip(*true_runs(out), strict=True):
        if b - a < min_len:
            out[a:b] = False
    return out


def _axis_tilt_deg(inputs: MotionInputs) -> float:
    """Median angle (deg) of the thigh's knee axis from the horizontal plane (sign-free)."""
    c = np.abs(unit(inputs.up_a) @ unit(inputs.axis_a))
    c = c[np.isfinite(c)]
    return float(np.degrees(np.arcsin(np.clip(np.median(c), 0.0, 1.0)))) if c.size else np.nan


def _geometry_axes(inputs: MotionInputs, rest: np.ndarray, rate_hz: float):
    """The joint geometry's long axes (:func:`segment_long_axes`), the shank's replaced by the
    mean vertical of the ``rest`` samples (the shank is near vertical at rest, standing or
    seated) when there are at least :data:`SHANK_REST_MIN_S` of them, when the geometry is
    missing, or when it is more than :data:`SHANK_REST_MAX_DEG` from that vertical; and a note
    ("" when the geometry stands)."""
    la, lb = segment_long_axes(inputs.axis_a, inputs.axis_b, inputs.u_a, inputs.u_b)
    if not np.any(rest):
        return la, lb, ""
    _, rb = mean_vertical_axes(inputs, rest)
    if rb is None:
        return la, lb, ""
    if lb is None:
        return la, rb, "shank long axis: mean vertical at rest (no joint geometry)"
    ang = float(np.degrees(np.arccos(np.clip(lb @ rb, -1.0, 1.0))))
    sec = float(np.count_nonzero(rest)) / float(rate_hz)
    if ang <= SHANK_REST_MAX_DEG and sec < SHANK_REST_MIN_S:
        return la, lb, ""
    return (
        la,
        rb,
        f"shank long axis: mean vertical over {sec:.1f} s at rest (the joint geometry's is "
        f"{ang:.0f} deg from it)",
    )


def _long_axes(inputs: MotionInputs, gait, strides: int, rest, rate_hz: float, geom_axes):
    """The long axes used and a note: the mean vertical over gait (at least
    :data:`REFINE_MIN_STRIDES` strides: mean inclinations ~10 deg, Perry & Burnfield 2010;
    found without the geometry), else over quiet upright standing (at least
    :data:`REFINE_MIN_STANDING_S`: thigh and shank within a few degrees of vertical; found
    with the geometry's axes, whose anterior bias, up to ~30 deg, keeps standing inside the
    upright zone), else over slow upright standing (``rest``'s third mask, the same test with
    the classes' slow samples, its runs shorter than MIN_QUIET_UPRIGHT_S dropped here: the
    pauses between real squats, 0.6-1.2 s each, are not quiet; an accelerometer joint centre
    tilted the thigh there by ~13 deg, docs/motion.md), else the
    joint geometry's (:func:`segment_long_axes`), else none. None either when the knee axis is
    more than :data:`KNEE_AXIS_MAX_TILT_DEG` from horizontal over the recording (the
    inclinations are measured in the plane perpendicular to it)."""
    tilt = _axis_tilt_deg(inputs)
    if not tilt <= KNEE_AXIS_MAX_TILT_DEG:
        return None, None, f"knee axis {tilt:.0f} deg from horizontal (median): postures unknown"
    la, lb, shank_note = geom_axes
    if strides >= REFINE_MIN_STRIDES:
        ga, gb = mean_vertical_axes(inputs, gait)
        if ga is not None and gb is not None:
            return ga, gb, f"long axes: mean vertical over {strides} gait strides"
    standing, seated, slow_upright = rest
    for still, what in ((standing, "quiet"), (slow_upright, "slow upright")):
        enough = float(np.count_nonzero(still)) / rate_hz >= REFINE_MIN_STANDING_S
        if what == "slow upright" and enough:
            # its short runs dropped only when it can decide (dropping only removes samples)
            still = _min_runs(still, win_samples(MIN_QUIET_UPRIGHT_S, rate_hz))
        sec = float(np.count_nonzero(still)) / rate_hz
        if sec >= REFINE_MIN_STANDING_S:
            sa, sb = mean_vertical_axes(inputs, still)
            if sa is not None and sb is not None:
                return sa, sb, f"long axes: mean vertical over {sec:.1f} s of {what} standing"
    if la is None or lb is None:
        return la, lb, "no long axis (no joint geometry, too little gait): postures unknown"
    sec = float(np.count_nonzero(seated)) / rate_hz
    ta = seated_thigh_axis(inputs, seated, la) if sec >= REFINE_MIN_SEATED_S else None
    if ta is not None:
        note = (
            f"thigh long axis: horizontal over {sec:.1f} s of slow sitting; shank's: joint geometry"
        )
        return ta, lb, note + ("; " + shank_note if shank_note else "")
    note = "long axes: joint geometry (knee centre -> sensor vectors)"
    return la, lb, note + ("; " + shank_note if shank_note else "")


def _same_axis(u: np.ndarray | None, v: np.ndarray | None) -> bool:
    """Both None, or the same vector (an inclination from it need not be made again)."""
    if u is None or v is None:
        return u is None and v is None
    return bool(np.array_equal(u, v))


def _features(inputs: MotionInputs, rate_hz: float) -> _Features:
    """The sign-free features of the module docstring, in the order they depend on each
    other: strides (with the geometry's thigh inclination), long axes, inclinations,
    stillness, posture passages, flights and jumps, heading and turns."""
    n = inputs.n
    knee = unwrapped(inputs.theta_deg)

    def incl(up, axis):
        return lowpass(inclination_deg(up, axis)[:, None], POSTURE_LOWPASS_HZ, rate_hz)[:, 0]

    # each low-pass of a whole-rate signal is made once and passed on
    gyro_lp = lowpassed_gyros(inputs, rate_hz)
    force = None if inputs.acc_a_m_s2 is None else force_magnitudes(inputs, rate_hz)
    quiet, slow = stillness(inputs, rate_hz, knee, gyro_lp=gyro_lp, force=force)
    geom_axes = _geometry_axes(inputs, slow, rate_hz)
    la, lb = geom_axes[:2]
    thigh, shank = incl(inputs.up_a, la), incl(inputs.up_b, lb)
    swing = swing_rate(inputs, rate_hz, gyro_b_lp=gyro_lp[1])
    pk, valid, dt = gait_strides(swing, knee, rate_hz)
    gait_codes, cadence, peaks, strides = gait_labels(pk, valid, dt, n, rate_hz)
    lone, lone_running = lone_swings(swing, knee, thigh, (pk, valid), quiet, rate_hz)
    heading = heading_rate_deg_s(inputs, rate_hz)
    turn_list = turns(heading, rate_hz)
    turning = np.zeros(n, bool)
    for a, b, _ in turn_list:
        turning[a:b] = True
    walks = [lone_swing_window(int(p), quiet, rate_hz) for p in lone]
    keep = [not turning[seg].any() for seg in walks]  # a step of a turn is no walk
    lone = lone[np.asarray(keep, bool)] if lone.size else lone
    kept = [(w, r) for w, r, k in zip(walks, lone_running, keep, strict=True) if k]
    for seg, run in kept:  # a walk or a run of one stride
        code = CODE["running"] if run else CODE["walking"]
        gait_codes[seg] = np.where(gait_codes[seg] > 0, gait_codes[seg], code)
    peaks = np.sort(np.concatenate([peaks, lone])).astype(int)
    gait = gait_codes > 0
    upright = (thigh <= UPRIGHT_MAX_DEG) & (shank <= SHANK_UPRIGHT_MAX_DEG) & ~gait
    standing = _min_runs(upright & quiet, win_samples(MIN_QUIET_UPRIGHT_S, rate_hz))
    seated = (thigh >= SEATED_MIN_DEG) & (shank <= SEATED_MAX_SHANK_DEG) & slow & ~gait
    slow_upright = upright & slow
    first = geom_axes[:2]
    rest = (standing, seated, slow_upright)
    la, lb, note = _long_axes(inputs, gait, strides, rest, rate_hz, geom_axes)
    thigh = thigh if _same_axis(la, first[0]) else incl(inputs.up_a, la)
    shank = shank if _same_axis(lb, first[1]) else incl(inputs.up_b, lb)
    pitch = sagittal_pitch_deg(inputs.up_a, inputs.axis_a, la)
    posture, passages = posture_passages(thigh, knee, gait, rate_hz, turning, pitch, shank)
    takeoff, landing = flights(inputs, rate_hz, force=force)
    jump = jump_mask(takeoff, landing, quiet, rate_hz)
    passages = _drop_countermovements(posture, passages, jump)
    notes = (note,) + (() if force is not None else ("no specific force: jumps unknown",))
    return _Features(
        knee, thigh, shank, swing, gait_codes, cadence, peaks, quiet, slow, posture, passages,
        takeoff, landing, jump, heading, turn_list, force, notes,
    )  # fmt: skip


def _drop_countermovements(posture: dict, passages: list, jump: np.ndarray) -> list:
    """A squat-like passage that overlaps a jump is the jump's countermovement or landing:
    it is removed from ``posture["squat"]`` (in place) and from the passages returned."""
    keep = []
    for p in passages:
        if p.label == "squat" and jump[p.start : p.end].any():
            posture["squat"][p.start : p.end] = False
        else:
            keep.append(p)
    return keep


def _between_passages(upright: np.ndarray, posture: dict) -> np.ndarray:
    """(N,) bool: the runs of ``upright`` whose neighbours on both sides are samples of a
    sit-to-stand, stand-to-sit or squat (``posture`` masks of :func:`posture_passages`)."""
    passage = posture["sit-to-stand"] | posture["stand-to-sit"] | posture["squat"]
    out = np.zeros(upright.size, bool)
    for a, b in zip(*true_runs(upright), strict=True):
        if a > 0 and b < upright.size and passage[a - 1] and passage[b]:
            out[a:b] = True
    return out


def _assemble(f: _Features, valid: np.ndarray, rate_hz: float) -> np.ndarray:
    """One code per sample, by the priority of the module docstring; quiet-standing needs
    :data:`~analysis.core.kinematics.vertical.MIN_QUIET_UPRIGHT_S` of consecutive samples,
    standing (what is left of an upright dwell, of at least ``UPRIGHT_MIN_S``, once the
    passages next to it have taken their part) :data:`STANDING_MIN_S`."""
    n = valid.size
    min_len = win_samples(MIN_QUIET_UPRIGHT_S, rate_hz)
    upright = f.posture["upright"] & ~(f.shank > SHANK_UPRIGHT_MAX_DEG)
    codes = np.zeros(n, np.int8)
    # standing: an upright dwell that is slow, or that lies between two posture passages
    # (between two rises or squats the subject stands for half a second while the legs
    # still move; MotionTimeline.slow says which samples are slow)
    stand_len = win_samples(STANDING_MIN_S, rate_hz)
    codes[_min_runs(upright & (f.slow | _between_passages(upright, f.posture)), stand_len)] = CODE[
        "standing"
    ]
    codes[_min_runs(upright & f.quiet, min_len)] = CODE["quiet-standing"]
    codes[f.posture["seated"]] = CODE["sitting"]
    gait = f.gait_codes > 0
    codes[gait] = f.gait_codes[gait]
    for a, b, _ in f.turns:
        codes[a:b] = CODE["turn"]
    for lab in ("squat", "sit-to-stand", "stand-to-sit", "jump"):
        codes[f.jump if lab == "jump" else f.posture[lab]] = CODE[lab]
    codes[~valid] = CODE["unknown"]
    for lab, length in (("standing", stand_len), ("quiet-standing", min_len)):
        m = codes == CODE[lab]
        codes[m & ~_min_runs(m, length)] = CODE["unknown"]
    return codes


# ------------------------------------------------------------------------------ windows


def _med(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def _gait_detail(f: _Features, a: int, b: int, rate_hz: float) -> str:
    pk = f.peaks[(f.peaks >= a) & (f.peaks < b)]
    return (
        f"{max(pk.size - 1, 0)} strides, cadence {_med(f.cadence[a:b]):.0f} steps/min, "
        f"swing peaks {_med(f.swing[pk]):.1f} rad/s"
    )


def _passage_detail(f: _Features, a: int, b: int, rate_hz: float) -> str:
    k = f.knee[a:b][np.isfinite(f.knee[a:b])]
    rng = float(np.ptp(k)) if k.size else float("nan")
    return (
        f"thigh {f.thigh[a]:.0f} -> {f.thigh[b - 1]:.0f} deg (peak {np.nanmax(f.thigh[a:b]):.0f}),"
        f" knee excursion {rng:.0f} deg, {(b - a) / rate_hz:.1f} s"
    )


def _turn_detail(f: _Features, a: int, b: int, rate_hz: float) -> str:
    h = np.nan_to_num(f.heading[a:b])
    return f"heading change {h.sum() / rate_hz:+.0f} deg (peak {np.abs(h).max():.0f} deg/s)"


def _jump_detail(f: _Features, a: int, b: int, rate_hz: float) -> str:
    inside = (f.takeoff >= a) & (f.landing <= b)
    dur = (f.landing[inside] - f.takeoff[inside]) / rate_hz
    fl = ", ".join(f"{d:.2f}" for d in dur)
    peak = max(float(np.nanmax(x[a:b])) for x in f.force) / G_M_S2 if f.force else np.nan
    return f"flight(s) {fl} s; peak specific force {peak:.1f} g"


def _posture_detail(f: _Features, a: int, b: int, rate_hz: float) -> str:
    return f"thigh {_med(f.thigh[a:b]):.0f} deg, shank {_med(f.shank[a:b]):.0f} deg from vertical"


_DETAIL = {
    "walking": _gait_detail,
    "running": _gait_detail,
    "sit-to-stand": _passage_detail,
    "stand-to-sit": _passage_detail,
    "squat": _passage_detail,
    "turn": _turn_detail,
    "jump": _jump_detail,
    "sitting": _posture_detail,
    "quiet-standing": _posture_detail,
    "standing": _posture_detail,
}


def _windows(codes: np.ndarray, f: _Features, rate_hz: float) -> tuple:
    """Runs of one label as ``(start_s, end_s, label, detail)``."""
    out = []
    with np.errstate(invalid="ignore"):
        for a, b in zip(*label_runs(codes), strict=True):
            lab = LABELS[int(codes[a])]
            det = _DETAIL[lab](f, int(a), int(b), rate_hz) if lab in _DETAIL else ""
            out.append((float(a) / rate_hz, float(b) / rate_hz, lab, det))
    return tuple(out)


def _events(codes: np.ndarray, f: _Features, rate_hz: float) -> dict:
    """Event times (s) of the :class:`MotionTimeline` (its docstring)."""
    gait = np.isin(codes, [CODE["walking"], CODE["running"], CODE["turn"]])
    jump = codes == CODE["jump"]
    inside = np.array(
        [
            jump[s] and jump[min(e, codes.size - 1)]
            for s, e in zip(f.takeoff, f.landing, strict=True)
        ],
        bool,
    )
    rise = [p.end for p in f.passages if p.label == "sit-to-stand"]
    sit = [p.start for p in f.passages if p.label == "stand-to-sit"]
    pk = f.peaks[gait[f.peaks]] if f.peaks.size else f.peaks

    def sec(idx):
        return tuple(float(i) / rate_hz for i in idx)

    return {
        "swing_peak_s": sec(pk),
        "takeoff_s": sec(f.takeoff[inside] if inside.size else []),
        "landing_s": sec(f.landing[inside] if inside.size else []),
        "rise_s": sec(rise),
        "sit_s": sec(sit),
    }


def classify_motion(inputs: MotionInputs, rate_hz: float) -> MotionTimeline:
    """Label every sample of a recording with a motion class (module docstring, docs/motion.md).

    ``inputs`` (:class:`MotionInputs`) at ``rate_hz`` (Hz, evenly sampled). Uses only
    sign-free features, so that it can run before the flexion sign and the datum are decided
    (McGrath et al. 2018, section 2: the PCA axis has an arbitrary sign and eq. 3 an arbitrary
    zero). Samples with a missing gyroscope, vertical or angle are "unknown", as is every
    sample no class fits. Deterministic; vectorised (loops run over events only).
    """
    rate = float(rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate_hz must be positive, got {rate_hz!r}")
    valid = np.isfinite(np.asarray(inputs.theta_deg, float))
    for v in (inputs.gyro_a_rad_s, inputs.gyro_b_rad_s, inputs.up_a, inputs.up_b):
        valid &= finite_rows(np.asarray(v, float))
    f = _features(inputs, rate)
    codes = _assemble(f, valid, rate)
    return MotionTimeline(
        rate_hz=rate,
        codes=codes,
        windows=_windows(codes, f, rate),
        events=_events(codes, f, rate),
        thigh_inclination_deg=f.thigh,
        shank_inclination_deg=f.shank,
        cadence_spm=np.where(f.gait_codes > 0, f.cadence, np.nan),
        notes=f.notes,
        slow=f.slow,
    )
