"""The file's own orientation, checked against the sensor's raw signals before it is used.

The paper's method (section 2) combines each sensor's gyroscope (the PCA of eq. 1, in the
sensor frame) with its orientation (eqs. 2-3, sensor -> global), so both must be of **one**
frame, and the global frame must be Z up for the vertical, the motion classes and the datum
(docs/architecture.md, conventions). A file does not always keep that promise:

* an exporter may store a *segment* orientation (the sensor-to-segment alignment applied)
  beside the raw gyroscope and accelerometer of the *sensor* (qmt's full-body example: the
  stored quaternions' rates equal the gyroscope's only after a constant rotation of 89-160 deg);
* an Earth frame may be north-east-down or Y up (an export option of several vendors).

:func:`check_onboard` tests both from the signals alone:

1. **Frame.** The orientation's body-frame rate ``w_q`` (central difference,
   :func:`analysis.core.kinematics.rotations.body_angular_velocity`) must equal the gyroscope ``g``. The
   constant rotation ``C`` with ``w_q ~ C g`` (:func:`analysis.core.kinematics.rotations.frame_alignment`,
   Kabsch 1976) is fitted at the sample offsets -1 to +1 in half samples (an exporter's
   orientation may lag its raw samples; a recording longer than :data:`FIT_MAX_SAMPLES` on
   that many samples in blocks spread evenly over it), and the residuals are relative to the gyroscope's
   RMS. A residual up to :data:`MAX_RESIDUAL_FRACTION` without ``C``, and a ``C`` within
   :data:`MAX_SAME_FRAME_DEG` of identity or gaining less than :data:`MIN_GAIN`: one frame,
   nothing done. A larger ``C`` that gains at least that and brings the residual under the
   bound, with rotation about more than one axis (:data:`MIN_SPREAD`):
   the orientation is taken of the sensor frame as ``D_G_S = D_G_O C`` (realigned, said in a
   note). Without that spread ``C`` is not determined about the dominant axis (undetermined:
   a warning, nothing changed). Otherwise the orientation does not follow the gyroscope: a
   warning, and the recording's result should not be trusted
   with ``onboard`` (a raw-signal option, :mod:`analysis.core.sensors.orientation`, is named).
2. **Earth vertical** (with accelerometers). Over a recording the sensor's linear acceleration
   averages out (to ``dv / T``: zero from rest to rest), so the mean of ``D_G_S f`` (``f`` the
   specific force) is ``g`` times the global frame's up. The two sensors' means must point
   within :data:`MAX_UP_DISAGREEMENT_DEG` of each other (else a warning: a diverging filter,
   or no common frame). An up more than :data:`MAX_UP_TILT_DEG` from +Z and within
   :data:`MAX_UP_AXIS_DEG` of another signed axis (-Z of a north-east-down frame, +Y of a Y-up
   one) is that convention: both orientations are turned by the exact rotation taking that
   axis to +Z (the relative orientation, hence the angle, is unchanged). An up between axes is
   a warning and is not corrected.

A check that cannot be made (no gyroscope motion, too few samples) says so and changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.kinematics.linalg import finite_rows
from analysis.core.kinematics.rotations import (
    body_angular_velocity,
    frame_alignment,
    matrix_to_quat_wxyz,
    quat_wxyz_to_matrix,
)
from analysis.core.kinematics.vertical import G_M_S2

__all__ = [
    "MAX_RESIDUAL_FRACTION",
    "MAX_SAME_FRAME_DEG",
    "MIN_SPREAD",
    "MIN_GAIN",
    "MIN_GYRO_RMS_RAD_S",
    "MAX_UP_TILT_DEG",
    "MAX_UP_DISAGREEMENT_DEG",
    "UP_MAGNITUDE_RANGE",
    "MAX_UP_AXIS_DEG",
    "FrameCheck",
    "OnboardCheck",
    "FIT_MAX_SAMPLES",
    "FIT_BLOCK_SAMPLES",
    "check_frame",
    "check_onboard",
    "fit_blocks",
]

#: largest RMS of ``w_q - C g`` as a fraction of the gyroscope's RMS for the two to be one
#: frame. Measured (bench/imu_eval.py's recordings, central differences at the best offset):
#: 0.00-0.07 on OpenSim's Xsens, OpenSense and APDM files; qmt's segment quaternions 0.08-0.10
#: after their constant rotation and 1.2-1.5 before it
MAX_RESIDUAL_FRACTION = 0.2
#: a fitted ``C`` this close to identity is one frame (deg; the same files give 0.0-0.5 deg)
MAX_SAME_FRAME_DEG = 5.0
#: a fitted ``C`` must lower the residual by this much (fraction of the gyroscope RMS) to be
#: taken: about a weakly excited axis a noisy fit can turn far without changing the residual
MIN_GAIN = 0.05
#: second over first eigenvalue of the gyroscope's second moment below which ``C`` is not
#: determined about the dominant rotation axis (a pendulum, a hinge test rig)
MIN_SPREAD = 0.005
#: gyroscope RMS (rad/s) below which there is too little rotation to check the frame
MIN_GYRO_RMS_RAD_S = 0.1
#: a global up (from the accelerometers) further than this from +Z is another convention (deg;
#: a recording's mean linear acceleration tilts it by atan(dv / T / g), 17 deg for a sprint
#: start from rest to 9 m/s in 3 s, so a smaller tilt is left alone)
MAX_UP_TILT_DEG = 45.0
#: the two sensors' global ups must agree within this (deg) to be one common frame
MAX_UP_DISAGREEMENT_DEG = 10.0
#: the mean specific force in G must be this fraction of g for the up to be read from it
UP_MAGNITUDE_RANGE = (0.8, 1.2)
#: the signed axes a global frame's up can be along by convention (besides +Z): NED's -Z, a
#: Y-up or X-up lab; a measured up within :data:`MAX_UP_AXIS_DEG` of one is snapped to it
_AXES = np.vstack([np.eye(3), -np.eye(3)])
MAX_UP_AXIS_DEG = 20.0
#: sample offsets (in samples) of the gyroscope tried against the orientation's rate
_OFFSETS = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: the frame fit of a longer recording uses this many samples, in :data:`FIT_BLOCK_SAMPLES`
#: blocks spread evenly over it: ``C`` is one constant rotation, which a few thousand samples
#: of motion determine, and the residuals are RMS ratios that an even subsample estimates
#: without bias (a day-long file: 11 M samples, issue 26)
FIT_MAX_SAMPLES = 32_768
#: contiguous samples per block of the subsampled fit (the central difference and the half-
#: sample offsets need neighbours: each block carries one more sample on either side)
FIT_BLOCK_SAMPLES = 128


@dataclass(frozen=True)
class FrameCheck:
    """One sensor's orientation against its gyroscope (module docstring, step 1).

    verdict : "same frame", "realigned", "undetermined" (another frame, but a rotation about
        one axis cannot fix which), "does not follow the gyroscope" or "not checked".
    c_o_s : (3, 3) rotation sensor frame -> the orientation's body frame (identity unless
        realigned).
    rotation_deg, residual_fraction, aligned_fraction, offset_samples, spread : the fit's
        figures (NaN when not checked): angle of ``C``, RMS residual without and with ``C``
        over the gyroscope's RMS, the best offset, and the eigenvalue ratio of the spread test.
    """

    verdict: str
    c_o_s: np.ndarray
    rotation_deg: float = float("nan")
    residual_fraction: float = float("nan")
    aligned_fraction: float = float("nan")
    offset_samples: float = float("nan")
    spread: float = float("nan")

    def info(self) -> dict:
        """The figures as JSON-serialisable numbers (rounded for a sidecar; None when not
        checked)."""
        return {
            "verdict": self.verdict,
            "rotation_deg": _num(self.rotation_deg, 2),
            "residual_fraction": _num(self.residual_fraction, 4),
            "aligned_fraction": _num(self.aligned_fraction, 4),
            "offset_samples": _num(self.offset_samples, 1),
        }


def _num(x: float, digits: int) -> float | None:
    """``x`` rounded, or None when it is not a finite number (strict JSON has no NaN)."""
    return round(float(x), digits) if np.isfinite(x) else None


@dataclass(frozen=True)
class OnboardCheck:
    """Both sensors' checked orientations (:func:`check_onboard`).

    q_thigh_wxyz, q_shank_wxyz : (N, 4) sensor -> global (Z up), after any correction.
    thigh, shank : each sensor's :class:`FrameCheck`.
    up : the global up's figures before correction, deg: ``ups_apart_deg`` (the two sensors'
        ups) and ``up_tilt_deg`` (their mean from +Z); empty without accelerometers or when
        the mean specific force is not near g.
    notes : what was corrected (one line each); warnings : what could not be trusted.
    up_rotation : (3, 3) the rotation of the global frame applied to both (step 2), or None.
    The corrected orientation of a sensor is ``up_rotation @ D_file @ check.c_o_s`` (a
    realigned frame; identity otherwise), so that a recording read in pieces gets the
    corrections of the check made on its informative windows (:mod:`analysis.core.daylong`).
    d_thigh, d_shank : (N, 3, 3) the orientation matrices of ``q_thigh_wxyz``/``q_shank_wxyz``
        when nothing was corrected (the file's quaternions, converted once for the check), so
        that the method need not convert them again; None otherwise, and once the method has
        taken them (:func:`analysis.core.estimate.flexion_from_imus`).
    """

    q_thigh_wxyz: np.ndarray
    q_shank_wxyz: np.ndarray
    thigh: FrameCheck
    shank: FrameCheck
    up: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    up_rotation: np.ndarray | None = None
    d_thigh: np.ndarray | None = field(default=None, repr=False)
    d_shank: np.ndarray | None = field(default=None, repr=False)

    def corrected(self, name: str, d_file: np.ndarray) -> np.ndarray:
        """The corrected orientation matrices (N, 3, 3) of sensor ``name`` ("thigh" or
        "shank") from the file's ``d_file`` (N, 3, 3): the check's constant rotations."""
        fc = self.thigh if name == "thigh" else self.shank
        d = d_file @ fc.c_o_s if fc.verdict == "realigned" else d_file
        return d if self.up_rotation is None else self.up_rotation @ d

    def info(self) -> dict:
        return {
            "thigh": self.thigh.info(),
            "shank": self.shank.info(),
            **{k: _num(v, 2) for k, v in self.up.items()},
        }


def _at(g: np.ndarray, s: int) -> np.ndarray:
    """``x[k] = g[k + s]`` (NaN where ``k + s`` is outside the series)."""
    x = np.full_like(g, np.nan)
    if s >= 0:
        x[: g.shape[0] - s] = g[s:]
    else:
        x[-s:] = g[: g.shape[0] + s]
    return x


def _shifted(g: np.ndarray, offset: float) -> np.ndarray:
    """``g`` at ``k + offset`` samples (whole offsets shift, halves average two neighbours)."""
    lo = int(np.floor(offset))
    return _at(g, lo) if offset == lo else 0.5 * (_at(g, lo) + _at(g, lo + 1))


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(v**2, axis=1)))) if v.size else float("nan")


def _off_gaps(w: np.ndarray, time_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """``w`` with NaN at the samples next to a clock gap (a step over 1.5 sample periods: a
    dropout, whose orientation increment is no angular velocity)."""
    gap = np.diff(np.asarray(time_s, float)) > 1.5 / float(rate_hz)
    bad = np.concatenate([[False], gap]) | np.concatenate([gap, [False]])
    return np.where(bad[:, None], np.nan, w)


def check_frame(
    time_s: np.ndarray, quat_wxyz: np.ndarray, gyro_rad_s: np.ndarray, rate_hz: float
) -> FrameCheck:
    """Step 1 of the module docstring for one sensor: the file's (N, 4) scalar-first
    quaternions (to the global frame) and the (N, 3) body-frame gyroscope (rad/s) at the (N,)
    sample times ``time_s`` (s) of a clock at ``rate_hz`` (samples next to a gap are left out;
    no gyroscope: not checked)."""
    n = np.asarray(quat_wxyz).shape[0]
    if fit_blocks(n) is not None:
        return _frame_fit(time_s, None, gyro_rad_s, rate_hz, quat_wxyz)
    return _frame_fit(
        time_s, quat_wxyz_to_matrix(np.asarray(quat_wxyz, float)), gyro_rad_s, rate_hz
    )


def fit_blocks(n: int) -> np.ndarray | None:
    """Sample indices of the subsampled frame fit of an ``n``-sample recording: (blocks,
    :data:`FIT_BLOCK_SAMPLES` + 2) evenly spread, each with one neighbour on either side; None
    when ``n`` is at most :data:`FIT_MAX_SAMPLES` (all samples are fitted)."""
    if n <= FIT_MAX_SAMPLES:
        return None
    width = FIT_BLOCK_SAMPLES + 2
    starts = np.linspace(0, n - width, FIT_MAX_SAMPLES // FIT_BLOCK_SAMPLES).astype(np.int64)
    return starts[:, None] + np.arange(width)


def _subsample(time_s, quat_wxyz, gyro_rad_s, blocks: np.ndarray):
    """The fit's samples of :func:`fit_blocks`, blocks joined by one NaN row (so neither the
    orientation's rate nor a shifted gyroscope reaches across a join): (time_s, D_G_O, gyro,
    edge) with ``edge`` True at each block's outer samples (neighbours only)."""
    nb, width = blocks.shape
    idx = np.concatenate([blocks, np.full((nb, 1), -1)], axis=1).ravel()
    sep = idx < 0
    pick = np.where(sep, 0, idx)
    t = np.where(sep, np.nan, np.asarray(time_s, float)[pick])
    q = np.asarray(quat_wxyz, float)[pick]
    q[sep] = np.nan
    g = np.asarray(gyro_rad_s, float)[pick]
    g[sep] = np.nan
    pos = np.tile(np.arange(width + 1), nb)
    return t, quat_wxyz_to_matrix(q), g, (pos == 0) | (pos == width - 1)


def _frame_fit(time_s, d_g_o, gyro_rad_s, rate_hz: float, quat_wxyz=None) -> FrameCheck:
    """:func:`check_frame` on the orientation as (N, 3, 3) matrices (converted once by the
    caller), or, when the recording is longer than :data:`FIT_MAX_SAMPLES` and ``quat_wxyz``
    is given, on the blocks of :func:`fit_blocks` (``d_g_o`` unused then)."""
    if gyro_rad_s is None:
        return FrameCheck("not checked", np.eye(3))
    blocks = None if quat_wxyz is None else fit_blocks(np.asarray(gyro_rad_s).shape[0])
    if blocks is None:
        w_q = _off_gaps(body_angular_velocity(d_g_o, rate_hz), time_s, rate_hz)
        g = np.asarray(gyro_rad_s, float)
    else:
        t_sub, d_sub, g, edge = _subsample(time_s, quat_wxyz, gyro_rad_s, blocks)
        w_q = _off_gaps(body_angular_velocity(d_sub, rate_hz), t_sub, rate_hz)
        w_q[edge] = np.nan
    ok = finite_rows(w_q) & finite_rows(g)
    scale = _rms(g[ok])
    if ok.sum() < 10 or not scale >= MIN_GYRO_RMS_RAD_S:
        return FrameCheck("not checked", np.eye(3))
    fits = []
    for off in _OFFSETS:  # five offsets
        gs = _shifted(g, off)
        m = ok & finite_rows(gs)
        c = frame_alignment(gs[m], w_q[m])
        fits.append((_rms(w_q[m] - gs[m] @ c.T) / scale, _rms(w_q[m] - gs[m]) / scale, off, c))
    aligned, plain, off, c = min(fits, key=lambda f: f[0])
    rot = float(np.degrees(Rotation.from_matrix(c).magnitude()))
    ev = np.linalg.eigvalsh(g[ok].T @ g[ok])
    spread = float(ev[1] / ev[2]) if ev[2] > 0 else 0.0
    small = rot <= MAX_SAME_FRAME_DEG or plain - aligned < MIN_GAIN
    if plain <= MAX_RESIDUAL_FRACTION and small:
        verdict, c = "same frame", np.eye(3)
    elif aligned <= MAX_RESIDUAL_FRACTION and spread >= MIN_SPREAD and not small:
        verdict = "realigned"
    elif aligned <= MAX_RESIDUAL_FRACTION and not small:
        verdict, c = "undetermined", np.eye(3)
    else:
        verdict, c = "does not follow the gyroscope", np.eye(3)
    return FrameCheck(verdict, c, rot, plain, aligned, off, spread)


def _global_up(d_g_s: np.ndarray, acc_m_s2: np.ndarray) -> np.ndarray | None:
    """Mean specific force in G over the recording, in units of g (None if not finite)."""
    f = np.einsum("kij,kj->ki", d_g_s, np.asarray(acc_m_s2, float))
    ok = finite_rows(f)
    return f[ok].mean(axis=0) / G_M_S2 if ok.sum() >= 10 else None


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    c = float(u @ v) / float(np.linalg.norm(u) * np.linalg.norm(v))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _to_z(axis_up: np.ndarray) -> np.ndarray:
    """The rotation of G taking the signed unit axis ``axis_up`` to +Z (exact, a permutation)."""
    z = np.array([0.0, 0.0, 1.0])
    if axis_up @ z < -0.5:  # -Z: half a turn about X
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(axis_up, z)
    return Rotation.from_rotvec(np.pi / 2 * k / np.linalg.norm(k)).as_matrix().round(12)


def _up_correction(d_a, d_b, acc_a, acc_b) -> tuple[np.ndarray | None, dict, str | None]:
    """Step 2: the rotation of G that takes its up to +Z (or None), the figures (the ups'
    disagreement and tilt from +Z, deg) and a warning when the ups cannot be trusted."""
    if acc_a is None or acc_b is None:
        return None, {}, None
    ua, ub = _global_up(d_a, acc_a), _global_up(d_b, acc_b)
    lo, hi = UP_MAGNITUDE_RANGE
    if ua is None or ub is None or not all(lo <= float(np.linalg.norm(u)) <= hi for u in (ua, ub)):
        return None, {}, None
    up = (ua + ub) / np.linalg.norm(ua + ub)
    fig = {"ups_apart_deg": _angle_deg(ua, ub), "up_tilt_deg": _angle_deg(up, _AXES[2])}
    if fig["ups_apart_deg"] > MAX_UP_DISAGREEMENT_DEG:
        return (
            None,
            fig,
            (
                f"the two sensors' onboard orientations disagree on the vertical by "
                f"{fig['ups_apart_deg']:.0f} deg (mean specific force in the global frame): a "
                "diverging filter, or frames that are not one common frame; use a raw-signal "
                "orientation (vqf-offline or vqf6d-heading)"
            ),
        )
    if fig["up_tilt_deg"] <= MAX_UP_TILT_DEG:
        return None, fig, None
    near = [a for a in _AXES if _angle_deg(up, a) <= MAX_UP_AXIS_DEG]
    if not near:
        return (
            None,
            fig,
            (
                f"the onboard orientations' global frame has its vertical {fig['up_tilt_deg']:.0f} "
                "deg from +Z and along no axis (mean specific force in that frame): not corrected; "
                "use a raw-signal orientation (vqf-offline or vqf6d-heading)"
            ),
        )
    return _to_z(near[0]), fig, None


def check_onboard(thigh, shank, rate_hz: float) -> OnboardCheck:
    """Both sensors' onboard orientations checked and, where the module docstring says so,
    corrected. ``thigh``, ``shank`` : :class:`analysis.core.sensors.imu.ImuSeries` with ``quat_wxyz``,
    on one uniform clock at ``rate_hz`` (paired samples)."""
    checks, mats, notes, warns = [], [], [], []
    for name, s in (("thigh", thigh), ("shank", shank)):
        d_file = quat_wxyz_to_matrix(np.asarray(s.quat_wxyz, float))
        fc = _frame_fit(s.time_s, d_file, s.gyro_rad_s, rate_hz, s.quat_wxyz)
        d = d_file @ fc.c_o_s if fc.verdict == "realigned" else d_file  # else C is identity
        if fc.verdict == "realigned":
            notes.append(
                f"the {name} sensor's onboard orientation is of a frame {fc.rotation_deg:.0f} "
                "deg from its gyroscope's (a sensor-to-segment alignment applied?): its rate "
                "matches the gyroscope only after a constant rotation"
                f" (residual {fc.residual_fraction:.2f} -> "
                f"{fc.aligned_fraction:.2f} of the gyroscope RMS), so the orientation is taken "
                "of the sensor frame through that rotation"
            )
        elif fc.verdict == "undetermined":
            warns.append(
                f"the {name} sensor's onboard orientation is of another frame than its "
                f"gyroscope (residual {fc.residual_fraction:.2f} of the gyroscope RMS), and its "
                "motion, about one axis, does not determine the rotation between them: results "
                "with the onboard orientation (MethodOptions.orientation 'onboard') are not to be "
                "trusted; use a raw-signal orientation ('vqf-offline' or 'vqf6d-heading')"
            )
        elif fc.verdict == "does not follow the gyroscope":
            warns.append(
                f"the {name} sensor's onboard orientation does not follow its gyroscope "
                f"(residual {fc.aligned_fraction:.2f} of the gyroscope RMS after the best "
                "constant rotation): results with the onboard orientation "
                "(MethodOptions.orientation 'onboard') are not to be trusted; use a raw-signal "
                "orientation ('vqf-offline' or 'vqf6d-heading')"
            )
        checks.append(fc)
        mats.append(d)
    e, up, warn = _up_correction(mats[0], mats[1], thigh.acc_m_s2, shank.acc_m_s2)
    if warn:
        warns.append(warn)
    if e is not None:
        mats = [e @ d for d in mats]
        notes.append(
            f"the onboard orientations' global frame has its vertical {up['up_tilt_deg']:.0f} deg "
            "from +Z (mean specific force in that frame: another axis convention, e.g. NED): "
            "both are turned so that Z is up (the knee angle does not change)"
        )
    if not notes and e is None:  # nothing corrected: the file's quaternions, bit for bit
        qa, qb = np.asarray(thigh.quat_wxyz, float), np.asarray(shank.quat_wxyz, float)
        return OnboardCheck(
            qa, qb, checks[0], checks[1], up, (), tuple(warns), None, mats[0], mats[1]
        )
    qa, qb = (matrix_to_quat_wxyz(d) for d in mats)
    return OnboardCheck(qa, qb, checks[0], checks[1], up, tuple(notes), tuple(warns), e)
