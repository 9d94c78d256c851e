"""IMU-to-Vicon clock synchronisation (McGrath et al. 2018, section 3.3).

Lag convention (everywhere in the compendium)::

    t_vicon_s = t_imu_since_epoch_s - offset_s

``offset_s`` is the Opal epoch time (seconds since the Unix epoch) of the Vicon clock's zero
(the first C3D frame). It is what the ingest files store as ``lag_s``.

Two estimators:

* **trigger** (:func:`trigger_edge_time`, :func:`trigger_offset`): the rising edge of the C3D
  ANALOG ``Trigger`` channel, threshold at half the step (midway between the channel's low and
  high levels), sub-sample time by linear interpolation between the two analog samples that
  bracket the threshold; the Opal ``Trigger`` annotation gives the same instant on the IMU
  clock. ``offset = t_annotation_epoch - t_edge_vicon``.
* **xcorr** (:func:`xcorr_lag`, :func:`xcorr_offset`): the paper cross-correlated knee angles
  against OpenSim; here, truth-free, the angular-speed magnitude ``|omega|`` of the simulated
  IMU (marker triads, Vicon rate) is cross-correlated with the gyroscope magnitude ``|g|`` of
  the matching Opal sensor resampled to the same rate. Both sensors (thigh, shank) are pooled
  into one Pearson correlation per lag (sums over both pairs of signals), which is computed for
  all lags at once with FFT correlations of the masked signals (NaN-tolerant: only lags' valid
  overlaps count). The integer peak inside the lag window is refined by a parabola through the
  peak and its two neighbours; the peak correlation is the quality figure. ``|omega|`` is
  invariant to the unknown sensor-to-triad mounting rotation, so no alignment is needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import correlate

from analysis.core.kinematics.filtering import butter_zero_phase_sos, lowpass_runs

__all__ = [
    "trigger_edge_time",
    "trigger_offset",
    "XcorrResult",
    "XcorrSettings",
    "xcorr_lag",
    "resample_linear",
    "xcorr_offset",
]


def trigger_edge_time(signal: np.ndarray, rate_hz: float, min_step: float = 0.5) -> float | None:
    """Time (s, on the signal's clock, first sample = 0) of the first rising edge of a step.

    Threshold = (low + high) / 2 with low/high the 1st/99th percentiles of the signal
    (robust to spikes). The edge is the first sample at or above the threshold preceded by one
    below it; the time is linearly interpolated between the two samples (section 3.3 sync).
    Returns None when the step is smaller than ``min_step`` (signal units, V) or no rising
    crossing exists (e.g. the all-zero channel of a non-trigger subject).
    """
    x = np.asarray(signal, dtype=float)
    if x.size < 2 or not np.isfinite(x).all():
        return None
    lo, hi = np.percentile(x, [1.0, 99.0])
    if hi - lo < min_step:
        return None
    thr = 0.5 * (lo + hi)
    idx = np.flatnonzero((x[:-1] < thr) & (x[1:] >= thr))
    if idx.size == 0:
        return None
    i = int(idx[0])
    frac = (thr - x[i]) / (x[i + 1] - x[i])
    return float((i + frac) / rate_hz)


def trigger_offset(edge_vicon_s: float, annotation_time_us: int) -> float:
    """Clock offset (s) from the trigger: ``annotation_epoch_s - edge_vicon_s`` (module doc)."""
    return float(annotation_time_us) / 1e6 - float(edge_vicon_s)


def vicon_time_s(time_us: np.ndarray, lag_s: float) -> np.ndarray:
    """IMU sample times (µs since the Unix epoch) on the Vicon clock, s:
    ``t_vicon = t_imu_epoch_s - lag_s`` (module doc), computed relative to the first sample so
    that float64 keeps microsecond resolution."""
    t_us = np.asarray(time_us).astype(np.int64)
    t0 = int(t_us[0])
    return (t_us - t0) / 1e6 - (float(lag_s) - t0 / 1e6)


@dataclass(frozen=True)
class XcorrResult:
    """Cross-correlation lag estimate.

    lag_s : shift d (s) such that ``a(t) ~ b(t + d)`` (b's sample j is at time j / rate).
    quality : peak pooled Pearson correlation (-1..1).
    n_overlap : number of valid sample pairs at the peak.
    at_edge : the peak lies on the lag-window edge (not refined; unreliable).
    """

    lag_s: float
    quality: float
    n_overlap: int
    at_edge: bool


def _sums(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-lag sums for the Pearson correlation of a[k] with b[k + L], L = -(Na-1)..Nb-1."""
    wa = np.isfinite(a).astype(float)
    wb = np.isfinite(b).astype(float)
    a0 = np.where(wa > 0, a, 0.0)
    b0 = np.where(wb > 0, b, 0.0)

    def c(u, v):  # sum_k u[k] v[k+L]; scipy.correlate(v, u)[L + Na - 1]
        return correlate(v, u, mode="full", method="fft")

    return (
        c(wa, wb),
        c(a0, wb),
        c(wa, b0),
        c(a0 * a0, wb),
        c(wa, b0 * b0),
        c(a0, b0),
    )


def xcorr_lag(
    pairs: list[tuple[np.ndarray, np.ndarray]],
    rate_hz: float,
    lag_min_s: float,
    lag_max_s: float,
    min_overlap: int = 100,
) -> XcorrResult:
    """Pooled normalised cross-correlation lag between signal pairs (section 3.3 sync).

    Parameters
    ----------
    pairs : list of (a, b) 1-D arrays at the same rate ``rate_hz`` (NaN allowed); all ``a``
        have one length and all ``b`` another. Typically a = simulated-IMU ``|omega|`` (rad/s)
        on the Vicon grid, b = gyroscope ``|g|`` (rad/s) on an IMU grid.
    lag_min_s, lag_max_s : lag search window (s), see :class:`XcorrResult` for the sign.
    min_overlap : lags with fewer valid pairs are not considered.

    Returns
    -------
    :class:`XcorrResult`; lag refined to sub-sample by a parabola through the peak.
    """
    na = len(pairs[0][0])
    tot = None
    for a, b in pairs:
        s = _sums(np.asarray(a, float), np.asarray(b, float))
        tot = s if tot is None else tuple(x + y for x, y in zip(tot, s, strict=True))
    n, sa, sb, saa, sbb, sab = (np.round(tot[0]),) + tot[1:]
    cov = n * sab - sa * sb
    va = n * saa - sa * sa
    vb = n * sbb - sb * sb
    with np.errstate(invalid="ignore", divide="ignore"):
        r = cov / np.sqrt(np.clip(va, 0, None) * np.clip(vb, 0, None))
    lags = np.arange(len(r)) - (na - 1)
    ok = (n >= min_overlap) & np.isfinite(r)
    ok &= (lags >= np.ceil(lag_min_s * rate_hz)) & (lags <= np.floor(lag_max_s * rate_hz))
    if not ok.any():
        return XcorrResult(np.nan, np.nan, 0, True)
    rr = np.where(ok, r, -np.inf)
    i = int(np.argmax(rr))
    at_edge = not (0 < i < len(r) - 1 and ok[i - 1] and ok[i + 1])
    delta = 0.0
    if not at_edge:
        y0, y1, y2 = r[i - 1], r[i], r[i + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            delta = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
    return XcorrResult(float((lags[i] + delta) / rate_hz), float(r[i]), int(n[i]), at_edge)


def resample_linear(t_s: np.ndarray, x: np.ndarray, t_new_s: np.ndarray) -> np.ndarray:
    """Linear interpolation of (N,) or (N, k) samples onto ``t_new_s``; NaN outside the range.

    ``t_s`` must be increasing (seconds). Used to bring the 128 Hz Opal data to the 100 Hz
    Vicon grid (paper section 3.3 compares at 100 Hz).
    """
    t_s = np.asarray(t_s, float)
    x = np.asarray(x, float)
    t_new_s = np.asarray(t_new_s, float)
    if x.ndim == 1:
        out = np.interp(t_new_s, t_s, x, left=np.nan, right=np.nan)
        return out
    return np.stack(
        [np.interp(t_new_s, t_s, x[:, j], left=np.nan, right=np.nan) for j in range(x.shape[1])],
        axis=1,
    )


@dataclass(frozen=True)
class XcorrSettings:
    """The search of :func:`xcorr_offset`: ``lag_window_s`` (min, max) of ``offset - t0`` in
    seconds, with ``t0`` the earliest first Opal timestamp (where the Vicon zero may lie
    relative to the IMU recording start); ``min_overlap`` valid pairs a lag needs; ``lowpass_hz``
    when given, both magnitudes are low-passed at this frequency with the same zero-phase
    Butterworth (:func:`analysis.core.kinematics.filtering.lowpass_runs`, on the common grid)
    before correlating (zero phase, so the lag is not biased); ``max_gap_s`` grid points inside
    a timestamp gap (dropout) longer than this are NaN, not interpolated across."""

    lag_window_s: tuple[float, float]
    min_overlap: int = 100
    lowpass_hz: float | None = None
    max_gap_s: float = 0.1


def xcorr_offset(
    omega_sim: list[np.ndarray],
    vicon_rate_hz: float,
    gyro: list[np.ndarray],
    imu_time_us: list[np.ndarray],
    settings: XcorrSettings,
) -> tuple[float, XcorrResult]:
    """Clock offset (s, module convention) from ``|omega|`` vs ``|g|`` cross-correlation.

    Parameters
    ----------
    omega_sim : per sensor, (Nv, 3) simulated-IMU angular velocity (rad/s, triad frame) on the
        Vicon grid ``t = k / vicon_rate_hz`` (section 3.3 simulated IMU).
    gyro : per sensor, (Ni, 3) Opal gyroscope (rad/s, sensor frame), same sensor order.
    imu_time_us : per sensor, (Ni,) Opal timestamps, µs since the Unix epoch.
    settings : :class:`XcorrSettings` (the lag window, the minimum overlap, the low-pass, the
        longest gap interpolated across).

    Returns
    -------
    (offset_s, result): ``t_vicon = t_imu_epoch_s - offset_s``; ``result.lag_s`` is relative
    to ``t0``.
    """
    lag_window_s, min_overlap = settings.lag_window_s, settings.min_overlap
    lowpass_hz, max_gap_s = settings.lowpass_hz, settings.max_gap_s
    t0_us = int(min(int(t[0]) for t in imu_time_us))
    t_end = max(float(int(t[-1]) - t0_us) / 1e6 for t in imu_time_us)
    grid = np.arange(0.0, t_end + 0.5 / vicon_rate_hz, 1.0 / vicon_rate_hz)
    pairs = []
    for w, g, t in zip(omega_sim, gyro, imu_time_us, strict=True):
        tt = (np.asarray(t, np.int64) - t0_us) / 1e6
        gm = np.linalg.norm(np.asarray(g, float), axis=1)
        gi = resample_linear(tt, gm, grid)
        k = np.clip(np.searchsorted(tt, grid), 1, len(tt) - 1)
        gi[(tt[k] - tt[k - 1]) > max_gap_s] = np.nan  # inside a dropout
        pairs.append((np.linalg.norm(np.asarray(w, float), axis=1), gi))
    if lowpass_hz:
        sos = butter_zero_phase_sos(lowpass_hz, vicon_rate_hz)
        pairs = [(lowpass_runs(a, sos), lowpass_runs(b, sos)) for a, b in pairs]
    res = xcorr_lag(pairs, vicon_rate_hz, lag_window_s[0], lag_window_s[1], min_overlap)
    return t0_us / 1e6 + res.lag_s, res
