"""Marker low-pass filtering and gap handling (McGrath et al. 2018, section 3.3).

The paper low-passes the optical marker data with "a 30 Hz, 6th order Butterworth filter"
before OpenSim's inverse kinematics. This module is the project's one marker low-pass: the
ingest stage, the command line and the OpenSim truth (:mod:`analysis.opensim.ik`) all call
:func:`filter_markers`. The phrase is read as:

* a **3rd-order** digital Butterworth low-pass (``scipy.signal.butter(3, fc, output="sos")``)
  run **forward and backward** (``scipy.signal.sosfiltfilt``), i.e. zero phase lag and an
  *effective 6th-order* magnitude response ``|H(f)|^2`` (roll-off 36 dB/octave, the roll-off
  of a 6th-order Butterworth);
* with the design cutoff ``fc`` corrected for the double pass so that the **combined**
  (forward-backward) response is **-3 dB at exactly 30 Hz** (Winter, *Biomechanics and Motor
  Control of Human Movement*, 4th ed., section 3.4.4.3, generalised to order n: with the
  pre-warped analog frequency ``W = tan(pi f / fs)``, ``W_c = W_30 / (sqrt(2) - 1)^(1/(2n))``).

Why -3 dB: a Butterworth filter's cutoff is, by definition, its -3 dB (half-power) frequency,
and a 6th-order Butterworth is -3 dB at its cutoff; a "30 Hz" filter that attenuates 30 Hz by
6 dB is a 30 Hz filter only of its single pass. The correction is the biomechanics convention
for double-pass filters (Winter, above; also Robertson et al., *Research Methods in
Biomechanics*), which the paper's authors, processing Vicon data for OpenSim, most plausibly
followed. The uncorrected design (``correct_cutoff=False``, -6 dB at 30 Hz, what a naive
``filtfilt`` gives, and what an earlier version of the OpenSim truth used) remains available.
The choice hardly matters for the truth: switching the IK filter from that earlier one (-6 dB,
gaps bridged) to this one moved the OpenSim knee angle by at most 0.10 degrees on a cohort
trial (Y1 TUG06, 1275 frames) and 0.63 degrees on the public OpenSim walking example, whose
RMS difference to its reference changed by 0.015 degrees (movement content lies far below
30 Hz).

NaN gaps are never propagated by the filter: each contiguous run of valid samples is filtered
on its own. Runs shorter than the filter's default padding get a reduced odd-extension pad
(``padlen = n - 1``); runs of fewer than ``min_run`` samples are returned unfiltered (a filter
cannot do anything meaningful on 1-2 samples). With ``bridge_gaps=True`` interior gaps are
bridged by straight lines for the filtering only (one long run per marker, NaN again in the
output), the treatment of the earlier OpenSim-truth filter. A cutoff at or above the Nyquist
frequency (e.g. 30 Hz on 60 Hz data) leaves the data unchanged: sampled data contain nothing
above Nyquist, so such a low-pass is the identity.

Gap filling (:func:`fill_gaps`): gaps of at most ``max_gap_frames`` samples that have valid
data on both sides are interpolated by a cubic spline (or PCHIP) through all valid samples of
that marker (the spline is evaluated only inside the short gaps); longer gaps and gaps touching
the start or end of the recording are left NaN. Every gap is recorded (label, start frame,
length, filled yes/no, why not). No rigid-body fill is attempted for triad markers: with only
two of three markers visible the rotation about the line joining them is undetermined, so a
missing third marker cannot be reconstructed from the other two without extra assumptions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator
from scipy.signal import butter, sosfiltfilt

from analysis.core.kinematics.linalg import finite_rows
from analysis.errors import InputError

if TYPE_CHECKING:  # pandas is imported where the gap table is made: the IMU path needs none
    import pandas as pd

__all__ = [
    "butter_zero_phase_sos",
    "zero_phase_response",
    "lowpass_runs",
    "clamped_cutoff_hz",
    "lowpass",
    "LowpassedPair",
    "lowpassed_pair",
    "filter_markers",
    "bridge_interior_gaps",
    "gap_runs",
    "fill_gaps",
    "GAP_COLUMNS",
    "PAPER_LOWPASS_HZ",
]

#: the paper's marker low-pass cut-off (section 3.3: "a 30 Hz, 6th order Butterworth filter"),
#: Hz: the one place it is spelled (the ingest's default, the CLI's ``--lowpass-hz`` default)
PAPER_LOWPASS_HZ = 30.0

#: columns of the gap table returned by :func:`fill_gaps`
GAP_COLUMNS = ["label", "start_frame", "length_frames", "start_s", "length_s", "filled", "note"]


def butter_zero_phase_sos(
    cutoff_hz: float, rate_hz: float, order: int = 3, correct_cutoff: bool = True
) -> np.ndarray:
    """Second-order sections of the single-pass Butterworth used in a zero-phase filter.

    Section 3.3 of the paper (30 Hz, "6th order"): ``order`` is the single-pass order (3), the
    forward-backward application doubles it (6). With ``correct_cutoff`` the design cutoff is
    raised so that the *double-pass* response is -3 dB at ``cutoff_hz`` (module docstring).

    Parameters
    ----------
    cutoff_hz : desired -3 dB frequency of the zero-phase response, Hz.
    rate_hz : sample rate, Hz; ``cutoff_hz`` must be below the Nyquist frequency
        (InputError naming ``filter.cutoff_hz`` otherwise).
    order : single-pass Butterworth order.
    correct_cutoff : apply the double-pass cutoff correction.

    Returns
    -------
    sos : (n_sections, 6) array for :func:`scipy.signal.sosfiltfilt`.
    """
    nyq = rate_hz / 2.0
    if not 0 < cutoff_hz < nyq:
        raise InputError(
            "filter.cutoff_hz", f"cutoff {cutoff_hz} Hz must be in (0, {nyq}) Hz at {rate_hz} Hz"
        )
    fc = float(cutoff_hz)
    if correct_cutoff:
        w = np.tan(np.pi * cutoff_hz / rate_hz)
        wc = w / (np.sqrt(2.0) - 1.0) ** (1.0 / (2 * order))
        fc = float(np.arctan(wc) * rate_hz / np.pi)
        fc = min(fc, 0.999 * nyq)
    return _butter_sos(int(order), fc, float(rate_hz)).copy()


@lru_cache(maxsize=256)
def _butter_sos(order: int, fc_hz: float, rate_hz: float) -> np.ndarray:
    """The Butterworth design of :func:`butter_zero_phase_sos`, once per (order, cutoff, rate):
    a day-long recording read in pieces filters each piece with the same few designs."""
    return butter(order, fc_hz, btype="low", fs=rate_hz, output="sos")


def zero_phase_response(sos: np.ndarray, freqs_hz: np.ndarray, rate_hz: float) -> np.ndarray:
    """Magnitude of the forward-backward response ``|H(f)|^2`` at ``freqs_hz`` (linear gain)."""
    from scipy.signal import sosfreqz

    _, h = sosfreqz(sos, worN=np.asarray(freqs_hz, float), fs=rate_hz)
    return np.abs(h) ** 2


def _runs(valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the True runs of a 1-D boolean array."""
    v = np.concatenate([[False], np.asarray(valid, bool), [False]]).astype(np.int8)
    d = np.diff(v)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def lowpass_runs(x: np.ndarray, sos: np.ndarray, min_run: int = 3) -> np.ndarray:
    """Zero-phase filter a (N, ...) series along axis 0, run by run of finite rows.

    A row is valid when all its entries are finite; invalid rows stay NaN. Each contiguous
    valid run is filtered by :func:`scipy.signal.sosfiltfilt` separately (section 3.3 filter,
    no NaN propagation); runs shorter than the default padding use ``padlen = len - 1``; runs
    shorter than ``min_run`` are copied unfiltered.
    """
    x = np.asarray(x, dtype=float)
    out = np.full_like(x, np.nan)
    flat = x.reshape(x.shape[0], -1)
    oflat = out.reshape(x.shape[0], -1)
    valid = finite_rows(flat)
    nz = min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    default_pad = 3 * (2 * len(sos) + 1 - nz)
    starts, lengths = _runs(valid)
    for s, n in zip(starts, lengths, strict=True):  # loop over runs, not samples
        seg = flat[s : s + n]
        if n < min_run:
            oflat[s : s + n] = seg
        else:
            oflat[s : s + n] = sosfiltfilt(sos, seg, axis=0, padlen=min(default_pad, n - 1))
    return out


def clamped_cutoff_hz(cutoff_hz: float, rate_hz: float) -> float:
    """The design cutoff (Hz) of the features' low-passes: ``cutoff_hz``, at most 0.4 of
    ``rate_hz`` (a low rate keeps a filter below its Nyquist frequency).

    >>> clamped_cutoff_hz(6.0, 100.0), clamped_cutoff_hz(6.0, 10.0)
    (6.0, 4.0)
    """
    return min(float(cutoff_hz), 0.4 * float(rate_hz))


def lowpass(x: np.ndarray, cutoff_hz: float, rate_hz: float) -> np.ndarray:
    """``x`` (N, ...) through the zero-phase 2nd-order (per pass) Butterworth low-pass at
    :func:`clamped_cutoff_hz` (:func:`butter_zero_phase_sos`, -3 dB there after both passes),
    run by run of finite rows (:func:`lowpass_runs`): the one low-pass of the motion
    features, the swing rate of the sign rules and the handedness check (section 3.3 filter
    design; docs/motion.md)."""
    cut = clamped_cutoff_hz(cutoff_hz, rate_hz)
    return lowpass_runs(x, butter_zero_phase_sos(cut, float(rate_hz), order=2))


@dataclass(frozen=True)
class LowpassedPair:
    """The thigh's and the shank's (N, ...) series low-passed alike by :func:`lowpassed_pair`,
    made once for the steps that need the same low-pass of the same signals (the IMU path's
    6-Hz gyroscopes: the accelerometer joint geometry and the motion classes' swing rate and
    stillness, :mod:`analysis.core.estimate`).

    cutoff_hz : the design cutoff (Hz), already limited to 0.4 of ``rate_hz``; rate_hz : the
    sample rate (Hz); thigh, shank : the filtered series (NaN where a row of the input was).
    """

    cutoff_hz: float
    rate_hz: float
    thigh: np.ndarray
    shank: np.ndarray

    def is_lowpass(self, cutoff_hz: float, rate_hz: float) -> bool:
        """Whether these are :func:`lowpassed_pair` at ``cutoff_hz`` and ``rate_hz`` (Hz).

        >>> z = np.zeros((20, 3))
        >>> lp = lowpassed_pair(z, z, 6.0, 100.0)
        >>> lp.is_lowpass(6.0, 100.0), lp.is_lowpass(5.0, 100.0), lp.is_lowpass(6.0, 128.0)
        (True, False, False)
        """
        cut = clamped_cutoff_hz(cutoff_hz, rate_hz)
        return self.cutoff_hz == cut and self.rate_hz == float(rate_hz)


def lowpassed_pair(thigh, shank, cutoff_hz: float, rate_hz: float) -> LowpassedPair:
    """Both series through :func:`lowpass` at ``cutoff_hz``: the low-pass that the motion
    classes' features and the accelerometer joint geometry apply (section 3.3 filter design;
    docs/motion.md)."""
    cut, rate = clamped_cutoff_hz(cutoff_hz, rate_hz), float(rate_hz)
    return LowpassedPair(cut, rate, lowpass(thigh, cut, rate), lowpass(shank, cut, rate))


def filter_markers(
    points_mm: np.ndarray,
    rate_hz: float,
    cutoff_hz: float = PAPER_LOWPASS_HZ,
    order: int = 3,
    correct_cutoff: bool = True,
    min_run: int = 3,
    bridge_gaps: bool = False,
) -> np.ndarray:
    """Low-pass marker trajectories (paper section 3.3: 30 Hz, 6th-order effective, zero phase).

    The project's one marker low-pass (module docstring: -3 dB at ``cutoff_hz`` with
    ``correct_cutoff``, Winter's double-pass correction).

    Parameters
    ----------
    points_mm : (N, M, 3) positions (mm, lab frame), NaN gaps (a frame with any NaN coordinate
        is treated as missing for that marker).
    rate_hz : marker rate, Hz (the file's own rate; 100 Hz for the cohort, 250 Hz real C3D).
        With ``cutoff_hz`` at or above ``rate_hz / 2`` the data are returned unchanged.
    cutoff_hz, order, correct_cutoff : see :func:`butter_zero_phase_sos`.
    min_run : runs shorter than this are left unfiltered.
    bridge_gaps : bridge interior gaps by straight lines for the filtering (NaN again after).

    Returns
    -------
    (N, M, 3) filtered positions, NaN exactly where the input marker was missing.
    """
    p = np.asarray(points_mm, dtype=float)
    missing = ~np.isfinite(p).all(axis=2)
    if cutoff_hz >= 0.5 * rate_hz:
        return np.where(missing[..., None], np.nan, p)
    sos = butter_zero_phase_sos(cutoff_hz, rate_hz, order, correct_cutoff)
    src = bridge_interior_gaps(p) if bridge_gaps else p
    out = np.full_like(p, np.nan)
    for m in range(p.shape[1]):  # loop over markers
        out[:, m, :] = lowpass_runs(src[:, m, :], sos, min_run)
    out[missing] = np.nan
    return out


def bridge_interior_gaps(points: np.ndarray) -> np.ndarray:
    """Copy of (N, M, 3) points with each interior gap bridged by a straight line.

    A frame with any NaN coordinate is missing for that marker; gaps touching the start or
    the end stay NaN (nothing to bridge to). Used by :func:`filter_markers` (``bridge_gaps``).
    """
    p = np.array(points, dtype=float, copy=True)
    missing = ~np.isfinite(p).all(axis=2)
    p[missing] = np.nan
    t = np.arange(p.shape[0], dtype=float)
    for m in np.flatnonzero(missing.any(axis=0) & ~missing.all(axis=0)):  # markers with gaps
        ok = ~missing[:, m]
        lo, hi = np.flatnonzero(ok)[[0, -1]]
        inner = slice(lo, hi + 1)
        for k in range(3):
            p[inner, m, k] = np.interp(t[inner], t[ok], p[ok, m, k])
    return p


def gap_runs(points_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All gaps of a (N, M, 3) marker array: (marker index, start frame, length), vectorised.

    A frame is missing for a marker when any coordinate is NaN. Sorted by marker then start.
    """
    missing = np.isnan(np.asarray(points_mm, float)).any(axis=2)  # (N, M)
    n, m = missing.shape
    pad = np.zeros((1, m), dtype=bool)
    edges = np.diff(np.concatenate([pad, missing, pad]).astype(np.int8), axis=0)
    st_m, st_t = np.nonzero(edges.T == 1)  # row-major over (marker, time)
    _, en_t = np.nonzero(edges.T == -1)
    return st_m.astype(np.int64), st_t.astype(np.int64), (en_t - st_t).astype(np.int64)


def fill_gaps(
    points_mm: np.ndarray,
    labels: list[str],
    rate_hz: float,
    max_gap_frames: int = 10,
    method: str = "cubic",
) -> tuple[np.ndarray, pd.DataFrame]:
    """Fill short marker gaps by spline interpolation and record every gap (section 3.2/3.3).

    Parameters
    ----------
    points_mm : (N, M, 3) positions, mm, NaN gaps.
    labels : the M marker labels.
    rate_hz : marker rate, Hz (for the times in the gap table).
    max_gap_frames : gaps of at most this many frames, with valid samples on both sides,
        are filled; longer ones and gaps at the start/end stay NaN.
    method : ``"cubic"`` (:class:`scipy.interpolate.CubicSpline`, not-a-knot) or ``"pchip"``
        (:class:`scipy.interpolate.PchipInterpolator`, no overshoot), fitted through all valid
        samples of the marker and evaluated only inside the gaps to be filled.

    Returns
    -------
    filled : (N, M, 3) copy with the short gaps filled.
    gaps : DataFrame, one row per gap, columns :data:`GAP_COLUMNS` (``start_frame`` is the
        0-based sample index in the array; ``note`` says why a gap was not filled).
    """
    if method not in ("cubic", "pchip"):
        raise ValueError(f"method must be 'cubic' or 'pchip', got {method!r}")
    p = np.array(points_mm, dtype=float, copy=True)
    n = p.shape[0]
    p[np.isnan(p).any(axis=2)] = np.nan
    mi, st, ln = gap_runs(p)
    edge = (st == 0) | (st + ln == n)
    short = ln <= max_gap_frames
    fill = short & ~edge
    note = np.where(
        fill, "", np.where(edge, "at recording edge", f"longer than {max_gap_frames} frames")
    )
    t = np.arange(n, dtype=float)
    for m in np.unique(mi[fill]):  # loop over markers that have something to fill
        valid = np.isfinite(p[:, m, 0])
        if valid.sum() < 4:
            note[(mi == m) & fill] = "too few valid samples"
            fill[(mi == m) & fill] = False
            continue
        sel = (mi == m) & fill
        idx = np.concatenate([np.arange(s, s + k) for s, k in zip(st[sel], ln[sel], strict=True)])
        interp = CubicSpline if method == "cubic" else PchipInterpolator
        f = interp(t[valid], p[valid, m, :], axis=0)
        p[idx, m, :] = f(t[idx])
    import pandas as pd  # here, not at the top: the IMU path of the command needs no pandas

    gaps = pd.DataFrame(
        {
            "label": [labels[i] for i in mi],
            "start_frame": st,
            "length_frames": ln,
            "start_s": st / rate_hz,
            "length_s": ln / rate_hz,
            "filled": fill.astype(bool),
            "note": note.astype(object),
        },
        columns=GAP_COLUMNS,
    )
    return p, gaps
