"""APDM Motion Studio CSV exports: several sensors in one comma-separated file (section 3.3).

Two layouts, told apart by the first line (as OpenSim's ``APDMDataReader`` tells them):

* ``Test Name:,<name>`` then ``Sample Rate:,128,Hz``, a line of column labels ``Time``,
  ``<label>/Acceleration/X``, ``<label>/Angular Velocity/X``, ``<label>/Magnetic Field/X``,
  ``<label>/Orientation/Scalar``, ``.../X|Y|Z`` (and others, e.g. ``Temperature``,
  ``Pressure``: not read), a line of units (``s``, ``m/s^2``, ``rad/s``, ``uT``; ``g``,
  ``deg/s``, ``mT``... are converted, :data:`analysis.io._common.IMU_UNITS`) and the data.
  ``Time`` is in the file's unit (s) on the recording's clock, shared by its sensors.
* ``Format=7``: line 1 holds each sensor's ID and, three columns on, its label (``5718,,,
  Lumbar``); line 2 the quantities (``Accelerometer``, ``Gyroscope``, ``Magnetometer``,
  ``Barometer``, ``Orientation``, each over its columns), line 3 the components (``X Y Z``;
  ``S X Y Z`` for the orientation); ``Time`` in µs since the Unix epoch. The layout states
  no units: APDM's SI units are read (m/s^2, rad/s, µT), with a note. ``time_s`` starts at
  0 s at the first line; the sample rate comes from the Time steps (OpenSim assumes 128 Hz).

Orientation: a scalar-first quaternion, sensor -> Earth (APDM's convention, the same as the
Opal HDF5 ``/Processed/<id>/Orientation``; OpenSim reads the four columns as W, X, Y, Z).
A sensor without a gyroscope but with an orientation gets the orientation's derivative
(:func:`analysis.core.sensors.imu.gyro_from_orientation`), with a note.

Reference reader: OpenSim 4.6 ``APDMDataReader``, which reads the same values and places
sample k at k / rate (the ``Sample Rate`` line, or 128 Hz for Format=7) rather than at the
file's Time. docs/imu-formats.md lists the agreement measured.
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
    imu_unit_factor,
    parse_numeric_rows,
    read_note,
    read_text,
    resolve_sensor,
)

__all__ = ["ApdmSensor", "apdm_sensor_keys", "apdm_series", "is_apdm_csv", "read_apdm_csv"]

#: signal -> (Test Name layout quantity, Format=7 quantity, components, kind of unit)
_SIGNALS = {
    "acc": ("Acceleration", "Accelerometer", ("X", "Y", "Z"), "acc"),
    "gyro": ("Angular Velocity", "Gyroscope", ("X", "Y", "Z"), "gyro"),
    "mag": ("Magnetic Field", "Magnetometer", ("X", "Y", "Z"), "mag"),
    "quat": ("Orientation", "Orientation", ("Scalar", "X", "Y", "Z"), None),
}
_FORMAT7_COMPONENTS = {"quat": ("S", "X", "Y", "Z")}


@dataclass(frozen=True)
class ApdmSensor:
    """One sensor of an APDM CSV export: its series, ID (Format=7; ``""`` in the Test Name
    layout, which has none), label and sample rate."""

    series: ImuSeries
    sensor_id: str
    label: str
    rate_hz: float


@dataclass(frozen=True)
class _Layout:
    """Where each sensor's signals are: ``columns[label][signal]`` -> column indices, the
    unit factor of each signal, the Time column's factor to seconds, the data lines."""

    keys: list[SensorKey]
    columns: dict[str, dict[str, list[int]]]
    factors: dict[str, dict[str, float]]
    time_factor: float
    header_rate_hz: float | None
    names: list[str]
    body: list[str]
    first_line: int
    epoch_time: bool


def is_apdm_csv(text: str) -> bool:
    """Whether a text (the start of a file) is an APDM CSV export (``Test Name:`` or
    ``Format=`` first line)."""
    first = text.lstrip("\ufeff").split("\n", 1)[0]
    return first.startswith("Test Name") or first.startswith("Format=")


def _fields(line: str) -> list[str]:
    return [c.strip() for c in line.split(",")]


def _test_name_rate(p: Path, line: str) -> float | None:
    f = _fields(line)
    if not f or not f[0].lower().startswith("sample rate"):
        return None
    try:
        rate = float(f[1])
    except (IndexError, ValueError):
        raise InputError(f"{p}:Sample Rate", f"not a number: {line[:40]!r}") from None
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"{p}:Sample Rate", f"must be > 0 Hz, got {rate:g}")
    return rate


def _test_name_layout(p: Path, lines: list[str]) -> _Layout:
    """Columns of the ``Test Name`` layout (module docstring)."""
    if len(lines) < 4:
        raise InputError(p, "APDM CSV export shorter than its four header lines")
    rate = _test_name_rate(p, lines[1])
    k = 2 if rate is not None else 1
    names, units = _fields(lines[k]), _fields(lines[k + 1])
    units += [""] * (len(names) - len(units))
    if not names or names[0] != "Time":
        raise InputError(f"{p}:Time", f"first column must be 'Time', got {names[0]!r}")
    by_label: dict[str, dict[str, list[int]]] = {}
    for sig, (qty, _, comps, _kind) in _SIGNALS.items():
        for c, comp in enumerate(comps):
            suffix = f"/{qty}/{comp}"
            for j, name in enumerate(names):
                if name.endswith(suffix) and len(name) > len(suffix):
                    cols = by_label.setdefault(name[: -len(suffix)], {}).setdefault(
                        sig, [-1] * len(comps)
                    )
                    cols[c] = j
    columns, factors = _checked(p, by_label, names, units)
    keys = [SensorKey(lab, "") for lab in columns]
    tf = imu_unit_factor("time", units[0] or "s", f"{p}:Time")
    return _Layout(keys, columns, factors, tf, rate, names, lines[k + 2 :], k + 3, False)


def _checked(p: Path, by_label, names, units) -> tuple[dict, dict]:
    """Complete signal groups only (a partial one is an InputError naming its first missing
    column) and each group's unit factor (one unit per group)."""
    columns, factors = {}, {}
    for lab, sigs in by_label.items():
        columns[lab], factors[lab] = {}, {}
        for sig, cols in sigs.items():
            qty, _, comps, kind = _SIGNALS[sig]
            if -1 in cols:
                raise InputError(f"{p}:{lab}/{qty}/{comps[cols.index(-1)]}", "missing column")
            group_units = {units[j] for j in cols}
            if len(group_units) > 1:
                raise InputError(f"{p}:{names[cols[0]]}", f"mixed units {sorted(group_units)}")
            unit = group_units.pop()
            where = f"{p}:{names[cols[0]]}"
            factors[lab][sig] = 1.0 if kind is None else imu_unit_factor(kind, unit, where)
            columns[lab][sig] = cols
    if not columns:
        raise InputError(p, "no '<label>/Acceleration/X'-style columns: no sensor found")
    return columns, factors


def _format7_layout(p: Path, lines: list[str], notes: list[str]) -> _Layout:
    """Columns of the ``Format=7`` layout (module docstring)."""
    if len(lines) < 4:
        raise InputError(p, "APDM Format=7 export shorter than its three header lines")
    ids, qty, comp = _fields(lines[0]), _fields(lines[1]), _fields(lines[2])
    width = len(qty)
    ids += [""] * (width - len(ids))
    comp += [""] * (width - len(comp))
    filled = []
    for q in qty:  # a quantity names its first column; the next empty ones are its others
        filled.append(q or (filled[-1] if filled else ""))
    starts = [j for j in range(1, width) if ids[j] and (j + 3 >= width or ids[j + 3])]
    if not starts or qty[0] != "Time":
        raise InputError(p, "Format=7 header without sensor IDs and labels or a Time column")
    columns, factors, keys = {}, {}, []
    for n, j0 in enumerate(starts):
        j1 = starts[n + 1] if n + 1 < len(starts) else width
        label = ids[j0 + 3] if j0 + 3 < width else ids[j0]
        keys.append(SensorKey(label, ids[j0]))
        columns[label], factors[label] = _format7_block(p, label, filled, comp, j0, j1)
    read_note(notes, p, "Format=7 states no units: m/s^2, rad/s and uT assumed (APDM's SI)")
    names = ["Time"] + [f"{filled[j]}/{comp[j]}" for j in range(1, width)]
    return _Layout(keys, columns, factors, 1e-6, None, names, lines[3:], 4, True)


def _format7_block(p: Path, label: str, qty, comp, j0: int, j1: int):
    cols, fac = {}, {}
    for sig, (_, q7, comps, _kind) in _SIGNALS.items():
        comps = _FORMAT7_COMPONENTS.get(sig, comps)
        found = [
            next((j for j in range(j0, j1) if qty[j] == q7 and comp[j] == c), -1) for c in comps
        ]
        if all(j == -1 for j in found):
            continue
        if -1 in found:
            raise InputError(f"{p}:{label}/{q7}/{comps[found.index(-1)]}", "missing column")
        cols[sig], fac[sig] = found, 1.0
    return cols, fac


def _layout(p: Path, notes: list[str]) -> _Layout:
    lines = read_text(p, "an APDM CSV export").split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    if lines and lines[0].startswith("Format="):
        return _format7_layout(p, lines, notes)
    if lines and lines[0].startswith("Test Name"):
        return _test_name_layout(p, lines)
    raise InputError(p, "not an APDM CSV export (first line is neither 'Test Name:' nor 'Format=')")


def apdm_sensor_keys(path: str | Path) -> list[SensorKey]:
    """The sensors of an APDM CSV export (label and, for Format=7, ID), in file order."""
    return _layout(Path(path), []).keys


def apdm_series(
    p: Path, label: str, time_s: np.ndarray, signals: dict[str, np.ndarray], notes: list[str]
) -> ImuSeries:
    """The one :class:`~analysis.core.sensors.imu.ImuSeries` of an APDM CSV sensor (section 3.3):
    ``signals`` ``acc``/``gyro``/``mag`` (N, 3) in SI units and ``quat`` (N, 4) scalar first,
    sensor -> Earth (normalised), any of them absent."""
    q = signals.get("quat")
    if q is not None:
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        q = np.where(norm > 0.5, q / np.where(norm > 0, norm, 1.0), np.nan)
    gyro = signals.get("gyro")
    if gyro is None and q is not None:
        read_note(notes, f"{p}:{label}", "no gyroscope: angular velocity from the orientation")
        gyro = gyro_from_orientation(time_s, q)
    return ImuSeries(time_s, q, gyro, signals.get("acc"), signals.get("mag"))


def _time(p: Path, lay: _Layout, values: np.ndarray) -> tuple[np.ndarray, float]:
    """Sample times (s) and rate: increasing Time (one-line error otherwise); the rate from
    the ``Sample Rate`` line, else from the median Time step."""
    t = values[:, 0] * lay.time_factor
    if np.isnan(t).any():
        raise InputError(f"{p}:Time", f"empty at data line {int(np.argmax(np.isnan(t))) + 1}")
    if t.size > 1 and (np.diff(t) <= 0).any():
        i = int(np.argmax(np.diff(t) <= 0))
        raise InputError(f"{p}:Time", f"does not increase at data line {i + 2}")
    if lay.epoch_time:
        t = (values[:, 0] - values[0, 0]) * lay.time_factor
    rate = lay.header_rate_hz
    if rate is None:
        rate = 1.0 / float(np.median(np.diff(t))) if t.size > 1 else float("nan")
    return t, rate


def read_apdm_csv(
    path: str | Path, names: Sequence[str] | None = None, *, notes: list[str] | None = None
) -> dict[str, ApdmSensor]:
    """The sensors of an APDM Motion Studio CSV export (module docstring), keyed by the
    names asked for (a label, a Format=7 sensor ID or a unique case-insensitive label,
    :func:`analysis.io._common.resolve_sensor`), or by every sensor's label. One-line
    InputError naming the file or ``file:column`` for a missing column of a signal, an
    unknown unit, a value that is not a number, a Time that does not increase, or an
    unknown name (listing the sensors)."""
    p = Path(path)
    notes = [] if notes is None else notes
    lay = _layout(p, notes)
    chosen = [k.name for k in lay.keys] if names is None else list(dict.fromkeys(names))
    idx = {n: resolve_sensor(p, lay.keys, n) for n in chosen}
    if not lay.body:
        raise InputError(p, "no data lines after the header")
    values = parse_numeric_rows(p, lay.body, ",", lay.names, lay.first_line)
    time_s, rate = _time(p, lay, values)
    out = {}
    for name, i in idx.items():
        key = lay.keys[i]
        label = key.label
        sig = {s: values[:, c] * lay.factors[label][s] for s, c in lay.columns[label].items()}
        out[name] = ApdmSensor(
            apdm_series(p, label, time_s, sig, notes), key.sensor_id, label, rate
        )
    return out
