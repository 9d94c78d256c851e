"""A day-long recording in bounded memory: the method on its informative windows, then the
angle of every sample, piece by piece (sections 2 and 3.3 on recordings of 8-24 h).

The method of :func:`analysis.core.estimate.flexion_from_imus` holds every sample of a
recording several times over (the orientation matrices alone are 144 bytes a sample pair:
1.6 GB for a day at 128 Hz), and most of a day is sitting, which carries no information
about the knee axis (eq. 1 needs the knee to turn). :func:`flexion_from_pieces` reads the
recording through a *source* - ``n_samples``, ``rate_hz`` and ``piece(i0, i1)`` returning the
two sensors' samples ``[i0, i1)`` as :class:`~analysis.core.sensors.imu.ImuSeries`
(:class:`analysis.io.opal.OpalPieces` for an Opal file) - in pieces of :data:`PIECE_S`, and
keeps only the output (time and angle, float64) and one label code a sample:

1. **Scan.** The relative angular speed of each sample pair: the rotation between
   consecutive relative orientations ``q_A* q_B`` times the rate (rad/s; the norm of the
   relative angular velocity whose PCA eq. 1 takes, free of the frames: an onboard
   realignment or a turned Earth frame leaves it unchanged). Its mean over blocks of
   :data:`BLOCK_S`.
2. **Informative windows.** The blocks whose mean relative speed is at least
   :data:`MIN_BLOCK_SPEED_RAD_S`, widened by :data:`MARGIN_S` either side (the standing or
   sitting before and after a bout: the context of the motion classes, the sign rules and the
   datum), joined where they touch. When they last more than :data:`MAX_EXCERPT_S` in all,
   whole windows are taken, evenly spread over the recording, as long as they fit in that
   total (never a window cut short: it would change the mix of postures the datum sees; only
   a first window longer than the total is cut). No informative block (a day without knee motion): blocks
   spread evenly over the recording, :data:`MAX_EXCERPT_S` of them in all (the axis is then
   refused as for any recording without motion). A static interval (``options.static``) is
   always part of the windows.
3. **The method on the windows** joined in time order (their own timestamps, so the joins
   are clock gaps that the onboard check leaves out): :func:`~analysis.core.estimate.
   flexion_from_imus` - onboard check, axis, sign, datum - exactly as on a short recording.
   The onboard check's constant rotations (:meth:`analysis.core.sensors.onboard.OnboardCheck.
   corrected`) are kept for step 4.
4. **Every sample**, piece by piece: the corrected orientations, eqs. 2-3 with the windows'
   axes (their sign decided), the datum subtracted, wrapped into (-180, 180]; and the motion
   classes of each piece with :data:`CONTEXT_S` of the neighbouring samples either side, kept
   for the piece's own samples. These day-long classes are only summarised (step 5; the sign
   and the datum read the windows' own full-rate classes, step 3), so they are computed at
   50 Hz or more (:func:`analysis.core.motion.decimate.classify_motion_decimated`, the
   full-rate rules on the anti-aliased, decimated signals): on the 1-h file of
   ``bench/long_recording.py`` 99.91 % of the samples get the label of the full-rate classifier
   on the whole recording (99.80 % at 30 Hz; 99.999 % with the full-rate classifier in the
   pieces).
5. **The timeline summary** (:func:`timeline_summary`): seconds and number of runs per label,
   and the runs of at least :data:`LISTED_MIN_S`, at most :data:`MAX_LISTED_WINDOWS` of them,
   so that a day's sidecar stays a few hundred kB.

Only ``orientation="onboard"`` is read this way (the raw-signal filters need the samples in
one pass; :func:`analysis.angle.angle_from_imu` reads such a recording whole).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from analysis.core.axis.pca import MIN_SAMPLES, flexion_from_axes
from analysis.core.estimate import DEFAULT_OPTIONS, ImuFlexion, flexion_from_imus
from analysis.core.flexion import FlexionResult
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix, wrap_deg
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.motion.classify import LABELS, motion_inputs_from_orientations
from analysis.core.motion.decimate import classify_motion_decimated
from analysis.core.motion.features import label_runs
from analysis.core.options import MethodOptions, StaticRecording
from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.onboard import OnboardCheck
from analysis.errors import InputError

__all__ = [
    "LONG_RECORDING_S",
    "PIECE_S",
    "BLOCK_S",
    "MIN_BLOCK_SPEED_RAD_S",
    "MARGIN_S",
    "MAX_EXCERPT_S",
    "CONTEXT_S",
    "LISTED_MIN_S",
    "MAX_LISTED_WINDOWS",
    "DayFlexion",
    "relative_speed_rad_s",
    "informative_windows",
    "flexion_from_pieces",
    "timeline_summary",
]

#: recordings longer than this (s) are read in pieces (:func:`analysis.angle.angle_from_imu`)
LONG_RECORDING_S = 2 * 3600.0
#: samples read at a time (s)
PIECE_S = 600.0
#: the blocks whose mean relative speed selects the informative windows (s)
BLOCK_S = 10.0
#: a block is informative when the knee turns at least this fast on average (rad/s, ~11 deg/s:
#: a walking bout's mean is 2-4 rad/s, a sit-to-stand's block about 0.5; quiet sitting or
#: standing 0.00-0.05)
MIN_BLOCK_SPEED_RAD_S = 0.2
#: informative blocks are widened by this much either side (s): the posture around a bout
MARGIN_S = 30.0
#: the informative windows analysed at most (s): the method's cost on half an hour, and
#: more gait strides, rises and standing than a clinic's trials give it
MAX_EXCERPT_S = 1800.0
#: the motion classes of a piece see this much of the neighbouring samples either side (s)
CONTEXT_S = 30.0
#: runs of one motion label at least this long are listed in the summary (s)
LISTED_MIN_S = 5.0
#: at most this many runs are listed (the first ones in time; the totals count every run)
MAX_LISTED_WINDOWS = 2000


@dataclass(frozen=True)
class DayFlexion:
    """Result of :func:`flexion_from_pieces`.

    result : the windows' :class:`~analysis.core.flexion.FlexionResult` (axes, sign, quality,
        warnings) with ``flexion_deg`` the angle of every sample (N,) and ``motion`` None (a
        day's timeline is ``codes`` and ``summary``).
    time_s : (N,) sample times (s, the source's clock). rate_hz : the windows' sample rate.
    windows : the informative windows ``(start_s, end_s)`` analysed (time_s clock).
    codes : (N,) int8 motion label codes of every sample (index into LABELS).
    summary : :func:`timeline_summary` of ``codes``.
    excerpt : the :class:`~analysis.core.estimate.ImuFlexion` of the windows (orientation
        info, geometry, datum, every datum computed).
    selection : how the windows were chosen (the rule's figures, for the sidecar).
    """

    result: FlexionResult
    time_s: np.ndarray
    rate_hz: float
    windows: tuple[tuple[float, float], ...]
    codes: np.ndarray
    summary: dict
    excerpt: ImuFlexion
    selection: dict


def _quat_conj_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``p* q`` of (N, 4) scalar-first quaternions."""
    pw, px, py, pz = p[:, 0], -p[:, 1], -p[:, 2], -p[:, 3]
    qw, qx, qy, qz = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.column_stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def relative_speed_rad_s(q_a_wxyz: np.ndarray, q_b_wxyz: np.ndarray, rate_hz: float) -> np.ndarray:
    """(N - 1,) the relative angular speed between consecutive samples (rad/s; the norm of
    eq. 1's relative angular velocity, from the orientations alone): the angle of
    ``r_k* r_{k+1}`` with ``r = q_A* q_B`` the relative orientation (module docstring, step 1),
    times ``rate_hz``; NaN where a quaternion is missing."""
    r = _quat_conj_mul(np.asarray(q_a_wxyz, float), np.asarray(q_b_wxyz, float))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    d = _quat_conj_mul(r[:-1], r[1:])
    return 2.0 * np.arctan2(np.linalg.norm(d[:, 1:], axis=1), np.abs(d[:, 0])) * rate_hz


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start and exclusive end of each run of True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def informative_windows(
    block_speed_rad_s: np.ndarray, block_n: int, n_samples: int, rate_hz: float,
    *, force: tuple[int, int] | None = None,
) -> tuple[list[tuple[int, int]], dict]:  # fmt: skip
    """The sample ranges ``[i0, i1)`` of the informative windows (module docstring, step 2)
    from the blocks' mean relative speed (rad/s, blocks of ``block_n`` samples); ``force``: a
    sample range always included. Returns the ranges in time order and the rule's figures."""
    speed = np.nan_to_num(np.asarray(block_speed_rad_s, float), nan=0.0)
    nb = speed.size
    hot = speed >= MIN_BLOCK_SPEED_RAD_S
    widen = int(np.ceil(MARGIN_S * rate_hz / block_n))
    sel = np.zeros(nb, bool)
    for a, b in _runs(hot):
        sel[max(a - widen, 0) : min(b + widen, nb)] = True
    cap = max(int(MAX_EXCERPT_S * rate_hz // block_n), 1)
    runs = _runs(sel)
    total = sum(b - a for a, b in runs)
    rule = "informative blocks"
    if not runs:
        rule = "no informative block: blocks spread evenly"
        pick = np.unique(np.linspace(0, nb - 1, min(cap, nb)).round().astype(int))
        runs = [(int(k), int(k) + 1) for k in pick]
    elif total > cap:
        rule = "informative windows spread evenly (capped)"
        f = cap / total
        idx = np.unique(np.floor(np.arange(int(np.ceil(f * len(runs)))) / f).astype(int))
        # whole windows only: a window cut short would change the mix of postures the datum
        # and the sign rules see (measured: a 4-h file's datum moved 0.6 deg with a cut one)
        chosen, got = [], 0
        for k in idx.tolist():
            a, b = runs[k]
            if got + (b - a) <= cap:
                chosen.append((a, b))
                got += b - a
        runs = chosen or [(runs[idx[0]][0], runs[idx[0]][0] + cap)]
    out = [(a * block_n, min(b * block_n, n_samples)) for a, b in runs]
    if force is not None:
        out.append(force)
    out.sort()
    merged: list[list[int]] = []
    for a, b in out:
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    fig = {
        "rule": rule,
        "block_s": BLOCK_S,
        "min_block_speed_rad_s": MIN_BLOCK_SPEED_RAD_S,
        "margin_s": MARGIN_S,
        "max_excerpt_s": MAX_EXCERPT_S,
        "informative_blocks": int(hot.sum()),
        "blocks": int(nb),
        "informative_s": round(float(total * block_n / rate_hz), 1),
    }
    return [(int(a), int(b)) for a, b in merged], fig


def _concat(parts: list[ImuSeries]) -> ImuSeries:
    def cat(name):
        xs = [getattr(p, name) for p in parts]
        return None if any(x is None for x in xs) else np.concatenate(xs)

    return ImuSeries(cat("time_s"), cat("quat_wxyz"), cat("gyro_rad_s"), cat("acc_m_s2"))


def timeline_summary(codes: np.ndarray, rate_hz: float, t0_s: float = 0.0) -> dict:
    """The motion timeline of a long recording in a bounded size (module docstring, step 5):
    ``seconds`` and ``runs`` per label, ``windows`` (``start_s``, ``end_s``, ``label``) of the
    runs of at least :data:`LISTED_MIN_S`, the first :data:`MAX_LISTED_WINDOWS` in time, and
    how many runs there are and how many are listed."""
    starts, ends = label_runs(np.asarray(codes))
    labs = np.asarray(codes)[starts] if starts.size else np.zeros(0, int)
    dur = (ends - starts) / float(rate_hz)
    seconds, runs = {}, {}
    for i, lab in enumerate(LABELS):
        m = labs == i
        if m.any():
            seconds[lab] = round(float(dur[m].sum()), 2)
            runs[lab] = int(m.sum())
    long_ = np.flatnonzero(dur >= LISTED_MIN_S)
    listed = long_[:MAX_LISTED_WINDOWS]
    return {
        "rate_hz": float(rate_hz),
        "seconds": seconds,
        "runs": runs,
        "n_runs": int(starts.size),
        "listed_min_s": LISTED_MIN_S,
        "n_listed": int(listed.size),
        "n_runs_at_least_listed_min": int(long_.size),
        "windows": [
            {
                "start_s": round(t0_s + float(starts[k]) / rate_hz, 3),
                "end_s": round(t0_s + float(ends[k]) / rate_hz, 3),
                "label": LABELS[int(labs[k])],
            }
            for k in listed
        ],
    }


def _scan(source, n: int, rate: float, piece_n: int, block_n: int, where: str):
    """Step 1: the blocks' mean relative speed (rad/s) and every sample's time (s)."""
    time_s = np.empty(n, np.float64)
    sums = np.zeros(-(-n // block_n))
    counts = np.zeros_like(sums)
    prev = None  # the last sample of the previous piece (its relative orientation)
    for i0 in range(0, n, piece_n):
        i1 = min(i0 + piece_n, n)
        a, b = source.piece(i0, i1)
        if a.quat_wxyz is None or b.quat_wxyz is None:
            raise InputError(where, "no onboard orientation for a sensor")
        if not np.array_equal(a.time_s, b.time_s):
            k = i0 + int(np.flatnonzero(a.time_s != b.time_s)[0])
            raise InputError(
                where,
                f"the two sensors' timestamps differ at sample {k}: a recording longer than "
                f"{LONG_RECORDING_S / 3600:g} h is read in pieces only when its sensors share "
                "their timestamps (one Opal recording)",
            )
        time_s[i0:i1] = a.time_s
        qa, qb = a.quat_wxyz, b.quat_wxyz
        if prev is not None:
            qa, qb = np.vstack([prev[0], qa]), np.vstack([prev[1], qb])
        sp = relative_speed_rad_s(qa, qb, rate)
        first = i0 if prev is None else i0 - 1
        idx = (np.arange(sp.size) + first + 1) // block_n  # speed k belongs to sample k + 1
        ok = np.isfinite(sp)
        if sp.size:
            lo, m = int(idx[0]), int(idx[-1] - idx[0]) + 1
            sums[lo : lo + m] += np.bincount(idx[ok] - lo, sp[ok], minlength=m)
            counts[lo : lo + m] += np.bincount(idx[ok] - lo, minlength=m)
        prev = (a.quat_wxyz[-1:], b.quat_wxyz[-1:])
    if n > 1 and not np.all(np.diff(time_s) > 0):
        raise InputError(where, "sensor timestamps are not strictly increasing")
    with np.errstate(invalid="ignore"):
        return sums / counts, time_s


def flexion_from_pieces(
    source,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    where: str = "imu",
    standing: StaticRecording | None = None,
) -> DayFlexion:
    """Knee flexion of a long two-sensor recording in bounded memory (module docstring).

    ``source`` : ``n_samples``, ``rate_hz`` (the file's nominal rate, for the blocks) and
    ``piece(i0, i1) -> (thigh, shank)`` ImuSeries of the samples ``[i0, i1)`` on one clock
    with onboard orientations. ``options`` as :func:`~analysis.core.estimate.flexion_from_imus`
    (``orientation`` must be "onboard"; a static interval is in s from the first sample;
    ``standing`` the standing recording read by the caller, as ``flexion_from_imus``'s).
    Raises InputError (timestamps not shared or not increasing, too few samples, a datum
    option that does not fit) or AxisError (no axis from the windows)."""
    if options.orientation != "onboard":
        raise InputError(where, "a recording read in pieces needs --orientation onboard")
    n = int(source.n_samples)
    if n < MIN_SAMPLES:
        raise InputError(where, f"too few samples: {n} < {MIN_SAMPLES}")
    rate0 = float(source.rate_hz)
    block_n = max(int(round(BLOCK_S * rate0)), 1)
    piece_n = max(int(round(PIECE_S * rate0 / block_n)), 1) * block_n
    block_speed, time_s = _scan(source, n, rate0, piece_n, block_n, where)
    force = None
    if options.static_interval_s is not None:
        t = time_s - time_s[0]
        lo, hi = options.static_interval_s
        i0, i1 = int(np.searchsorted(t, lo)), int(np.searchsorted(t, hi, side="right"))
        if i1 > i0:
            force = (i0, i1)
    ranges, selection = informative_windows(block_speed, block_n, n, rate0, force=force)
    parts = [source.piece(a, b) for a, b in ranges]
    ex_a, ex_b = _concat([p[0] for p in parts]), _concat([p[1] for p in parts])
    del parts
    opts = options
    if options.static_interval_s is not None:
        # the interval in the windows' own time base (from their first sample)
        off = float(ex_a.time_s[0] - time_s[0])
        lo, hi = options.static_interval_s
        opts = replace(options, static=(lo - off, hi - off))
    ex = flexion_from_imus(ex_a, ex_b, opts, where=where, standing=standing)
    del ex_a, ex_b
    chk: OnboardCheck = ex.onboard
    res = ex.result
    rate = float(ex.rate_hz)
    shift = float(ex.datum.value_deg) if np.isfinite(ex.datum.value_deg) else 0.0
    geom = ex.geometry
    flex = np.empty(n, np.float64)
    codes = np.zeros(n, np.int8)
    ctx = int(round(CONTEXT_S * rate0))
    for i0 in range(0, n, piece_n):
        i1 = min(i0 + piece_n, n)
        c0, c1 = max(i0 - ctx, 0), min(i1 + ctx, n)
        a, b = source.piece(c0, c1)
        d_a = chk.corrected("thigh", quat_wxyz_to_matrix(a.quat_wxyz))
        d_b = chk.corrected("shank", quat_wxyz_to_matrix(b.quat_wxyz))
        theta, _, _ = flexion_from_axes(d_a, d_b, res.axis_A, res.axis_B)
        flex[i0:i1] = wrap_deg(theta[i0 - c0 : i1 - c0] - shift)
        segments = PairedSegments.from_quaternions(
            a.quat_wxyz, b.quat_wxyz, a.gyro_rad_s, b.gyro_rad_s, d_g_a=d_a, d_g_b=d_b,
            rate_hz=rate, acc_thigh_m_s2=a.acc_m_s2, acc_shank_m_s2=b.acc_m_s2, geometry=geom,
        )  # fmt: skip
        inputs = motion_inputs_from_orientations(segments, res.axis_A, res.axis_B, theta)

        codes[i0:i1] = classify_motion_decimated(inputs, rate).codes[i0 - c0 : i1 - c0]
    windows = tuple((float(time_s[a]), float(time_s[b - 1]) + 1.0 / rate) for a, b in ranges)
    selection = {
        **selection,
        "windows": len(ranges),
        "analysed_s": round(sum(b - a for a, b in ranges) / rate0, 1),
    }
    out = replace(res, flexion_deg=flex, motion=None)
    return DayFlexion(
        out, time_s, rate, windows, codes, timeline_summary(codes, rate0), ex, selection
    )
