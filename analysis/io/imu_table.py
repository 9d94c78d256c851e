"""Any other IMU recording: a plain CSV/TSV table, or a C3D file's analog channels, read
through a small column map in YAML (section 3.3, "IMU").

The map (validated against ``analysis/io/imu_columns.schema.json`` by
:func:`analysis.params.check`; every key in docs/parameters.md) names, per sensor, the
columns of its accelerometer, gyroscope, magnetometer (three each, x y z, with their unit)
and orientation quaternion (four, scalar first or last, sensor -> Earth or the inverse), and
the table's time column (with its unit) or sample rate::

    time: {column: t, unit: ms}
    sensors:
      thigh:
        acc: {columns: [ax1, ay1, az1], unit: g}
        gyro: {columns: [gx1, gy1, gz1], unit: deg/s}
        quat: {columns: [qw1, qx1, qy1, qz1]}
      shank:
        gyro: {columns: [gx2, gy2, gz2], unit: rad/s}

Text table: ``skip_lines`` preamble lines, then one line of column names (surrounding quotes
and spaces are removed), then the rows; the delimiter is the map's or, by default, found
from the column line (tab, semicolon, comma, else whitespace); empty fields and ``NaN`` are
missing values. Units are converted to m/s^2, rad/s, µT and s
(:data:`analysis.io._common.IMU_UNITS`); a unit the map omits is an error for a text table.

C3D file: the map's columns are analog channel labels, the time is the C3D analog clock (t =
0 s at the first frame, :mod:`analysis.io.c3d_imu`) and a unit the map omits is the channel's
``ANALOG:UNITS``; ``time``, ``rate_hz``, ``delimiter`` and ``skip_lines`` do not apply.

A sensor with an orientation but no gyroscope gets the orientation's derivative
(:func:`analysis.core.sensors.imu.gyro_from_orientation`), with a note.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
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

__all__ = [
    "TableSensor",
    "column_map_series",
    "column_map_sensor_keys",
    "load_column_map",
    "read_imu_table",
]

_DELIMITERS = {"tab": "\t", "comma": ",", "semicolon": ";", "space": " ", "whitespace": None}


@dataclass(frozen=True)
class TableSensor:
    """One sensor read through a column map: its series, its name in the map, its ID (the
    map's ``id``, else the name) and sample rate."""

    series: ImuSeries
    name: str
    sensor_id: str
    rate_hz: float


def load_column_map(columns: str | Path | Mapping, where: str | None = None) -> dict:
    """The column map: a YAML file (path) or an already-parsed mapping, validated against
    its schema (one-line InputError naming ``map:key``, :func:`analysis.params.check`)."""
    from analysis.params import check, read_yaml

    if isinstance(columns, Mapping):
        raw, where = dict(columns), where or "columns"
    else:
        raw, where = read_yaml(columns), where or str(columns)
    check(raw, "imu_columns", where)
    return raw


def column_map_sensor_keys(cmap: Mapping) -> list[SensorKey]:
    """The sensors a column map names (its key, and its ``id`` when given)."""
    return [SensorKey(name, str(s.get("id", name))) for name, s in cmap["sensors"].items()]


def _column(where: str, source: Mapping[str, np.ndarray], col: str, key: str, what: str):
    if col not in source:
        listed = ", ".join(list(source)[:40])
        raise InputError(f"{where}:{key}", f"column {col!r} is not in {what}; it has: {listed}")
    return np.asarray(source[col], dtype=float)


def _vector(where, source, spec, key, kind, units, what) -> np.ndarray:
    """(N, 3) values of a 3-column signal in the compendium's unit."""
    cols = [_column(where, source, c, f"{key}.columns", what) for c in spec["columns"]]
    unit = spec.get("unit") or (units or {}).get(spec["columns"][0], "")
    if not str(unit).strip():
        raise InputError(f"{where}:{key}.unit", f"missing key: the unit of {what}'s columns")
    return np.stack(cols, axis=1) * imu_unit_factor(kind, unit, f"{where}:{key}.unit")


def _quaternion(where, source, spec, key, what) -> np.ndarray:
    """(N, 4) scalar-first, sensor -> Earth, normalised (NaN where the norm is below 0.5)."""
    q = np.stack([_column(where, source, c, f"{key}.columns", what) for c in spec["columns"]], 1)
    if spec.get("order", "wxyz") == "xyzw":
        q = q[:, [3, 0, 1, 2]]
    if spec.get("frame", "sensor_to_earth") == "earth_to_sensor":
        q = q * np.array([1.0, -1.0, -1.0, -1.0])
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(norm > 0.5, q / np.where(norm > 0, norm, 1.0), np.nan)


def column_map_series(
    where: str,
    name: str,
    spec: Mapping,
    source: Mapping[str, np.ndarray],
    time_s: np.ndarray,
    *,
    units: Mapping[str, str] | None = None,
    what: str = "the file",
    notes: list[str],
) -> ImuSeries:
    """The one :class:`~analysis.core.sensors.imu.ImuSeries` of a sensor read through a column map
    (section 3.3): ``spec`` is the map's entry ``sensors.<name>``, ``source`` the columns by
    name (a table's, or a C3D file's analog channels with their ``units``), on ``time_s``.
    ``where`` names the map in errors."""
    key = f"sensors.{name}"
    sig = {
        kind: _vector(where, source, spec[kind], f"{key}.{kind}", kind, units, what)
        for kind in ("acc", "gyro", "mag")
        if kind in spec
    }
    q = _quaternion(where, source, spec["quat"], f"{key}.quat", what) if "quat" in spec else None
    gyro = sig.get("gyro")
    if gyro is None and q is not None:
        read_note(notes, f"{where}:{key}", "no gyroscope: angular velocity from the orientation")
        gyro = gyro_from_orientation(time_s, q)
    return ImuSeries(time_s, q, gyro, sig.get("acc"), sig.get("mag"))


def _delimiter(line: str, choice: str) -> str | None:
    if choice != "auto":
        return _DELIMITERS[choice]
    for sep in ("\t", ";", ","):
        if sep in line:
            return sep
    return None


def _table(p: Path, cmap: Mapping) -> dict[str, np.ndarray]:
    """The text table's columns by name (module docstring)."""
    lines = read_text(p, "a text table").split("\n")
    skip = int(cmap.get("skip_lines", 0))
    while len(lines) > skip and not lines[-1].strip():
        lines.pop()
    if len(lines) <= skip:
        raise InputError(p, f"no column-name line after {skip} skipped lines")
    sep = _delimiter(lines[skip], cmap.get("delimiter", "auto"))
    body = lines[skip + 1 :]
    if sep is None:  # any run of whitespace: one space between fields
        lines[skip] = " ".join(lines[skip].split())
        body = [" ".join(ln.split()) for ln in body]
        sep = " "
    names = [c.strip().strip('"').strip("'").strip() for c in lines[skip].split(sep)]
    while names and not names[-1]:
        names.pop()
    dup = sorted({c for c in names if names.count(c) > 1})
    if dup:
        raise InputError(f"{p}:{dup[0]}", "column name appears twice")
    if not body:
        raise InputError(p, "no data lines after the column-name line")
    values = parse_numeric_rows(p, body, sep, names, first_line=skip + 2)
    return {c: values[:, j] for j, c in enumerate(names)}


def _table_time(p: Path, where: str, cmap: Mapping, source) -> tuple[np.ndarray, float]:
    """Sample times (s) and rate of a text table: its time column, or ``rate_hz``."""
    if ("time" in cmap) == ("rate_hz" in cmap):
        raise InputError(
            f"{where}:time", "give the time column (time) or the rate (rate_hz), one of them"
        )
    n = len(next(iter(source.values())))
    if "rate_hz" in cmap:
        return np.arange(n) / float(cmap["rate_hz"]), float(cmap["rate_hz"])
    spec = cmap["time"]
    t = _column(where, source, spec["column"], "time.column", str(p))
    t = t * imu_unit_factor("time", spec.get("unit", "s"), f"{where}:time.unit")
    bad = np.isnan(t) | np.concatenate([[False], ~(np.diff(t) > 0)])
    if bad.any():
        raise InputError(
            f"{p}:{spec['column']}", f"not increasing at data line {int(np.argmax(bad)) + 1}"
        )
    return t, (1.0 / float(np.median(np.diff(t))) if t.size > 1 else float("nan"))


def read_imu_table(
    path: str | Path,
    columns: str | Path | Mapping,
    names: Sequence[str] | None = None,
    *,
    notes: list[str] | None = None,
) -> dict[str, TableSensor]:
    """The sensors of a plain text table through a column map (module docstring), keyed by
    the names asked for (a sensor's key in the map, its ``id``, or a unique case-insensitive
    key) or by every sensor of the map. One-line InputError naming the map's key or the
    table's column for a column the table lacks, a missing unit, a value that is not a
    number, or a time that does not increase."""
    p = Path(path)
    notes = [] if notes is None else notes
    where = "columns" if isinstance(columns, Mapping) else str(columns)
    cmap = load_column_map(columns, where)
    keys = column_map_sensor_keys(cmap)
    chosen = [k.name for k in keys] if names is None else list(dict.fromkeys(names))
    idx = {n: resolve_sensor(p, keys, n) for n in chosen}
    source = _table(p, cmap)
    time_s, rate = _table_time(p, where, cmap, source)
    out = {}
    for want, i in idx.items():
        name = keys[i].name
        spec = cmap["sensors"][name]
        s = column_map_series(where, name, spec, source, time_s, what=str(p), notes=notes)
        out[want] = TableSensor(s, name, keys[i].sensor_id, rate)
    return out
