"""The optical motion-capture instrument: a 100 Hz Vicon recording of the generator's markers.

Paper section 3.2: 14-camera Vicon at 100 Hz; section 3.3: IMUs and Vicon synchronised by an
external trigger for subjects 9 and 11–15. From the exact 1000 Hz marker trajectories this
module makes what the Vicon file holds: frames at 100 Hz (the C3D clock starts at its first
frame, t = 0 s = lab clock 0), marker error in two parts (Merriaux et al. 2017, Sensors
17:1591: static jitter below 0.025 mm, dynamic absolute error below 2 mm): a small white jitter
per frame and a band-limited per-marker error of about half a millimetre that changes slowly
as the marker moves through the volume; occlusion gaps (NaN; many
short ones of a few frames, a few long ones), and the analog ``Trigger`` channel at 1000 Hz
(0 V, stepping to 5 V at the trigger instant for trigger subjects, zeros otherwise).

Units: markers metres in, millimetres out (C3D convention of docs/architecture.md).
"""

from __future__ import annotations

import numpy as np

from analysis.cohort.tug import smooth_noise

__all__ = ["frame_times_s", "sample_markers", "add_noise_and_gaps", "trigger_channel"]


def frame_times_s(t_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Vicon frame instants (s, lab clock) within the motion's span: 0, 1/rate, … ≤ t_s[-1]."""
    n = int(np.floor((t_s[-1] - 0.0) * rate_hz + 1e-9)) + 1
    return np.arange(n) / rate_hz


def sample_markers(
    t_s: np.ndarray, markers_m: dict, t_frames_s: np.ndarray, labels: list[str]
) -> np.ndarray:
    """Markers (N, M, 3) in mm at the frame instants, by linear interpolation of the 1000 Hz
    exact trajectories (exact when the frames fall on generator samples). Section 3.2."""
    step = (t_s[-1] - t_s[0]) / max(len(t_s) - 1, 1)
    idx = np.round((t_frames_s - t_s[0]) / step).astype(int)
    if idx.min() >= 0 and idx.max() < len(t_s) and np.allclose(t_s[idx], t_frames_s, atol=1e-9):
        return np.stack([np.asarray(markers_m[lab], dtype=float)[idx] for lab in labels], 1) * 1e3
    out = np.empty((len(t_frames_s), len(labels), 3))
    for j, lab in enumerate(labels):
        x = np.asarray(markers_m[lab], dtype=float)
        for c in range(3):
            out[:, j, c] = np.interp(t_frames_s, t_s, x[:, c])
    return out * 1000.0


def add_noise_and_gaps(
    points_mm: np.ndarray, labels: list[str], rng: np.random.Generator, cfg: dict
) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
    """Marker noise and occlusion gaps (section 3.2; gaps NaN, docs/architecture.md).

    ``cfg`` (params ``vicon``): ``marker_noise_mm`` (white jitter, sd per coordinate and
    frame), ``marker_lowfreq_mm`` / ``marker_lowfreq_knot_s`` (optional: band-limited error,
    sd per coordinate, cubic B-spline knot spacing in s), ``short_gaps_per_min``
    (Poisson rate per minute of recording), ``short_gap_frames`` [min, max], ``long_gaps_per_min``,
    ``long_gap_frames`` [min, max], ``long_gap_exclude`` (labels never given long gaps).
    Returns the noisy points and the list of gaps (label, first frame, n frames).
    """
    n, m, _ = points_mm.shape
    noisy = points_mm + rng.normal(0.0, float(cfg["marker_noise_mm"]), points_mm.shape)
    gaps: list[tuple[str, int, int]] = []
    excl = set(cfg.get("long_gap_exclude", []))
    for kind in ("short", "long"):
        minutes = n / float(cfg["rate_hz"]) / 60.0
        count = int(rng.poisson(float(cfg[f"{kind}_gaps_per_min"]) * minutes))
        lo, hi = (int(v) for v in cfg[f"{kind}_gap_frames"])
        allowed = [j for j, lab in enumerate(labels) if kind == "short" or lab not in excl]
        for _ in range(count):
            j = int(rng.choice(allowed))
            length = int(rng.integers(lo, hi + 1))
            start = int(rng.integers(1, max(2, n - length - 1)))
            length = min(length, n - start)
            noisy[start : start + length, j, :] = np.nan
            gaps.append((labels[j], start, length))
    low = float(cfg.get("marker_lowfreq_mm", 0.0))
    if low > 0:  # drawn after the gaps, so the gaps do not depend on it
        t = np.arange(n) / float(cfg["rate_hz"])
        drift = smooth_noise(rng, t, 3 * m, float(cfg["marker_lowfreq_knot_s"]), low)
        noisy += drift.reshape(n, m, 3)
    return noisy, gaps


def trigger_channel(
    n_frames: int,
    point_rate_hz: float,
    analog_rate_hz: float,
    trigger_s: float | None,
    volts: float,
) -> np.ndarray:
    """Analog ``Trigger`` channel (volts) of length n_frames · analog/point rate.

    0 V before the trigger, ``volts`` from the first analog sample at or after ``trigger_s``
    (lab clock, s; the analog sample i is at i / analog_rate_hz). ``None`` → all zeros
    (subjects synchronised by cross-correlation). Section 3.3 (external trigger).
    """
    ratio = int(round(analog_rate_hz / point_rate_hz))
    na = n_frames * ratio
    out = np.zeros(na)
    if trigger_s is not None:
        i0 = int(np.ceil(trigger_s * analog_rate_hz - 1e-9))
        out[i0:] = volts
    return out
