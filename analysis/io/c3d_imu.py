"""IMU channels in a C3D file's analog section (section 3.3, "IMU"): Delsys Trigno, Noraxon
and other wireless IMUs recorded through Vicon Nexus with the markers, hardware-synchronised.

The file is read by :func:`analysis.io.c3d.read_c3d` (ezc3d, with its checks and reading
notes). An analog channel is an IMU channel when its label is (case-insensitive)::

    <sensor><sep><quantity><sep><axis>[<sep><n>][ (<unit>)]

with ``<sep>`` one or more of space ``. _ : - / |``; ``<quantity>`` ``ACC``, ``ACCEL``,
``ACCELERATION``, ``ACCELEROMETER``, ``ACCEL SENSOR``, ``GYRO``, ``GYR``, ``GYROSCOPE``,
``ANGULAR VELOCITY``, ``MAG``, ``MAGNETOMETER``, ``MAGNETIC FIELD``; ``<axis>`` ``X``, ``Y``
or ``Z``, or ``Pitch``, ``Roll``, ``Yaw``, read as X, Y, Z in that order (Delsys Trigno IM
sensors through Vicon Nexus: ``DelsysTrignoBase 1: Sensor 9IM ACC Pitch``; Delsys does not
say which axis each word is, so the reader checks from the signals that the frame so read is
right-handed, :mod:`analysis.core.sensors.handedness`, reverses its Z axis when the signals show a
mirror, and says which in a reading note); an optional
channel number after the axis (``R_Thigh: ACC.X 1``) and unit in
parentheses. An ``IM`` word before the quantity (Delsys Trigno IM sensors: ``L_VL IM ACC
X``, or ``Sensor 9IM ACC Pitch`` straight after the sensor's number) is not part of the sensor
name. The sensor is named by ``<sensor>`` with separators
trimmed (``R_Thigh``, ``Sensor 1``, ``RT Thigh``), or by ``<n>`` when the label starts with
the quantity (``ACC X 3`` -> ``3``), else ``imu``. Examples: ``R_Thigh ACC X``,
``R_Thigh_GYRO_Y``, ``R_Thigh: ACC.X 1``, ``Sensor 3 IM GYRO Z``, ``RT Thigh Accel Sensor X
(mG)``, ``LShank Gyroscope Z``. The rule covers the label forms reported for Delsys exports
(sensor name, colon, ``ACC.X``-style channels) and Noraxon-style ``Accel``/``Gyroscope``
words; no public C3D with IMU channels was at hand to check it on (the tests write such
files). Other layouts (e.g. labels without the sensor's name) are read with a column map
(:mod:`analysis.io.imu_table`, ``columns=``).

Units from ``ANALOG:UNITS`` (else the label's parentheses): acceleration ``g``, ``mg``,
``m/s^2``; angular velocity ``deg/s``, ``rad/s``; magnetic field ``uT``, ``mT``, ``G``...
(:data:`analysis.io._common.IMU_UNITS`). A channel in volts (no physical unit: an
uncalibrated sensor output) or without a unit is a one-line error naming it.

Time: the analog samples on the C3D clock, ``time_s = k / ANALOG:RATE``, so t = 0 s at the
first frame as :func:`analysis.io.c3d.read_c3d` counts the markers: the IMU samples are
synchronised with the markers of the same file. There is no onboard orientation
(``quat_wxyz`` None): the method takes it from the raw signals (``vqf-offline`` or
``vqf6d-heading``). Vicon resamples each sensor onto the analog clock; the series keeps the
analog rate.

Reference reader: ezc3d 1.7.2 (the analog values and ``ANALOG:UNITS``; docs/imu-formats.md).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.core.sensors.handedness import MIRROR, check_handedness
from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.io._common import MarkerData, SensorKey, imu_unit_factor, resolve_sensor
from analysis.io.c3d import read_c3d

__all__ = ["C3dImuSensor", "c3d_imu_channels", "c3d_imu_series", "read_c3d_imu"]

_SEP = r"[\s._:/|\-]"
_QTY = (
    r"(?P<qty>acc(?:el(?:eration|erometer)?)?(?:[\s_]*sensor)?|gyro(?:scope)?|gyr"
    r"|angular[\s_]*velocity|mag(?:netometer|netic[\s_]*field)?)"
)
_AXIS = r"(?P<axis>[xyz]|pitch|roll|yaw)"
_LABEL = re.compile(
    rf"^(?P<name>(?:.*{_SEP})?){_QTY}{_SEP}*{_AXIS}"
    rf"(?:{_SEP}*(?P<num>\d+))?(?:\s*\((?P<unit>[^)]*)\))?\s*$",
    flags=re.IGNORECASE,
)
#: Delsys Trigno IM sensors name their axes Pitch, Roll, Yaw (``IM ACC Pitch``): read as X, Y,
#: Z in the order Delsys lists them (module docstring)
_PRY = {"pitch": 0, "roll": 1, "yaw": 2}
_KIND = {"acc": "acc", "gyr": "gyro", "ang": "gyro", "mag": "mag"}


@dataclass(frozen=True)
class C3dImuSensor:
    """One IMU of a C3D file: its series, name (the label prefix), analog rate and the
    channels read (``{"acc": [x, y, z labels], ...}``)."""

    series: ImuSeries
    name: str
    rate_hz: float
    channels: dict[str, list[str]]


def _parse(label: str) -> tuple[str, str, int, str] | None:
    """(sensor name, signal ``acc``/``gyro``/``mag``, axis 0-2, unit in the label) or None."""
    m = _LABEL.match(label)
    if m is None:
        return None
    name = re.sub(rf"{_SEP}+$", "", m["name"])
    name = re.sub(rf"(?:^|{_SEP}+|(?<=\d))IM$", "", name, flags=re.IGNORECASE)
    name = re.sub(rf"{_SEP}+$", "", name)
    if not name:
        name = m["num"] or "imu"
    ax = m["axis"].lower()
    axis = _PRY[ax] if ax in _PRY else "xyz".index(ax)
    return name, _KIND[m["qty"][:3].lower()], axis, m["unit"] or ""


def c3d_imu_channels(md: MarkerData) -> dict[str, dict[str, list[str]]]:
    """The IMU channels of a C3D file's analog section by the label rule of the module
    docstring: ``{sensor: {signal: [X, Y, Z channel labels]}}`` in file order. One-line
    InputError naming the file and channel for an axis given twice or missing."""
    found: dict[str, dict[str, list[str | None]]] = {}
    for label in md.analog:
        parsed = _parse(label)
        if parsed is None:
            continue
        name, sig, axis, _unit = parsed
        axes = found.setdefault(name, {}).setdefault(sig, [None, None, None])
        if axes[axis] is not None:
            raise InputError(
                f"{md.source}:{label}", f"same sensor, signal and axis as {axes[axis]!r}"
            )
        axes[axis] = label
    for name, sigs in found.items():
        for sig, axes in sigs.items():
            if None in axes:
                have = ", ".join(a for a in axes if a)
                raise InputError(
                    f"{md.source}:{have}",
                    f"{sig} channel for axis {'XYZ'[axes.index(None)]} of sensor {name!r} not found",
                )
    return found  # type: ignore[return-value]


def _signal(md: MarkerData, sig: str, labels: list[str]) -> np.ndarray:
    """(Na, 3) values of three channels in the compendium's units (ANALOG:UNITS, else the
    label's unit in parentheses)."""
    cols = []
    for lab in labels:
        unit = md.analog_units.get(lab, "") or (_parse(lab) or ("", "", 0, ""))[3]
        if not unit.strip():
            raise InputError(f"{md.source}:{lab}", "no unit (ANALOG:UNITS is empty for it)")
        factor = imu_unit_factor(sig, unit, f"{md.source}:{lab}")
        cols.append(np.asarray(md.analog[lab], dtype=float) * factor)
    return np.stack(cols, axis=1)


def c3d_imu_series(time_s: np.ndarray, signals: dict[str, np.ndarray]) -> ImuSeries:
    """The one :class:`~analysis.core.sensors.imu.ImuSeries` of C3D analog IMU channels (section
    3.3): no onboard orientation; ``signals`` ``acc`` (m/s^2), ``gyro`` (rad/s), ``mag``
    (µT), (Na, 3) each, any of them absent."""
    return ImuSeries(time_s, None, signals.get("gyro"), signals.get("acc"), signals.get("mag"))


def read_c3d_imu(
    path: str | Path,
    names: Sequence[str] | None = None,
    *,
    notes: list[str] | None = None,
    marker_data: MarkerData | None = None,
) -> dict[str, C3dImuSensor]:
    """The IMUs of a C3D file's analog section (module docstring), keyed by the names asked
    for (a sensor name, or a unique case-insensitive one) or by every sensor's name.
    ``marker_data`` is the file's :func:`~analysis.io.c3d.read_c3d` reading when the caller
    has it. One-line InputError naming the file or ``file:channel`` for a file without IMU
    channels (listing its analog channels), an axis missing or given twice, a channel in volts
    or without a unit, or an unknown name."""
    p = Path(path)
    md = read_c3d(p) if marker_data is None else marker_data
    if notes is not None and marker_data is None:  # a caller with the reading has its notes
        notes.extend(md.notes)
    chans = c3d_imu_channels(md)
    if not chans:
        listed = ", ".join(list(md.analog)[:40]) or "(none)"
        raise InputError(
            p, f"no IMU channels (e.g. 'R_Thigh ACC X') among the analog channels: {listed}"
        )
    keys = [SensorKey(name, name, _aliases(name)) for name in chans]
    chosen = list(chans) if names is None else list(dict.fromkeys(names))
    t = md.analog_time_s
    out = {}
    for want in chosen:
        name = keys[resolve_sensor(p, keys, want)].name
        sigs = {sig: _signal(md, sig, labels) for sig, labels in chans[name].items()}
        pry = [lab for labs in chans[name].values() for lab in labs if _pry_label(lab)]
        if pry:
            sigs = _unnamed_axes(f"{p}:{name}", pry[0], sigs, float(md.analog_rate_hz), notes)
        out[want] = C3dImuSensor(
            c3d_imu_series(t, sigs), name, float(md.analog_rate_hz), chans[name]
        )
    return out


def _aliases(name: str) -> tuple[str, ...]:
    """A device-prefixed sensor name also answers to its last part
    (``DelsysTrignoBase 1: Sensor 9`` -> ``Sensor 9``; unique or an error, as every alias)."""
    short = name.rsplit(":", 1)[-1].strip()
    return (short,) if short and short != name else ()


def _pry_label(label: str) -> bool:
    """Whether a channel label names its axis Pitch, Roll or Yaw."""
    m = _LABEL.match(label)
    return m is not None and m["axis"].lower() in _PRY


def _unnamed_axes(where: str, label: str, sigs: dict, rate_hz: float, notes) -> dict:
    """Pitch / Roll / Yaw channels read as X, Y, Z say nothing of the frame's handedness: the
    signals choose between that reading and its mirror (:mod:`analysis.core.sensors.handedness`;
    the mirror's Z components reversed), and a note says which and how sure."""
    head = f"{where}: axes named Pitch, Roll, Yaw ({label}, ...) read as X, Y, Z in that order"
    if "acc" not in sigs or "gyro" not in sigs:
        chk, said = None, "no accelerometer and gyroscope to check that frame's handedness"
    else:
        chk = check_handedness(sigs["acc"], sigs["gyro"], rate_hz)
        said = {
            "right-handed": "a right-handed frame, as the signals show",
            "mirrored": "then mirrored (Z reversed): the signals show that reading is a mirror",
            "undecided": "the signals do not show whether that frame is right-handed: kept, "
            "unchecked",
            "not checked": "too little rotation to check that frame's handedness: kept, unchecked",
        }[chk.verdict]
    if chk is not None and np.isfinite(chk.ratio):
        said += (
            f" (gravity prediction error {chk.error_deg:.1f} vs {chk.mirrored_error_deg:.1f} deg)"
        )
    if notes is not None:
        notes.append(f"{head}, {said}")
    if chk is not None and chk.verdict == "mirrored":
        return {k: v * MIRROR for k, v in sigs.items()}
    return sigs
