"""Xsens MT Manager / MT Software Suite text exports, one file per sensor (section 3.3, "IMU").

An export is ``//`` comment lines, one line of column names, and one line per sample.

Header. Three forms are read: the older ``// Start Time`` / ``// Update Rate: 100.0Hz`` /
``// Filter Profile`` lines, the MT Manager 2019-2022 ``// General information:`` block
(``//  DeviceId: 00B42D4B``, ``// Coordinate system: ENU``; no sample rate), or no header.
``key: value`` lines are kept (:attr:`XsensTable.header`).

Delimiter, from the column line: tab, else semicolon, else comma, else a single space (the
space export writes one space per field, so empty fields are runs of spaces). An empty field
and ``NaN`` are missing values (NaN); a trailing delimiter is ignored; line ends ``\\n``,
``\\r\\n`` or ``\\r``; a UTF-8 byte-order mark is ignored.

Signals (columns by name, any order, other columns ignored):

* ``Acc_X Acc_Y Acc_Z``: specific force in the sensor frame, m/s^2 (``acc_m_s2``);
  ``FreeAcc_*`` (the Earth-frame acceleration with gravity removed) is not the accelerometer
  signal and is not read (a note says so). Without ``Acc_*``, ``dv[1..3]`` (the strapdown
  velocity increments of one sample) give it as ``dv * rate``, with a note.
* ``Gyr_X Gyr_Y Gyr_Z``: angular velocity in the sensor frame, rad/s. Without them,
  ``dq_W..dq_Z`` (the orientation increment of one sample) give it as the increment's
  rotation vector times the rate; without either, an orientation gives it
  (:func:`analysis.core.sensors.imu.gyro_from_orientation`); each with a note. With neither a
  gyroscope nor an orientation the file is read (``gyro_rad_s`` None): the method that needs
  them says so (:func:`analysis.io.imu.require_signals`).
* ``Mag_X Mag_Y Mag_Z``: magnetic field in arbitrary units normalised to the field magnitude
  at the sensor's magnetic calibration (1 a.u. = that field; the file states no unit): read
  as ``a.u. * XSENS_MAG_UT_PER_AU`` µT, a nominal Earth-field magnitude, with a note. Only
  the field's direction and relative magnitude carry information; the 9D orientation option
  (VQF) takes any unit.
* orientation, sensor -> Earth (ENU unless ``Coordinate system`` says otherwise), the first
  form present of: ``Quat_q0..q3`` (scalar first), ``Mat[i][j]`` (element row i, column j
  of the rotation matrix R_GS; the export lists it column by column, ``Mat[1][1] Mat[2][1]
  Mat[3][1] Mat[1][2]...``; columns are found by name), ``Roll Pitch Yaw`` (degrees, Xsens'
  convention R_GS = Rz(yaw) Ry(pitch) Rx(roll)). Quaternions are normalised; a row whose
  quaternion has norm below 0.5 (an all-zero placeholder) is NaN, with a note. A matrix is
  converted as written (Markley's method, normalised; not projected onto the nearest
  rotation first, as OpenSim does not), and a row further than ``MATRIX_TOLERANCE`` from the
  rotation it gives is NaN, with a note.

Time (:func:`xsens_clocks`, the pairing rule of one recording's files, also for one file):
``PacketCounter`` (16-bit, its wrap-around unwrapped), else ``SampleTimeFine`` (32-bit, units
of 100 µs), else the ``UTC_*`` columns, else the row number. ``time_s = (counter -
first counter of the recording) / rate``: dropped packets leave gaps (a note), a repeated
counter or one that goes back is a one-line error. The sample rate is the header's ``Update
Rate``, else the median ``SampleTimeFine`` or UTC step, else the caller's ``rate_hz``, else
40 Hz with a note: OpenSim 4.6's ``XsensDataReader`` assumes 40 Hz when a file has no
``Update Rate`` (MT Manager 2019 and later write none).

Reference reader: OpenSim 4.6 ``XsensDataReader``. It reads the same values (acc, gyro, mag
as stored; the matrix as above; ``Quat`` columns first), but places sample k at k / rate,
pairs the files of a recording by row and refuses files of different lengths; here the
packet counters pair them, each file keeps its samples and dropped packets keep their place
in time. It reads ``Roll Pitch Yaw``
as radians in body-fixed X-Y-Z order (so its orientation of an Euler-only export is not the
file's), and gives an identity orientation to a file without one (here: None).
docs/imu-formats.md lists what was compared and the agreement measured.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from analysis.core.sensors.imu import ImuSeries, gyro_from_orientation
from analysis.errors import InputError
from analysis.io._common import NOMINAL_EARTH_FIELD_UT, parse_numeric_rows, read_note, read_text

__all__ = [
    "XSENS_DEFAULT_RATE_HZ",
    "XSENS_MAG_UT_PER_AU",
    "XsensTable",
    "is_xsens_text",
    "read_xsens",
    "read_xsens_files",
    "read_xsens_table",
    "xsens_clocks",
    "xsens_series",
]

#: OpenSim 4.6 XsensDataReader's sample rate for a file without ``// Update Rate``
XSENS_DEFAULT_RATE_HZ = 40.0
#: µT per Xsens magnetometer unit (a.u. = the field at calibration; a nominal Earth field)
XSENS_MAG_UT_PER_AU = NOMINAL_EARTH_FIELD_UT
#: PacketCounter is a 16-bit counter
PACKET_COUNTER_MODULUS = 2**16
#: SampleTimeFine is a 32-bit count of 100 µs ticks
SAMPLE_TIME_FINE_MODULUS = 2**32
SAMPLE_TIME_FINE_HZ = 10_000.0

_ACC = ("Acc_X", "Acc_Y", "Acc_Z")
_GYR = ("Gyr_X", "Gyr_Y", "Gyr_Z")
_MAG = ("Mag_X", "Mag_Y", "Mag_Z")
_DV = ("dv[1]", "dv[2]", "dv[3]")
_DQ = ("dq_W", "dq_X", "dq_Y", "dq_Z")
_QUAT = ("Quat_q0", "Quat_q1", "Quat_q2", "Quat_q3")
_MAT = tuple(f"Mat[{i}][{j}]" for j in (1, 2, 3) for i in (1, 2, 3))
_EULER = ("Roll", "Pitch", "Yaw")
_UTC = ("UTC_Year", "UTC_Month", "UTC_Day", "UTC_Hour", "UTC_Minute", "UTC_Second")
#: columns that make a line the column line of an export
_KNOWN = {"PacketCounter", "SampleTimeFine", *_ACC, *_GYR, *_QUAT, *_MAT, *_EULER, *_DQ}
_DEVICE_IN_NAME = re.compile(r"(?:^|[_-])([0-9A-Fa-f]{8})$")


@dataclass(frozen=True)
class XsensTable:
    """One Xsens export as read: ``header`` (``key: value`` comment lines), the sensor's
    ``device_id`` (header ``DeviceId``, else the 8 hex digits ending the file name, else the
    file stem), ``columns`` and ``values`` (N, C) float (NaN for empty fields), the
    ``delimiter``, the header's ``Update Rate`` in Hz (None when absent)."""

    path: Path
    header: dict[str, str]
    device_id: str
    columns: list[str]
    values: np.ndarray
    delimiter: str
    header_rate_hz: float | None
    notes: list[str] = field(default_factory=list)

    @property
    def n_samples(self) -> int:
        """Number of data lines N."""
        return int(self.values.shape[0])

    def has(self, names: Sequence[str]) -> bool:
        """True when every column of ``names`` is present."""
        return all(n in self.columns for n in names)

    def get(self, names: Sequence[str]) -> np.ndarray | None:
        """The columns ``names`` as an (N, len(names)) array; None when none is present; an
        InputError naming the first missing one when only some are (an incomplete group)."""
        have = [n in self.columns for n in names]
        if not any(have):
            return None
        if not all(have):
            missing = names[have.index(False)]
            raise InputError(
                f"{self.path}:{missing}", f"missing column (the file has {names[have.index(True)]})"
            )
        return self.values[:, [self.columns.index(n) for n in names]]


def _split_header(p: Path, lines: list[str]) -> tuple[dict[str, str], int]:
    """``key: value`` pairs of the leading ``//`` lines and the index of the column line."""
    header: dict[str, str] = {}
    k = 0
    while k < len(lines) and (lines[k].startswith("//") or not lines[k].strip()):
        key, sep, value = lines[k][2:].partition(":")
        if sep and key.strip():
            header.setdefault(key.strip(), value.strip())
        k += 1
    if k >= len(lines):
        raise InputError(p, "no column line after the '//' header: not an Xsens export")
    return header, k


def _delimiter(line: str) -> str:
    for sep in ("\t", ";", ","):
        if sep in line:
            return sep
    return " "


def _column_names(p: Path, line: str, sep: str) -> list[str]:
    cols = [c.strip() for c in line.split(sep)]
    while cols and not cols[-1]:
        cols.pop()
    if not _KNOWN & set(cols):
        raise InputError(
            p,
            f"not an Xsens export: the column line has none of PacketCounter, Acc_X, Gyr_X, "
            f"Quat_q0, Mat[1][1], Roll ({line[:60]!r})",
        )
    dup = sorted({c for c in cols if cols.count(c) > 1 and c})
    if dup:
        raise InputError(f"{p}:{dup[0]}", "column appears twice")
    return cols


def _rate_from_header(p: Path, header: dict[str, str]) -> float | None:
    raw = header.get("Update Rate")
    if raw is None:
        return None
    m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*(?:hz)?\s*", raw, flags=re.IGNORECASE)
    try:
        rate = float(m[1]) if m else float("nan")
    except ValueError:
        rate = float("nan")
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"{p}:Update Rate", f"not a sample rate in Hz: {raw!r}")
    return rate


def is_xsens_text(text: str) -> bool:
    """Whether a text (the start of a file) looks like an Xsens export: a ``//`` header or a
    first line naming Xsens columns (``PacketCounter``, ``Acc_X``, ...)."""
    lines = [ln for ln in text.split("\n") if ln.strip()]
    if not lines:
        return False
    if lines[0].startswith("//"):
        return True
    return bool(_KNOWN & {c.strip() for c in lines[0].split(_delimiter(lines[0]))})


def read_xsens_table(path: str | Path) -> XsensTable:
    """Read one Xsens text export into an :class:`XsensTable` (module docstring: header,
    delimiter, missing values). One-line InputError naming the file (or ``file:column``) for
    a file without a column line, duplicated columns, a line with fewer fields than columns
    (truncated, or another delimiter inside the file), a value that is not a number, or no
    data line."""
    text = read_text(path, "an Xsens text export")
    p = Path(path)
    lines = text.split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    header, k = _split_header(p, lines)
    sep = _delimiter(lines[k])
    cols = _column_names(p, lines[k], sep)
    body = lines[k + 1 :]
    if "" in body:
        raise InputError(p, f"line {k + 2 + body.index('')} is empty inside the data")
    if not body:
        raise InputError(p, "no data lines after the column line")
    values = parse_numeric_rows(p, body, sep, cols, first_line=k + 2)
    m = _DEVICE_IN_NAME.search(p.stem)
    device = header.get("DeviceId") or (m[1].upper() if m else p.stem)
    return XsensTable(p, header, device, cols, values, sep, _rate_from_header(p, header))


# ----------------------------------------------------------------------------- clocks
def _unwrapped(p: Path, name: str, raw: np.ndarray, modulus: int) -> np.ndarray:
    """A counter's values unwrapped into an increasing integer series (int64); InputError
    for a repeated value or one that goes back (a step of half the range or more)."""
    c = raw.astype(np.int64)
    step = np.mod(np.diff(c), modulus)
    if (step == 0).any():
        i = int(np.argmax(step == 0))
        raise InputError(f"{p}:{name}", f"repeated value {c[i]} at data lines {i + 1}-{i + 2}")
    back = step >= modulus // 2
    if back.any():
        i = int(np.argmax(back))
        raise InputError(f"{p}:{name}", f"goes back at data line {i + 2} ({c[i]} -> {c[i + 1]})")
    return c[0] + np.concatenate([[0], np.cumsum(step)])


def _counter(t: XsensTable, name: str) -> np.ndarray | None:
    """A complete integer counter column (no NaN), or None."""
    if name not in t.columns or t.n_samples == 0:
        return None
    v = t.values[:, t.columns.index(name)]
    if np.isnan(v).any() or (v < 0).any() or (v != np.round(v)).any():
        return None
    return v


def _utc_s(t: XsensTable) -> np.ndarray | None:
    """Seconds since the Unix epoch from the ``UTC_*`` columns (+ ``UTC_Nano``), or None
    when they are absent, incomplete or not valid dates."""
    import pandas as pd

    if not t.has(_UTC) or t.n_samples == 0:
        return None
    v = t.get(_UTC)
    if np.isnan(v).any():
        return None
    parts = dict(
        zip(("year", "month", "day", "hour", "minute", "second"), v.T.astype(int), strict=True)
    )
    try:
        stamp = pd.to_datetime(pd.DataFrame(parts)).to_numpy().astype("datetime64[ns]")
    except (ValueError, OverflowError):
        return None
    nano = t.get(("UTC_Nano",))
    frac = 0.0 if nano is None else np.nan_to_num(nano[:, 0]) * 1e-9
    return stamp.astype(np.int64) * 1e-9 + frac


def _aligned(p_list, name, series, modulus) -> list[np.ndarray]:
    """Counters of several files unwrapped onto one count: each file's first value is put at
    the offset nearest (modulo ``modulus``) to the first file's first value."""
    ref = int(series[0][0])
    out = []
    for p, raw in zip(p_list, series, strict=True):
        u = _unwrapped(p, name, raw, modulus)
        shift = (int(raw[0]) - ref + modulus // 2) % modulus - modulus // 2
        out.append(u - int(raw[0]) + ref + shift)
    return out


def _clock_counts(tables: Sequence[XsensTable], notes) -> tuple[str, list[np.ndarray]] | None:
    """(clock name, counts of each file) from the first counter every file has complete; a
    note for a counter column with empty or non-integer values (not used as the clock)."""
    paths = [t.path for t in tables]
    for name, modulus in (
        ("PacketCounter", PACKET_COUNTER_MODULUS),
        ("SampleTimeFine", SAMPLE_TIME_FINE_MODULUS),
    ):
        vals = [_counter(t, name) for t in tables]
        if all(v is not None and v.size for v in vals):
            return name, _aligned(paths, name, vals, modulus)
        for t, v in zip(tables, vals, strict=True):
            column = t.get((name,))
            if v is None and column is not None and np.isfinite(column).any():
                read_note(notes, f"{t.path}:{name}", "empty or non-integer values: not the clock")
    return None


def _rate(tables, rate_hz: float | None, notes: list[str]) -> float:
    """The recording's sample rate (module docstring, "Time")."""
    header = {t.header_rate_hz for t in tables if t.header_rate_hz is not None}
    where = tables[0].path
    if rate_hz is not None:
        if header and min(abs(r - rate_hz) for r in header) > 1e-6 * rate_hz:
            read_note(notes, where, f"Update Rate {sorted(header)} Hz replaced by {rate_hz:g} Hz")
        return float(rate_hz)
    if len(header) > 1:
        raise InputError(where, f"the files disagree on Update Rate: {sorted(header)} Hz")
    if header:
        return header.pop()
    stf = [_counter(t, "SampleTimeFine") for t in tables]
    if all(v is not None and v.size > 1 for v in stf):
        steps = np.concatenate([np.mod(np.diff(v), SAMPLE_TIME_FINE_MODULUS) for v in stf])
        rate = SAMPLE_TIME_FINE_HZ / float(np.median(steps))
        read_note(notes, where, f"no Update Rate: {rate:.6g} Hz from SampleTimeFine")
        return rate
    utc = [_utc_s(t) for t in tables]
    if all(u is not None and u.size > 1 for u in utc):
        rate = 1.0 / float(np.median(np.concatenate([np.diff(u) for u in utc])))
        read_note(notes, where, f"no Update Rate: {rate:.6g} Hz from the UTC columns")
        return rate
    read_note(
        notes,
        where,
        f"no Update Rate, SampleTimeFine or UTC time: {XSENS_DEFAULT_RATE_HZ:g} Hz assumed, as "
        "OpenSim's XsensDataReader does (give the true rate to override it)",
    )
    return XSENS_DEFAULT_RATE_HZ


def xsens_clocks(
    tables: Sequence[XsensTable], rate_hz: float | None = None, notes: list[str] | None = None
) -> tuple[list[np.ndarray], float, str]:
    """Sample times of the files of one recording on one clock, the sample rate and the
    clock used: the pairing rule of one-file-per-sensor recordings (module docstring,
    "Time"; docs/imu-formats.md).

    ``PacketCounter`` when every file has a complete one, else ``SampleTimeFine``, else the
    ``UTC_*`` columns, else the row number (a note: the files are then assumed to start
    together). Counters are unwrapped (16-bit / 32-bit) and aligned across files by their
    first values (modulo the counter's range), and ``time_s = (count - earliest first
    count) / rate``: t = 0 s at the recording's first sample, dropped packets leave gaps (a
    note per file). A repeated or decreasing counter is a one-line InputError naming
    ``file:column``.
    """
    notes = [] if notes is None else notes
    found = _clock_counts(tables, notes)
    if found is not None:
        clock, counts = found
        rate = _rate(tables, rate_hz, notes)
        tick = 1.0 / rate if clock == "PacketCounter" else 1.0 / SAMPLE_TIME_FINE_HZ
        origin = min(int(c[0]) for c in counts)
        for t, c in zip(tables, counts, strict=True):
            _note_drops(t, c, clock, rate, notes)
        return [(c - origin) * tick for c in counts], rate, clock
    rate = _rate(tables, rate_hz, notes)
    utc = [_utc_s(t) for t in tables]
    if all(u is not None for u in utc):
        origin = min(float(u[0]) for u in utc)
        return [u - origin for u in utc], rate, "UTC"
    if len(tables) > 1:
        read_note(
            notes,
            tables[0].path,
            "no PacketCounter, SampleTimeFine or UTC time in every file: the files are paired "
            "by row (assumed to start together), as OpenSim's XsensDataReader pairs them",
        )
    return [np.arange(t.n_samples) / rate for t in tables], rate, "row"


def _note_drops(t: XsensTable, counts: np.ndarray, clock: str, rate: float, notes) -> None:
    """One note per file with dropped packets (counter steps longer than one sample)."""
    if counts.size < 2:
        return
    per_sample = 1.0 if clock == "PacketCounter" else SAMPLE_TIME_FINE_HZ / rate
    missing = np.round(np.diff(counts) / per_sample) - 1
    n = int(missing[missing > 0].sum())
    if n:
        read_note(
            notes,
            f"{t.path}:{clock}",
            f"{n} samples missing (dropped packets); the others keep their times",
        )


# ----------------------------------------------------------------------------- signals
def _orientation(t: XsensTable, notes: list[str]) -> tuple[np.ndarray | None, str]:
    """(quat_wxyz sensor -> Earth or None, the columns it came from)."""
    forms = [("Quat_q0..q3", _QUAT), ("Mat[i][j]", _MAT), ("Roll/Pitch/Yaw", _EULER)]
    present = [(label, cols) for label, cols in forms if t.get(cols) is not None]
    if not present:
        return None, ""
    label, cols = present[0]
    v = t.get(cols)
    if len(present) > 1:
        others = ", ".join(lab for lab, _ in present[1:])
        read_note(notes, t.path, f"orientation from {label}; {others} also present, not used")
    ok = np.isfinite(v).all(axis=1)
    q = np.full((t.n_samples, 4), np.nan)
    if cols is _QUAT:
        norm = np.linalg.norm(v, axis=1)
        zero = ok & (norm < 0.5)
        ok &= ~zero
        q[ok] = v[ok] / norm[ok, None]
        if zero.any():
            read_note(notes, t.path, f"{int(zero.sum())} rows with a zero quaternion read as NaN")
    elif cols is _MAT and ok.any():
        q[ok] = _matrix_quaternions(t, v[ok], notes)
    elif ok.any():
        q[ok] = Rotation.from_euler("ZYX", v[ok][:, ::-1], degrees=True).as_quat(scalar_first=True)
    return q, label


#: a ``Mat[i][j]`` row further than this from its rotation (any entry) is not a rotation
MATRIX_TOLERANCE = 1e-3


def _matrix_quaternions(t: XsensTable, rows: np.ndarray, notes: list[str]) -> np.ndarray:
    """Scalar-first quaternions of ``Mat[i][j]`` rows (N, 9), listed column by column.

    Markley's conversion (scipy's ``from_matrix``) of the matrix as written (6 decimals, so
    orthogonal to ~1e-6), normalised; a row further than :data:`MATRIX_TOLERANCE` from the
    rotation it gives (an all-zero placeholder, a reflection) is NaN, with a note. (Projecting
    every matrix onto the nearest rotation first, by SVD, changes the quaternions by < 5e-7 on
    the real files and takes 50 times longer.)"""
    mats = rows.reshape(-1, 3, 3).transpose(0, 2, 1)  # the export lists columns first
    with np.errstate(invalid="ignore", divide="ignore"):
        q = Rotation.from_matrix(mats, assume_valid=True).as_quat(scalar_first=True)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    good = np.isfinite(q).all(axis=1)
    back = np.full_like(mats, np.inf)
    back[good] = Rotation.from_quat(q[good], scalar_first=True).as_matrix()
    bad = ~(np.abs(back - mats).max(axis=(1, 2)) <= MATRIX_TOLERANCE)
    if bad.any():
        q[bad] = np.nan
        read_note(
            notes, t.path, f"{int(bad.sum())} rows whose Mat[i][j] is not a rotation read as NaN"
        )
    return q


def _acc(t: XsensTable, rate: float, notes: list[str]) -> np.ndarray | None:
    acc = t.get(_ACC)
    free = [c for c in t.columns if c.startswith("FreeAcc_")]
    if free:
        read_note(
            notes,
            t.path,
            f"{', '.join(free)} (Earth-frame acceleration without gravity) not "
            "read: the accelerometer signal is Acc_X..Z" + ("" if acc is not None else ", absent"),
        )
    if acc is None and t.get(_DV) is not None:
        read_note(notes, t.path, f"no Acc_X..Z: specific force from dv[1..3] x {rate:g} Hz")
        return t.get(_DV) * rate
    return acc


def _gyro(t: XsensTable, time_s, rate: float, quat, notes: list[str]) -> np.ndarray | None:
    gyro = t.get(_GYR)
    if gyro is not None:
        return gyro
    dq = t.get(_DQ)
    if dq is not None:
        read_note(notes, t.path, f"no Gyr_X..Z: angular velocity from dq_W..Z x {rate:g} Hz")
        out = np.full((t.n_samples, 3), np.nan)
        ok = np.isfinite(dq).all(axis=1) & (np.linalg.norm(dq, axis=1) > 0.5)
        out[ok] = Rotation.from_quat(dq[ok], scalar_first=True).as_rotvec() * rate
        return out
    if quat is not None:
        read_note(notes, t.path, "no gyroscope: angular velocity from the orientation's derivative")
        return gyro_from_orientation(time_s, quat)
    return None


def xsens_series(t: XsensTable, time_s: np.ndarray, rate_hz: float, notes: list[str]) -> ImuSeries:
    """The one :class:`~analysis.core.sensors.imu.ImuSeries` of an Xsens export (section 3.3, "IMU"):
    accelerometer, gyroscope, magnetometer and orientation by the rules of the module
    docstring, on the times ``time_s`` (:func:`xsens_clocks`) at ``rate_hz``."""
    quat, _ = _orientation(t, notes)
    mag = t.get(_MAG)
    if mag is not None:
        read_note(
            notes,
            t.path,
            f"Mag_X..Z in Xsens arbitrary units (1 = the field at calibration) "
            f"read as x {XSENS_MAG_UT_PER_AU:g} uT (a nominal Earth field)",
        )
        mag = mag * XSENS_MAG_UT_PER_AU
    return ImuSeries(
        time_s,
        quat,
        _gyro(t, time_s, rate_hz, quat, notes),
        _acc(t, rate_hz, notes),
        mag,
    )


@dataclass(frozen=True)
class XsensSensor:
    """One sensor of an Xsens recording: its series, device ID, sample rate, clock used
    (``PacketCounter``, ``SampleTimeFine``, ``UTC`` or ``row``) and file."""

    series: ImuSeries
    device_id: str
    rate_hz: float
    clock: str
    path: Path


def read_xsens_files(
    paths: Mapping[str, str | Path],
    *,
    rate_hz: float | None = None,
    notes: list[str] | None = None,
) -> dict[str, XsensSensor]:
    """The Xsens exports of one recording, one file per sensor (``{name: file}``), on one
    clock (:func:`xsens_clocks`): ``{name: XsensSensor}``. ``rate_hz`` overrides the files'
    sample rate. Notes go to ``notes`` (and are emitted as ReadWarnings)."""
    notes = [] if notes is None else notes
    if not paths:
        raise InputError("xsens", "no files given")
    tables = {name: read_xsens_table(path) for name, path in paths.items()}
    times, rate, clock = xsens_clocks(list(tables.values()), rate_hz, notes)
    return {
        name: XsensSensor(xsens_series(t, ts, rate, notes), t.device_id, rate, clock, t.path)
        for (name, t), ts in zip(tables.items(), times, strict=True)
    }


def read_xsens(
    path: str | Path, *, rate_hz: float | None = None, notes: list[str] | None = None
) -> XsensSensor:
    """One Xsens export on its own (time 0 s at its first sample): :func:`read_xsens_files`
    with one file."""
    return read_xsens_files({"sensor": path}, rate_hz=rate_hz, notes=notes)["sensor"]
