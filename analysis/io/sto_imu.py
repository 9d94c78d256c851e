"""OpenSim / OpenSense ``.sto`` IMU tables (section 3.3, "IMU").

OpenSim's IMU readers (``XsensDataReader``, ``APDMDataReader``) return one table per quantity
(keys ``orientations``, ``angular_velocity``, ``linear_accelerations``, ``magnetic_heading``),
which ``STOFileAdapter`` writes as ``.sto`` files: the usual header (``DataRate``,
``DataType=Quaternion`` or ``Vec3``, ``version=3``, ``OpenSimVersion``, ``endheader``, parsed
by :func:`analysis.io.mot.split_sto_text`), a tab-separated column line ``time <sensor>
<sensor> ...`` and one row per sample whose cells hold a whole quaternion ``w,x,y,z`` (scalar
first, sensor -> Earth, as the readers produce it) or vector ``x,y,z``, comma-separated.

One recording, several files. The files of one recording share a stem and differ by the
quantity's suffix (``walk_orientations.sto``, ``walk_angular_velocity.sto``,
``walk_linear_accelerations.sto``, ``walk_magnetic_heading.sto``; also the names OpenSim's
examples use: ``_quaternions``, ``_gyros``, ``_accelerations`` (or ``_accelerometers``),
``_magnetometers``; the separator before the suffix may be ``_``, ``-`` or none). Give any
one of them: the others are found by the common stem, and a note lists the files read. A
file whose name has no such suffix is read alone (its ``DataType`` must then be
``Quaternion``). The tables must have the same times; a table with no rows (OpenSim writes one
for a quantity the source lacked) is skipped, with a note.

Units: angular velocity rad/s (deg/s when the header says ``inDegrees=yes``), acceleration
m/s^2, magnetic field as stored (OpenSim keeps the source's unit: µT for APDM, Xsens'
arbitrary units otherwise; a note says so). With orientations but no angular velocity, the
angular velocity is the orientation's derivative
(:func:`analysis.core.sensors.imu.gyro_from_orientation`), with a note: an OpenSense
``*_orientations.sto`` table alone is enough for the method. ``time_s`` is the table's
``time`` column.

Reference reader: OpenSim 4.6 ``TimeSeriesTableQuaternion`` / ``TimeSeriesTableVec3``
(docs/imu-formats.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.core.sensors.imu import ImuSeries, gyro_from_orientation
from analysis.errors import InputError
from analysis.io._common import (
    SensorKey,
    parse_numeric_rows,
    read_note,
    read_text,
    resolve_sensor,
)
from analysis.io.mot import split_sto_text

__all__ = ["STO_SUFFIXES", "StoSensor", "find_sto_tables", "read_sto_imu", "sto_series"]

#: signal -> file-name suffixes of its table (the first is OpenSim's table key)
STO_SUFFIXES = {
    "quat": ("orientations", "quaternions"),
    "gyro": ("angular_velocity", "angular_velocities", "gyros", "gyroscopes"),
    "acc": ("linear_accelerations", "accelerations", "accelerometers"),
    "mag": ("magnetic_heading", "magnetometers", "magnetic_field"),
}
_WIDTH = {"quat": 4, "gyro": 3, "acc": 3, "mag": 3}
_DATA_TYPE = {"quat": "Quaternion", "gyro": "Vec3", "acc": "Vec3", "mag": "Vec3"}


@dataclass(frozen=True)
class StoSensor:
    """One sensor (column) of a set of OpenSim IMU tables: its series, name and the rate
    (``DataRate`` of the header, else from the times)."""

    series: ImuSeries
    name: str
    rate_hz: float


@dataclass(frozen=True)
class _Table:
    path: Path
    signal: str
    time_s: np.ndarray
    labels: list[str]
    values: np.ndarray  # (N, M, width)
    rate_hz: float | None
    in_degrees: bool


def _signal_of_name(stem: str) -> tuple[str, str] | None:
    """(signal, the stem without its suffix) from a table's file stem, or None."""
    found = [
        (len(suf), sig, stem[: -len(suf)])
        for sig, sufs in STO_SUFFIXES.items()
        for suf in sufs
        if stem.lower().endswith(suf)
    ]
    if not found:
        return None
    _, sig, base = max(found)
    return sig, base


def find_sto_tables(path: str | Path) -> dict[str, Path]:
    """The tables of the recording ``path`` belongs to: ``{signal: file}`` for the signals
    ``quat``, ``gyro``, ``acc``, ``mag`` whose file exists beside it (module docstring)."""
    p = Path(path)
    named = _signal_of_name(p.stem)
    if named is None:
        return {"": p}
    sig0, base = named
    out = {sig0: p}
    for sig, sufs in STO_SUFFIXES.items():
        if sig == sig0:
            continue
        for suf in sufs:
            cand = p.with_name(f"{base}{suf}{p.suffix}")
            if cand.is_file():
                out[sig] = cand
                break
    return out


def _read_table(p: Path, signal: str) -> _Table:
    """One ``.sto`` table of Vec3 or Quaternion cells (``signal`` ``""``: from its DataType)."""
    text = read_text(p, "an OpenSim .sto table")
    header, cols, body, _sep = split_sto_text(p, text)
    lines = text.split("\n")
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    first = end + 2 + next((i for i, ln in enumerate(lines[end + 1 :]) if ln.strip()), 0) + 1
    dtype = header.fields.get("DataType", "")
    if not signal:
        if dtype != "Quaternion":
            raise InputError(
                p,
                f"cannot tell which quantity this {dtype or 'untyped'} table holds: name it "
                "<trial>_orientations.sto, _angular_velocity.sto, _linear_accelerations.sto or "
                "_magnetic_heading.sto",
            )
        signal = "quat"
    if dtype and dtype != _DATA_TYPE[signal]:
        raise InputError(
            f"{p}:DataType", f"is {dtype}; a {signal} table holds {_DATA_TYPE[signal]}"
        )
    w, labels = _WIDTH[signal], cols[1:]
    names = ["time"] + [f"{lab}[{k}]" for lab in labels for k in range(w)]
    vals = parse_numeric_rows(p, [ln.replace(",", "\t") for ln in body], "\t", names, first)
    t = vals[:, 0]
    if t.size > 1 and (np.isnan(t).any() or (np.diff(t) <= 0).any()):
        i = int(np.argmax(~(np.diff(t) > 0)))
        raise InputError(f"{p}:time", f"not increasing at data row {i + 2}")
    rate = header.fields.get("DataRate")
    try:
        rate_hz = float(rate) if rate is not None else None
    except ValueError:
        raise InputError(f"{p}:DataRate", f"not a number: {rate!r}") from None
    values = vals[:, 1:].reshape(t.size, len(labels), w)
    return _Table(p, signal, t, labels, values, rate_hz, bool(header.in_degrees))


def _tables(p: Path, notes: list[str]) -> list[_Table]:
    """The recording's non-empty tables, checked to share their times."""
    files = find_sto_tables(p)
    tables = [_read_table(f, sig) for sig, f in files.items()]
    if len(files) > 1:
        read_note(notes, p, "tables read: " + ", ".join(f.name for f in files.values()))
    empty = [t for t in tables if t.time_s.size == 0]
    tables = [t for t in tables if t.time_s.size]
    for t in empty:
        read_note(notes, t.path, f"no rows: the recording has no {t.signal} data")
    if not tables:
        raise InputError(p, "no data rows")
    ref = tables[0]
    for t in tables[1:]:
        same = t.time_s.shape == ref.time_s.shape and np.allclose(t.time_s, ref.time_s, atol=1e-9)
        if not same:
            raise InputError(f"{t.path}:time", f"differs from the time of {ref.path.name}")
    return tables


def sto_series(
    where: str, time_s: np.ndarray, signals: dict[str, np.ndarray], notes: list[str]
) -> ImuSeries:
    """The one :class:`~analysis.core.sensors.imu.ImuSeries` of an OpenSim IMU table sensor (section
    3.3): ``signals`` ``quat`` (N, 4) scalar first (normalised here), ``gyro`` (rad/s),
    ``acc``, ``mag`` (N, 3), any of them absent (module docstring)."""
    q = signals.get("quat")
    if q is not None:
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        q = np.where(norm > 0.5, q / np.where(norm > 0, norm, 1.0), np.nan)
    gyro = signals.get("gyro")
    if gyro is None and q is not None:
        read_note(notes, where, "no angular-velocity table: angular velocity from the orientation")
        gyro = gyro_from_orientation(time_s, q)
    return ImuSeries(time_s, q, gyro, signals.get("acc"), signals.get("mag"))


def read_sto_imu(
    path: str | Path, names: Sequence[str] | None = None, *, notes: list[str] | None = None
) -> dict[str, StoSensor]:
    """The sensors of the OpenSim IMU tables of one recording, given any one of its files
    (module docstring), keyed by the names asked for (a column label, or a unique
    case-insensitive one) or by every column label. One-line InputError naming the file or
    ``file:field`` for a cell that is not a number, a row with too few cells, a DataType
    that does not fit the file's name, times that do not increase or differ between the
    tables, or an unknown name."""
    p = Path(path)
    notes = [] if notes is None else notes
    tables = _tables(p, notes)
    labels = list(dict.fromkeys(lab for t in tables for lab in t.labels))
    keys = [SensorKey(lab, lab) for lab in labels]
    chosen = labels if names is None else list(dict.fromkeys(names))
    idx = {n: resolve_sensor(p, keys, n) for n in chosen}
    if any(t.signal == "mag" for t in tables):
        read_note(notes, p, "magnetometer table read as uT (OpenSim keeps the source's unit)")
    rate = tables[0].rate_hz or (1.0 / float(np.median(np.diff(tables[0].time_s))))
    out = {}
    for name, i in idx.items():
        lab = labels[i]
        sig = {}
        for t in tables:
            if lab in t.labels:
                v = t.values[:, t.labels.index(lab), :]
                sig[t.signal] = np.deg2rad(v) if t.signal == "gyro" and t.in_degrees else v
        series = sto_series(f"{p}:{lab}", tables[0].time_s, sig, notes)
        out[name] = StoSensor(series, lab, float(rate))
    return out
