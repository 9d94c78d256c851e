"""A reference motion timeline from OpenSim inverse-kinematics coordinates (docs/motion.md).

The motion classes of :mod:`analysis.core.motion.classify` are checked against real
recordings whose expert OpenSim IK (``.mot``) is known. This module labels each sample of
such a recording from the **whole-body kinematics of the IK**, signals the classifier never
sees (it has only a thigh and a shank sensor): the pelvis's height, vertical acceleration,
horizontal speed, tilt and rotation, and both hips' and knees' angles. The rule, each
threshold with its reason:

* **flight**: the pelvis is ballistic, its vertical acceleration (IK ``pelvis_ty``, twice
  differentiated after a :data:`LOWPASS_HZ` low-pass) below :data:`FLIGHT_MAX_ACC_G` g for at
  least :data:`FLIGHT_MIN_S` (in stance the legs hold it; walking's pelvis stays within about
  +-0.3 g, Perry & Burnfield 2010);
* **gait**: the hips alternate, ``hip_flexion_r - hip_flexion_l`` (less its median over the
  recording: an asymmetric posture is no alternation) reaches +-:data:`GAIT_MIN_ALTERNATION_DEG`
  / 2 both ways within :data:`GAIT_WINDOW_S` (walking swings each hip about 40 deg in
  antiphase; standing, sitting, squats and two-footed jumps move both hips together; a step
  off a box leads with one leg, one way only); gait with flights between its steps is **running**, else **walking** (running is
  gait with an aerial phase, Novacheck 1998);
* **jump**: a flight outside gait, with :data:`JUMP_MARGIN_S` before it and the landing after
  it, until the legs are straight again after the landing's deepest flexion (or the recording
  ends);
* **sitting**: both knees and the mean hip flexed at least :data:`SIT_MIN_FLEXION_DEG`, the
  trunk not leaning forward (``pelvis_tilt`` above :data:`SIT_MIN_PELVIS_TILT_DEG`: the seat
  carries the pelvis, whereas a squat's bottom and a rise lean forward) and the pelvis still
  (vertical speed below :data:`STILL_MAX_M_S`) for at least :data:`SIT_MIN_S`;
* **standing**: both knees below :data:`UP_MAX_KNEE_DEG` and the mean hip below
  :data:`UP_MAX_HIP_DEG` (legs nearly straight under an upright trunk);
* **rising** / **lowering**: from a sitting run to the next standing sample, and from the last
  standing sample to a sitting run (a sit-to-stand and a stand-to-sit); from sitting back to
  sitting without standing, rising up to the pelvis's highest point and lowering after it;
* **squatting**: an excursion from standing back to standing that flexes a knee past
  :data:`SQUAT_MIN_KNEE_DEG` and holds no sitting;
* **turning**: the pelvis's rotation rate (``pelvis_rotation``, low-passed at
  :data:`TURN_LOWPASS_HZ`) at least :data:`TURN_MIN_RATE_DEG_S` over a run that turns at
  least :data:`TURN_MIN_DEG` (the usual minimum of turn detection, El-Gohary et al. 2014);
* anything else is **unknown**, not forced.

Priority where they overlap: jump, running, walking, turning (a turn while walking is a
turn), rising / lowering, squatting, sitting, standing.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d
from scipy.signal import butter, sosfiltfilt

from analysis.core.motion.features import true_runs as _runs

__all__ = [
    "ANNOTATION_LABELS",
    "REQUIRED_COORDINATES",
    "annotate_ik",
    "annotation_windows",
    "LOWPASS_HZ",
]

#: the reference labels; a sample's code is its index here ("unknown" = 0)
ANNOTATION_LABELS = (
    "unknown",
    "standing",
    "sitting",
    "rising",
    "lowering",
    "squatting",
    "jump",
    "walking",
    "running",
    "turning",
)
_CODE = {name: i for i, name in enumerate(ANNOTATION_LABELS)}

#: IK coordinates the rule reads (OpenSim gait-model names; metres and degrees)
REQUIRED_COORDINATES = (
    "pelvis_ty",
    "pelvis_tilt",
    "pelvis_rotation",
    "hip_flexion_r",
    "hip_flexion_l",
    "knee_angle_r",
    "knee_angle_l",
)

#: low-pass (Hz, zero phase) of every coordinate before differentiating: whole-body motion is
#: below it; IK noise twice differentiated is not
LOWPASS_HZ = 6.0
#: flight: pelvis vertical acceleration below this (g) for at least FLIGHT_MIN_S (free fall is
#: -1 g; the margin absorbs the pelvis's own rotation and the low-pass; the top of a fast
#: sit-to-stand decelerates the pelvis at up to ~0.75 g, the real trials of docs/motion.md)
FLIGHT_MAX_ACC_G = -0.8
FLIGHT_MIN_S = 0.06
#: gait: the hips' alternation spans this (deg) within GAIT_WINDOW_S (s)
GAIT_MIN_ALTERNATION_DEG = 30.0
GAIT_WINDOW_S = 1.2
#: jump window before the first flight (s): the countermovement or the step off a box
JUMP_MARGIN_S = 0.3
#: sitting: knees and hip flexed at least this (deg; ~90 on a chair), trunk not leaning
#: forward (pelvis tilt above this, deg, in the models' sign: forward lean is negative), pelvis
#: still (m/s) for at least SIT_MIN_S (s)
SIT_MIN_FLEXION_DEG = 60.0
SIT_MIN_PELVIS_TILT_DEG = -15.0
STILL_MAX_M_S = 0.1
SIT_MIN_S = 0.3
#: standing: knees below this and the mean hip below UP_MAX_HIP_DEG (deg)
UP_MAX_KNEE_DEG = 30.0
UP_MAX_HIP_DEG = 45.0
#: squatting: a knee flexes past this (deg) between two standing samples
SQUAT_MIN_KNEE_DEG = 45.0
#: turning: pelvis rotation rate (deg/s) low-passed at TURN_LOWPASS_HZ, turning TURN_MIN_DEG
TURN_LOWPASS_HZ = 0.8
TURN_MIN_RATE_DEG_S = 30.0
TURN_MIN_DEG = 45.0
_G = 9.80665


def _lowpass(x: np.ndarray, cutoff_hz: float, rate_hz: float) -> np.ndarray:
    sos = butter(2, min(cutoff_hz, 0.4 * rate_hz), fs=rate_hz, output="sos")
    return sosfiltfilt(sos, x) if x.size > 15 else x


def _min_runs(mask: np.ndarray, n: int) -> np.ndarray:
    out = np.asarray(mask, bool).copy()
    for a, b in zip(*_runs(out), strict=True):
        if b - a < n:
            out[a:b] = False
    return out


def _flights(ty_m: np.ndarray, rate_hz: float) -> np.ndarray:
    acc_g = np.gradient(np.gradient(ty_m)) * rate_hz**2 / _G
    return _min_runs(acc_g < FLIGHT_MAX_ACC_G, max(1, round(FLIGHT_MIN_S * rate_hz)))


def _gait(hip_r: np.ndarray, hip_l: np.ndarray, rate_hz: float) -> np.ndarray:
    alt = hip_r - hip_l
    alt = alt - np.median(alt)
    w = max(3, round(GAIT_WINDOW_S * rate_hz))
    half = 0.5 * GAIT_MIN_ALTERNATION_DEG
    hi = maximum_filter1d(alt, w, mode="nearest") >= half
    lo = minimum_filter1d(alt, w, mode="nearest") <= -half
    return hi & lo


def _turning(rot_deg: np.ndarray, rate_hz: float) -> np.ndarray:
    rate = _lowpass(
        np.gradient(np.unwrap(rot_deg, period=360.0)) * rate_hz, TURN_LOWPASS_HZ, rate_hz
    )
    out = np.zeros(rot_deg.size, bool)
    for sign in (1.0, -1.0):
        for a, b in zip(*_runs(sign * rate >= TURN_MIN_RATE_DEG_S), strict=True):
            if abs(rate[a:b].sum()) / rate_hz >= TURN_MIN_DEG:
                out[a:b] = True
    return out


def annotate_ik(time_s: np.ndarray, coords: Mapping[str, np.ndarray]) -> np.ndarray:
    """(N,) int8 codes into :data:`ANNOTATION_LABELS`, one per sample of an IK result.

    ``time_s`` (N,) evenly sampled times (s); ``coords`` the :data:`REQUIRED_COORDINATES`
    (N,) each, ``pelvis_ty`` in metres (vertical axis of the model), angles in degrees, knee
    flexion positive. The rule and its thresholds are the module docstring's. Raises
    KeyError naming a missing coordinate, ValueError for fewer than 2 samples.
    """
    t = np.asarray(time_s, float)
    if t.size < 2:
        raise ValueError("annotate_ik needs at least 2 samples")
    missing = [c for c in REQUIRED_COORDINATES if c not in coords]
    if missing:
        raise KeyError(f"IK coordinate {missing[0]!r} missing")
    rate = float((t.size - 1) / (t[-1] - t[0]))
    c = {k: _lowpass(np.asarray(coords[k], float), LOWPASS_HZ, rate) for k in REQUIRED_COORDINATES}
    n = t.size
    knee = np.maximum(c["knee_angle_r"], c["knee_angle_l"])
    knee_min = np.minimum(c["knee_angle_r"], c["knee_angle_l"])
    hip = 0.5 * (c["hip_flexion_r"] + c["hip_flexion_l"])
    vy = np.gradient(c["pelvis_ty"]) * rate
    flight = _flights(c["pelvis_ty"], rate)
    gait = _gait(c["hip_flexion_r"], c["hip_flexion_l"], rate)
    up = (knee < UP_MAX_KNEE_DEG) & (hip < UP_MAX_HIP_DEG) & ~flight
    seated = (
        (knee_min >= SIT_MIN_FLEXION_DEG)
        & (hip >= SIT_MIN_FLEXION_DEG)
        & (c["pelvis_tilt"] > SIT_MIN_PELVIS_TILT_DEG)
        & (np.abs(vy) < STILL_MAX_M_S)
    )
    seated = _min_runs(seated, max(1, round(SIT_MIN_S * rate)))
    codes = np.zeros(n, np.int8)
    codes[up] = _CODE["standing"]
    codes[seated] = _CODE["sitting"]
    _passages(codes, up, seated, knee, c["pelvis_ty"])
    codes[_turning(c["pelvis_rotation"], rate)] = _CODE["turning"]
    _gait_codes(codes, gait, flight)
    _jumps(codes, flight & ~gait, up, knee, rate)
    return codes


def _passages(
    codes: np.ndarray, up: np.ndarray, seated: np.ndarray, knee: np.ndarray, ty: np.ndarray
) -> None:
    """Rising, lowering and squatting between the standing and sitting samples (in place); a
    sitting -> sitting excursion that never reaches standing (a rise that stops half-way) is
    rising up to the pelvis's highest point and lowering after it."""
    anchor = np.where(up, 1, np.where(seated, 2, 0))
    idx = np.nonzero(anchor)[0]
    for i, j in zip(idx[:-1], idx[1:], strict=True):  # loop over gaps between anchors
        if j - i <= 1:
            continue
        a, b = anchor[i], anchor[j]
        seg = slice(i + 1, j)
        if a == 2 and b == 1:
            codes[seg] = _CODE["rising"]
        elif a == 1 and b == 2:
            codes[seg] = _CODE["lowering"]
        elif a == 1 and b == 1 and knee[seg].max() >= SQUAT_MIN_KNEE_DEG:
            codes[seg] = _CODE["squatting"]
        elif a == 2 and b == 2:
            top = i + 1 + int(np.argmax(ty[seg]))
            codes[i + 1 : top] = _CODE["rising"]
            codes[top:j] = _CODE["lowering"]


def _gait_codes(codes: np.ndarray, gait: np.ndarray, flight: np.ndarray) -> None:
    for a, b in zip(*_runs(gait), strict=True):
        label = (
            "running" if flight[a:b].sum() >= 2 and _flight_count(flight[a:b]) >= 2 else "walking"
        )
        keep = codes[a:b] == _CODE["turning"]
        codes[a:b] = np.where(keep, codes[a:b], _CODE[label])


def _flight_count(mask: np.ndarray) -> int:
    return int(_runs(mask)[0].size)


def _jumps(
    codes: np.ndarray, flight: np.ndarray, up: np.ndarray, knee: np.ndarray, rate_hz: float
) -> None:
    """The jump window (in place): JUMP_MARGIN_S before the first flight to the first standing
    sample after the deepest knee flexion of the last landing (within a second of touch-down)."""
    starts, ends = _runs(flight)
    if starts.size == 0:
        return
    a = max(0, int(starts[0]) - round(JUMP_MARGIN_S * rate_hz))
    e = int(ends[-1])
    deepest = e + int(np.argmax(knee[e : e + max(1, round(rate_hz))]))
    after = np.nonzero(up[deepest:])[0]
    b = deepest + int(after[0]) if after.size else codes.size
    codes[a:b] = _CODE["jump"]


def annotation_windows(time_s: np.ndarray, codes: np.ndarray) -> list[tuple[float, float, str]]:
    """Runs of one label as ``(start_s, end_s, label)``, end exclusive (the time of the first
    sample after the run, or the last sample's time plus one period at the end)."""
    t = np.asarray(time_s, float)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    cut = np.nonzero(np.diff(codes) != 0)[0] + 1
    st = np.concatenate([[0], cut])
    en = np.concatenate([cut, [codes.size]])
    out = []
    for a, b in zip(st, en, strict=True):
        end = float(t[b]) if b < t.size else float(t[-1]) + dt
        out.append((float(t[a]), end, ANNOTATION_LABELS[int(codes[a])]))
    return out
