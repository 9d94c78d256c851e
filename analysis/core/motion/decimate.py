"""The motion classes at the cost they need: classified on decimated signals, mapped back.

The classes live below a few hertz (:mod:`analysis.core.motion.features` low-passes every
feature at 0.8-6 Hz before it thresholds it), so :func:`classify_motion_decimated` runs
:func:`analysis.core.motion.classify.classify_motion` unchanged on the inputs decimated by
``q`` to at least :data:`CLASSIFY_RATE_HZ` (a recording at 100 or 128 Hz: by 2), and returns a
:class:`~analysis.core.motion.classify.MotionTimeline` at the input's rate. The decimation is
anti-aliased (:func:`scipy.signal.resample_poly`, a linear-phase FIR low-pass at the new
Nyquist frequency): every ``q``-th sample alone folds content near the decimated rate (a foot
strike's, a strap's vibration) into the 0-6 Hz features (tests/core/motion/test_decimate.py
shakes both gyroscopes 4 Hz below it: 63-73 % agreement picked, over 99 % filtered). Block means
were tried first: their 6 % attenuation at the 6 Hz swing low-pass lost gait strides near the
2 rad/s swing threshold, and with them the long axes, on a cohort trial. Then:

* each sample takes the label of the nearest classified sample (a sample with a missing input is "unknown", as in the
  full-rate classifier); the windows are the runs of those labels, with the decimated
  windows' details;
* the events that a sign rule reads at a sample are refined at the full rate: each mid-swing
  peak to the largest shank rate about the knee axis within q samples of it, and the flights'
  take-off and landing found again on the full-rate specific force (only when the decimated
  timeline has a jump);
* the inclinations are interpolated to the full rate, the cadence and the slow samples (what
  the datum's standing evidence keeps) repeated.

The rules of the classes stay in ``features.py`` / ``classify.py``; this module only changes
the rate they run at. The method (:func:`analysis.core.flexion.knee_flexion`) still runs the
full-rate classifier: the decimated one does not yet meet the agreement the switch needs
(issue 26: >= 99 % of samples, identical signs, datums within 0.2 deg) on every recording. ``bench/motion_decimation.py`` measures the agreement with the
full-rate classifier (labels, sign verdicts, datums) on the synthetic motions, the cohort and
the real recordings; ``tests/core/motion/test_decimate.py`` checks it on the synthetic ones.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.signal import resample_poly

from analysis.core.kinematics.linalg import finite_rows
from analysis.core.motion.classify import MotionInputs, MotionTimeline, classify_motion
from analysis.core.motion.features import CODE, LABELS, flights, label_runs, unit, unwrapped

__all__ = ["CLASSIFY_RATE_HZ", "decimation_factor", "classify_motion_decimated"]

#: the lowest rate the classes are computed at (Hz), about 8 x the highest feature low-pass
#: (6 Hz). 30 Hz (5 x; a 128-Hz recording decimated by 4, 100 Hz by 3) was tried first:
#: bench/motion_decimation.py found labels down to 89.6 % of the full-rate classifier's and
#: datums 0.96 deg apart on the real recordings, against 98.2 % and 0.27 deg at 50 Hz (by 2);
#: a day's pieces then cost about 6 % more (the 24-h file: 14.4-15.5 s -> 15.6-16.3 s)
CLASSIFY_RATE_HZ = 50.0


def decimation_factor(rate_hz: float) -> int:
    """Decimation factor q: the largest integer keeping the rate at or above
    :data:`CLASSIFY_RATE_HZ` (1: the recording is classified as it is)."""
    return max(1, int(float(rate_hz) // CLASSIFY_RATE_HZ))


def _picked(x: np.ndarray | None, q: int) -> np.ndarray | None:
    """``x`` (N, ...) at every ``q``-th row (from the first), anti-aliased: a polyphase FIR
    low-pass at the new rate's Nyquist frequency (:func:`scipy.signal.resample_poly`, its
    default Kaiser window; linear phase, no delay), so that content above it (a foot strike's
    impact in a gyroscope) does not fold into the features' 0.8-6 Hz bands. Missing rows are
    bridged by straight lines for the filtering only (at the ends: held), and a decimated row
    whose sample, or a neighbour within ``q``, was missing is NaN again."""
    if x is None:
        return None
    x = np.asarray(x, float)
    flat = x.reshape(x.shape[0], -1)
    bad = ~finite_rows(flat)
    if bad.all():
        return x[::q]
    if bad.any():
        t, ok = np.arange(flat.shape[0]), ~bad
        flat = np.column_stack([np.interp(t, t[ok], c[ok]) for c in flat.T])
    out = resample_poly(flat, 1, q, axis=0, padtype="line")
    if bad.any():
        near = np.convolve(bad.astype(float), np.ones(2 * q + 1), mode="same") > 0
        out[near[::q]] = np.nan
    return out.reshape((out.shape[0],) + x.shape[1:])


def _decimated(inputs: MotionInputs, q: int) -> MotionInputs:
    return replace(
        inputs,
        gyro_a_rad_s=_picked(inputs.gyro_a_rad_s, q),
        gyro_b_rad_s=_picked(inputs.gyro_b_rad_s, q),
        up_a=_picked(inputs.up_a, q),
        up_b=_picked(inputs.up_b, q),
        theta_deg=_picked(unwrapped(inputs.theta_deg), q),
        acc_a_m_s2=_picked(inputs.acc_a_m_s2, q),
        acc_b_m_s2=_picked(inputs.acc_b_m_s2, q),
        gyro_lowpassed=None,  # the full rate's: the decimated features filter their own
    )


def _swing_peaks_s(peaks_s, inputs: MotionInputs, rate_hz: float, q: int) -> tuple:
    """Each decimated mid-swing peak moved to the full-rate sample of largest shank rate about
    the knee axis (in the peak's polarity) within ``q`` samples of it."""
    if not len(peaks_s):
        return ()
    y = np.asarray(inputs.gyro_b_rad_s, float) @ unit(inputs.axis_b)
    n = y.size
    start = np.rint(np.asarray(peaks_s, float) * rate_hz).astype(np.int64)
    idx = np.clip(start[:, None] + np.arange(-q, q + 1), 0, n - 1)
    seg = np.nan_to_num(y[idx], nan=0.0)
    centre = seg[:, q]
    pol = np.where(centre < 0, -1.0, 1.0)[:, None]
    best = idx[np.arange(idx.shape[0]), np.argmax(pol * seg, axis=1)]
    return tuple(float(k) / rate_hz for k in best)


def _flights_s(inputs: MotionInputs, codes: np.ndarray, rate_hz: float):
    """The flights' take-off and landing times (s) on the full-rate specific force, those whose
    take-off and landing samples are inside jump windows (as the full-rate classifier keeps)."""
    takeoff, landing = flights(inputs, rate_hz)
    jump = codes == CODE["jump"]
    inside = jump[takeoff] & jump[np.minimum(landing, codes.size - 1)]
    return (
        tuple(float(k) / rate_hz for k in takeoff[inside]),
        tuple(float(k) / rate_hz for k in landing[inside]),
    )


def _windows(codes: np.ndarray, coarse: MotionTimeline, rate_hz: float) -> tuple:
    """Runs of one label of the full-rate codes, with the detail of the decimated window of the
    same label that the run starts in."""
    details = {}
    for a, b, lab, det in coarse.windows:
        details.setdefault(lab, []).append((a, b, det))
    out = []
    for a, b in zip(*label_runs(codes), strict=True):
        lab = LABELS[int(codes[a])]
        t0, t1 = float(a) / rate_hz, float(b) / rate_hz
        det = next((d for s, e, d in details.get(lab, ()) if s <= t0 + 1e-9 < e), "")
        out.append((t0, t1, lab, det))
    return tuple(out)


def classify_motion_decimated(inputs: MotionInputs, rate_hz: float) -> MotionTimeline:
    """:func:`~analysis.core.motion.classify.classify_motion` on every ``q``-th sample of ``inputs`` at
    about :data:`CLASSIFY_RATE_HZ`, mapped back to ``rate_hz`` (module docstring). The same
    sign-free features, so it runs before the flexion sign and the datum (McGrath et al. 2018,
    section 2); the full-rate classifier itself when ``rate_hz`` is below twice that rate."""
    rate = float(rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate_hz must be positive, got {rate_hz!r}")
    q = decimation_factor(rate)
    if q == 1:
        return classify_motion(inputs, rate)
    n = inputs.n
    coarse = classify_motion(_decimated(inputs, q), rate / q)
    nearest = np.minimum(np.rint(np.arange(n) / q).astype(np.int64), coarse.codes.size - 1)
    codes = coarse.codes[nearest]
    valid = np.isfinite(np.asarray(inputs.theta_deg, float))
    for v in (inputs.gyro_a_rad_s, inputs.gyro_b_rad_s, inputs.up_a, inputs.up_b):
        valid &= finite_rows(np.asarray(v, float))
    codes[~valid] = CODE["unknown"]
    events = dict(coarse.events)
    events["swing_peak_s"] = _swing_peaks_s(coarse.events.get("swing_peak_s", ()), inputs, rate, q)
    if inputs.acc_a_m_s2 is not None and (coarse.codes == CODE["jump"]).any():
        events["takeoff_s"], events["landing_s"] = _flights_s(inputs, codes, rate)
    t_full = np.arange(n, dtype=float)
    t_coarse = np.arange(coarse.codes.size, dtype=float) * q

    def spread(x):
        return None if x is None else np.interp(t_full, t_coarse, x)

    return MotionTimeline(
        rate_hz=rate,
        codes=codes,
        windows=_windows(codes, coarse, rate),
        events=events,
        thigh_inclination_deg=spread(coarse.thigh_inclination_deg),
        shank_inclination_deg=spread(coarse.shank_inclination_deg),
        cadence_spm=None if coarse.cadence_spm is None else coarse.cadence_spm[nearest],
        notes=coarse.notes + (f"classified at {rate / q:.4g} Hz (decimated by {q}, anti-aliased)",),
        slow=None if coarse.slow is None else coarse.slow[nearest] & valid,
    )
