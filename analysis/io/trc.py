"""OpenSim TRC marker files (read and write).

Layout (OpenSim "Marker (.trc) files" documentation)::

    PathFileType  4  (X/Y/Z)  <file name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100.0     100.0       238        41          mm     100.0         1                   238
    Frame#  Time  R.ASIS  <tab>  <tab>  L.ASIS ...
                  X1  Y1  Z1  X2  Y2  Z2 ...
    <blank line>
    1  0.00000  -652.6  1529.5  -94.5 ...

The reader takes every file that OpenSim 4.6's ``TimeSeriesTableVec3`` reads (but one whose
Time column contradicts its DataRate, below), with the same labels and values (positions
converted to millimetres from ``Units`` m, cm or mm; the lab frame as stored, e.g. Y up, is
not rotated), and a few more:

* fields separated by tabs (OpenSim) or, in a file without tabs, by spaces; spaces around a
  value are ignored; marker names may contain dots and spaces (tab-separated files);
* a missing coordinate is an empty field or ``NaN`` (NaN in memory); rows may end early or
  carry trailing empty fields (OpenSim 4.6 refuses both; they are read as gaps / ignored);
* ``Frame#`` may start anywhere (``OrigDataStartFrame`` is informative only);
* a ``Time`` column that is not exactly ``Time[0] + k / DataRate`` (OpenSim's own example
  trials print ``0.017000`` at 60 Hz, rounded to 3 decimals and padded with zeros; others
  carry float noise, ``0.5083333330000001``): the Time column agrees with DataRate when one
  grid ``c + k / DataRate`` lies within half a sample period of every row (k the row's
  position, or its ``Frame#`` when frames are missing; any ``Time[0]``, any first
  ``Frame#``). The times are then taken as ``Time[0] + k / DataRate``, with one note giving
  the largest deviation of the printed times when it exceeds what 6-decimal printing gives.
  Every rounding to a step shorter than the sample period passes, at any rate
  (``_TIME_BAND`` says why); a Time column that contradicts DataRate (a wrong DataRate)
  does not;
* frames missing from the file (``Frame#`` jumps, with times that agree) are read as gaps,
  with a note; a ``NumFrames`` that disagrees with the rows (hand-edited files; OpenSim reads
  them) is a note, not an error;
* a label repeated in the file is read as ``label#1``, ``label#2`` (a note).

Each note is kept in ``MarkerData.notes`` and emitted once as a
:class:`~analysis.io._common.ReadWarning`. Still errors (one-line InputError naming the file or
``file:field``): a header that is not a TRC header, ``NumMarkers`` different from the label
line (OpenSim refuses it too), a non-numeric value, more values in a row than markers, a Time
column that does not increase (OpenSim refuses it too: a Time column rounded to a step coarser
than the sample period repeats values) or that contradicts DataRate (OpenSim reads that file,
with the printed times and DataRate as metadata; this method needs the sample rate, and the
file gives two: the message gives the deviation and the Time column's median step), units
other than m/cm/mm, and a file without data rows.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.files import atomic_write_text, check_input_file
from analysis.io._common import (
    UNIT_TO_MM,
    MarkerData,
    check_writer_inputs,
    read_note,
    unique_labels,
)

__all__ = ["TrcFormat", "read_trc", "write_trc"]

_HEADER_KEYS = (
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
)

#: Half-width, in sample periods, of the band around one grid ``c + k / DataRate`` in which every
#: row's Time must lie for the Time column to agree with DataRate. Why half a period:
#: (1) printing rounds each time to a step q (0.001 s for 3 decimals), which spreads
#: ``Time - k / DataRate`` over at most q, i.e. q * DataRate periods: every rounding to a step
#: shorter than the sample period is inside the band, at any rate and any Time[0] (3 decimals
#: at 120 Hz spread at most 0.12 periods, at 240 Hz 0.24, at 250 or 500 Hz 0 as every time
#: rounds the same way; 2 decimals at 60 Hz 0.4); a coarser rounding repeats values, which
#: the "not increasing" check refuses (OpenSim refuses it too); float noise is ~1e-16 s.
#: (2) Half a period is where a row's Time becomes nearer to a neighbouring sample than to
#: its own, i.e. where Time and the row's position (or Frame#) start to disagree about which
#: sample the row is; it is also what tells a missing frame (a shift of one period) from
#: rounding. (3) A wrong DataRate f for rows at f_rows spreads ``Time - k / f`` by
#: (N - 1) |f / f_rows - 1| periods over N rows (less the rounding): with exact times,
#: 100 Hz written for 120 Hz rows is refused from 8 rows, 60 Hz for 50 Hz from 7, a rate
#: 1 % off from about 100 rows.
_TIME_BAND = 0.5
#: Float slack (s) of that band: a Time column that skips exactly one sample where Frame# does
#: not puts its rows exactly half a period from the closest grid; it is refused, not left to
#: float rounding (the float error of the times is ~1e-16 s per second of recording). A
#: rounding step up to 2 ns shorter than the sample period still passes.
_FLOAT_SLACK_S = 1e-9
#: Largest deviation (s) of the printed times from ``Time[0] + k / DataRate`` read without a
#: note: 6-decimal printing (OpenSim's and write_trc's) deviates by at most 1 us (0.5 us for
#: Time[0] plus 0.5 us for the row); a coarser printing, or noise above that, is noted.
_TIME_NOTE_ABOVE_S = 1.5e-6


def _fields(line: str) -> list[str]:
    """Stripped fields of a line: tab-separated, or whitespace-separated without tabs."""
    parts = line.split("\t") if "\t" in line else line.split()
    return [s.strip() for s in parts]


def _float_field(p: Path, meta: dict, key: str) -> float:
    try:
        return float(meta[key])
    except KeyError:
        raise InputError(f"{p}:{key}", "missing from the TRC header") from None
    except ValueError:
        raise InputError(f"{p}:{key}", f"not a number: {meta[key]!r}") from None


def _header(p: Path, lines: list[str]) -> tuple[float, int, int, str, list[str]]:
    """(DataRate Hz, NumFrames, NumMarkers, units, labels) from the first four lines."""
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise InputError(p, "not a TRC file (first line must start with 'PathFileType')")
    keys = [k for k in _fields(lines[1]) if k]
    vals = [v for v in _fields(lines[2]) if v]
    if len(keys) != len(vals):
        raise InputError(p, f"TRC header has {len(keys)} keys but {len(vals)} values")
    meta = dict(zip(keys, vals, strict=True))
    rate_hz = _float_field(p, meta, "DataRate")
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise InputError(f"{p}:DataRate", f"must be > 0, got {rate_hz}")
    n_frames = int(_float_field(p, meta, "NumFrames"))
    n_markers = int(_float_field(p, meta, "NumMarkers"))
    units = meta.get("Units", "").strip().lower()
    if units not in UNIT_TO_MM:
        raise InputError(
            f"{p}:Units", f"unsupported units {meta.get('Units')!r}; expected m, cm or mm"
        )
    head = _fields(lines[3])
    if len(head) < 2 or head[0] != "Frame#" or head[1] != "Time":
        raise InputError(p, "line 4 must start with 'Frame#<tab>Time'")
    labels = [s for s in head[2:] if s]
    if len(labels) != n_markers:
        raise InputError(
            f"{p}:NumMarkers", f"header says {n_markers} markers, label line has {len(labels)}"
        )
    return rate_hz, n_frames, n_markers, units, labels


def _table(p: Path, body: list[str], n_markers: int) -> np.ndarray:
    """Numeric table (rows, 2 + 3 M); the Time column is parsed from its text as Python does."""
    sep = "\t" if "\t" in body[0] else r"\s+"
    ncol = 2 + 3 * n_markers
    width = max(max(ln.count("\t") for ln in body) + 1, ncol) if sep == "\t" else ncol
    text = "\n".join(body)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            df = pd.read_csv(
                io.StringIO(text),
                sep=sep,
                header=None,
                names=list(range(width)),
                index_col=False,
                engine="c" if sep == "\t" else "python",
                dtype={1: str},
                skip_blank_lines=True,
            )
            arr = df.drop(columns=[1]).to_numpy(dtype=np.float64)
    except (ValueError, pd.errors.ParserError, pd.errors.ParserWarning) as exc:
        raise InputError(p, f"unreadable TRC data ({' '.join(str(exc).split())[:120]})") from None
    time_txt = df[1].fillna("").str.strip()
    try:
        time = time_txt.replace("", "nan").astype(np.float64).to_numpy()
    except ValueError:
        raise InputError(f"{p}:Time", "not a number in the Time column") from None
    arr = np.insert(arr, 1, time, axis=1)
    extra = arr[:, ncol:]
    if extra.size and np.isfinite(extra).any():
        k = int(np.argmax(np.isfinite(extra).any(axis=1)))
        raise InputError(
            p,
            f"unreadable TRC data (row {k + 1} has more values than {n_markers} markers x 3)",
        )
    return arr[:, :ncol]


def _frame_index(p, frame, time, rate_hz) -> tuple[np.ndarray, float]:
    """Sample index k of each row and the largest deviation (s) of the printed times from
    ``Time[0] + k / DataRate``. k is the row's position, or ``Frame# - Frame#[0]`` when
    Frame# jumps (frames missing from the file) and the times agree with that. InputError
    when no such k puts one grid ``c + k / DataRate`` within ``_TIME_BAND`` sample periods
    of every row (the module docstring and ``_TIME_BAND`` give the rule and its reasons)."""
    candidates = [np.arange(time.size)]
    if np.all(np.diff(frame) >= 1) and np.all(frame == np.round(frame)):
        ks = (frame - frame[0]).astype(np.int64)
        if ks[-1] != time.size - 1:
            candidates.insert(0, ks)  # Frame# jumps: frames missing from the file
    # distance (s) of the farthest row from the closest grid c + k / DataRate
    half_spread = [0.5 * float(np.ptp(time - k / rate_hz)) for k in candidates]
    for k, h in zip(candidates, half_spread, strict=True):
        if h < _TIME_BAND / rate_hz - _FLOAT_SLACK_S:
            return k, float(np.max(np.abs(time - time[0] - k / rate_hz)))
    off = min(half_spread)
    med, mean = float(np.median(np.diff(time))), float((time[-1] - time[0]) / (time.size - 1))
    raise InputError(
        f"{p}:DataRate",
        f"{rate_hz} Hz disagrees with the Time column: its rows lie up to {1e3 * off:.4g} ms "
        f"({off * rate_hz:.3g} sample periods) from the closest grid c + k / DataRate, more "
        f"than the {_TIME_BAND} period that rounding can give; the Time column's median step "
        f"is {med:.6g} s, its mean step {mean:.6g} s ({1.0 / mean:.4g} Hz)",
    )


def read_trc(path: str | Path) -> MarkerData:
    """Read an OpenSim TRC file into :class:`MarkerData` (positions in mm, lab frame as stored).

    Honours ``Units`` (m/cm/mm), takes the rate from ``DataRate``, the first frame from the
    first ``Frame#`` and the start time from the first ``Time``; empty fields and ``NaN`` are
    gaps. The legal variants of the module docstring are read with notes; anything truly
    wrong is a one-line InputError naming the file or ``file:field``.
    """
    p = check_input_file(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise InputError(p, "not a TRC text file (not UTF-8 text)") from None
    lines = text.splitlines()
    rate_hz, n_frames_hdr, n_markers, units, labels = _header(p, lines)
    body = [ln for ln in lines[5:] if ln.strip()]
    if not body:
        raise InputError(
            f"{p}:NumFrames", f"header says {n_frames_hdr} frames, file has no data rows"
        )
    arr = _table(p, body, n_markers)
    frame, time = arr[:, 0], arr[:, 1]
    if np.isnan(frame).any() or np.isnan(time).any():
        raise InputError(p, "empty Frame# or Time field in the data")
    dt = np.diff(time)
    if (dt <= 0).any():
        k = int(np.argmax(dt <= 0))
        raise InputError(f"{p}:Time", f"not increasing at frame {int(frame[k + 1])}")
    notes: list[str] = []
    k, dev_s = _frame_index(p, frame, time, rate_hz)
    pts = np.full((int(k[-1]) + 1, n_markers, 3), np.nan)
    pts[k] = arr[:, 2:].reshape(arr.shape[0], n_markers, 3) * UNIT_TO_MM[units]
    pts[np.isnan(pts).any(axis=2)] = np.nan
    _notes(p, notes, n_frames_hdr, arr.shape[0], pts.shape[0], dev_s * rate_hz, dev_s)
    return MarkerData(
        labels=unique_labels(labels, p, notes),
        points_mm=pts,
        rate_hz=rate_hz,
        first_frame=int(frame[0]),
        analog={},
        analog_rate_hz=None,
        source=str(p),
        start_time_s=float(time[0]),
        notes=notes,
    )


def _notes(
    p, notes, n_hdr: int, n_rows: int, n_frames: int, dev_periods: float, dev_s: float
) -> None:
    """The reading notes of :func:`read_trc` (NumFrames, missing frames, a Time column that
    is not exactly ``Time[0] + k / DataRate``, deviating by ``dev_s`` s = ``dev_periods``)."""
    if n_hdr != n_rows:
        read_note(
            notes,
            f"{p}:NumFrames",
            f"header says {n_hdr} frames, the file has {n_rows} rows; all rows read",
        )
    if n_frames != n_rows:
        read_note(
            notes,
            f"{p}:Frame#",
            f"{n_frames - n_rows} frames are missing from the file (Frame# jumps); read as gaps",
        )
    if dev_s > _TIME_NOTE_ABOVE_S:
        read_note(
            notes,
            f"{p}:Time",
            f"the Time column is not exactly Time[0] + k / DataRate (largest deviation "
            f"{1e3 * dev_s:.3g} ms, {dev_periods:.2g} sample periods: rounded or noisy printing); "
            "times taken as Time[0] + k / DataRate",
        )


@dataclass(frozen=True)
class TrcFormat:
    """The layout :func:`write_trc` prints: coordinates in ``units`` (m/cm/mm); coordinates and
    time with ``decimals`` decimals (fixed format); a missing coordinate (NaN) as ``missing``:
    ``"NaN"`` (default: OpenSim 4.6 reads it as a missing marker but refuses rows that end in
    empty fields) or ``""`` (empty fields, as motion-capture exports write them); frames
    numbered from ``first_frame``."""

    units: str = "mm"
    decimals: int = 6
    missing: str = "NaN"
    first_frame: int = 1


def write_trc(
    path: str | Path,
    labels: list[str],
    points_mm: np.ndarray,
    rate_hz: float,
    *,
    start_time_s: float = 0.0,
    fmt: TrcFormat = TrcFormat(),
) -> Path:
    """Write markers to an OpenSim TRC file, deterministically and atomically.

    ``points_mm`` (N, M, 3) in millimetres, converted to ``fmt.units`` (m/cm/mm). Time =
    ``start_time_s + k / rate_hz``; the rest of the layout is ``fmt`` (:class:`TrcFormat`).
    Returns the path written.
    """
    units, first_frame, decimals, missing = fmt.units, fmt.first_frame, fmt.decimals, fmt.missing
    target = Path(path)
    units, labels, pts = check_writer_inputs(target, labels, points_mm, rate_hz, units)
    if any(("\t" in s or not s.strip()) for s in labels):
        raise InputError(target, "marker labels must be non-empty and contain no tabs")
    if missing not in ("NaN", ""):
        raise InputError(f"{target}:missing", f"must be 'NaN' or '', got {missing!r}")
    n, m, _ = pts.shape
    val = pts / UNIT_TO_MM[units]
    val[~np.isfinite(val).all(axis=2)] = np.nan
    rate_s = f"{float(rate_hz):.6g}"
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{target.name}",
        "\t".join(_HEADER_KEYS),
        "\t".join([rate_s, rate_s, str(n), str(m), units, rate_s, str(int(first_frame)), str(n)]),
        "\t".join(["Frame#", "Time"] + [f"{lab}\t\t" for lab in labels]).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, m + 1)),
        "",
    ]
    df = pd.DataFrame(val.reshape(n, 3 * m))
    df.insert(0, "t", start_time_s + np.arange(n, dtype=np.float64) / float(rate_hz))
    df.insert(0, "f", np.arange(int(first_frame), int(first_frame) + n, dtype=np.int64))
    buf = io.StringIO()
    df.to_csv(
        buf,
        sep="\t",
        header=False,
        index=False,
        na_rep=missing,
        float_format=f"%.{int(decimals)}f",
        lineterminator="\n",
    )
    atomic_write_text(target, "\n".join(lines) + "\n" + buf.getvalue())
    return target
