"""IMU recordings of any common format: the one way in (section 3.3, "IMU"; docs/imu-formats.md).

As :mod:`analysis.io.markers` is for C3D/TRC, this module reads an IMU recording whatever
its format and returns an :class:`ImuRecording`: one :class:`~analysis.core.sensors.imu.ImuSeries`
per sensor (body-frame signals in SI units, quaternions scalar first sensor -> Earth, all
sensors of the recording on one clock), per-sensor information and the reading notes.

* :func:`read_imu` - one file holding several sensors, or one Xsens export; the format is
  found from the content (:func:`detect_imu_format`), not only the extension:

  ===============  ============================================  ===========================
  format           file                                          reader
  ===============  ============================================  ===========================
  ``apdm-h5``      APDM Opal v5 HDF5 (``.h5``)                   :mod:`analysis.io.opal`
  ``xsens-txt``    Xsens MT Manager text export, one sensor      :mod:`analysis.io.xsens`
  ``apdm-csv``     APDM Motion Studio CSV (both layouts)         :mod:`analysis.io.apdm_csv`
  ``opensim-sto``  OpenSim / OpenSense ``.sto`` IMU tables        :mod:`analysis.io.sto_imu`
  ``c3d``          IMU channels in a C3D file's analog section   :mod:`analysis.io.c3d_imu`
  ``table``        any CSV/TSV (or C3D) with a column map        :mod:`analysis.io.imu_table`
  ``bids-motion``  a BIDS-Motion ``*_motion.tsv`` (+ siblings)   :mod:`analysis.io.bids`
  ===============  ============================================  ===========================

* :func:`read_imu_files` - one Xsens file per sensor, ``{"thigh": f1, "shank": f2}``, their
  clocks paired by PacketCounter (16-bit wrap unwrapped), else SampleTimeFine, else the UTC
  columns, else by row (:func:`analysis.io.xsens.xsens_clocks`).
* :func:`read_imu_folder` - an OpenSense folder: Xsens files ``<trial_prefix><sensor>.txt``
  named by an ``XsensDataReaderSettings`` file (``myIMUMappings.xml``) or a dict.

Names. ``names`` are the sensors asked for; only those are read and checked, so that a
recording's other sensors (unlabelled, damaged) cannot refuse it. A name is a sensor's label,
else its ID, else a unique case-insensitive label (the rule of
:func:`analysis.io.opal.read_opal`), else a unique alias (an OpenSense body name without its
``_imu`` suffix, or an Xsens file's stem); an unknown name is one line naming the file and
what it offers (:func:`imu_sensor_names`). The recording is keyed by the names asked for, or
by every sensor's name.

Time. ``time_s`` is on one clock for the sensors of a recording, with t = 0 s at its first
sample, except where the file's own time column says otherwise (APDM CSV ``Time`` in s,
OpenSim tables' ``time``, a plain table's time column: kept as given) and for C3D analog
channels (t = 0 s at the first frame, the markers' clock). :attr:`ImuRecording.clock` says
which clock it is.

Missing signals are not the reader's business: a file without a gyroscope but with an
orientation gets the orientation's derivative (a note); a file with neither is read with
``gyro_rad_s`` None, and :func:`require_signals`, called where a method option needs a
signal, says in one line which one the file lacks.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.files import check_input_file
from analysis.io._common import (
    ImuRecording,
    ImuSensorInfo,
    ReadWarning,
    SensorKey,
    read_text,
    resolve_sensor,
)
from analysis.io.apdm_csv import apdm_sensor_keys, is_apdm_csv, read_apdm_csv
from analysis.io.imu_table import (
    column_map_sensor_keys,
    column_map_series,
    load_column_map,
    read_imu_table,
)
from analysis.io.opal import read_opal, sensor_names
from analysis.io.xsens import is_xsens_text, read_xsens, read_xsens_files

# The BIDS, C3D and OpenSim .sto readers (and pandas and ezc3d behind them) are
# imported by the function that reads that format, so that reading an Opal or Xsens file, the
# day-long command's case, does not pay for them at start-up (README Speed)

__all__ = [
    "IMU_FORMATS",
    "ImuRecording",
    "ImuSensorInfo",
    "ReadWarning",
    "detect_imu_format",
    "imu_sensor_names",
    "read_imu",
    "read_imu_files",
    "read_imu_folder",
    "read_imu_mappings",
    "require_signals",
]

#: format names of :func:`read_imu` (module docstring)
IMU_FORMATS = ("apdm-h5", "xsens-txt", "apdm-csv", "opensim-sto", "c3d", "table", "bids-motion")
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


# ----------------------------------------------------------------------------- detection
def detect_imu_format(path: str | Path, *, columns=None) -> str:
    """The format of an IMU file, from its content (:data:`IMU_FORMATS`): the HDF5 signature
    (``apdm-h5``), a C3D header (``c3d``, also with a column map), then for a text file
    ``table`` whenever a column map is given (the map says how to read it), else an APDM
    ``Test Name:`` or ``Format=`` first line (``apdm-csv``), an ``endheader`` line
    (``opensim-sto``), an Xsens ``//`` header or Xsens column names (``xsens-txt``); a file
    named ``*_motion.tsv`` is BIDS-Motion (``bids-motion``: its ``_channels.tsv`` says what
    the columns are). A one-line InputError naming the file otherwise (also for a column map
    given with an HDF5 or BIDS-Motion file)."""
    p = check_input_file(path)
    fmt = _format_without_text(p, columns)
    if fmt is not None:
        return fmt
    text = read_text(p, "an IMU text file")[:65536]
    if is_apdm_csv(text):
        return "apdm-csv"
    if any(ln.strip().lower() == "endheader" for ln in text.split("\n")[:200]):
        return "opensim-sto"
    if is_xsens_text(text):
        return "xsens-txt"
    raise InputError(
        p, "not a recognised IMU file (APDM .h5 or CSV, Xsens .txt, OpenSim .sto, C3D); for "
        "another table give a column map (columns=, --columns map.yaml)",
    )  # fmt: skip


def _format_without_text(p: Path, columns) -> str | None:
    """The format found from the name or the first bytes (:func:`detect_imu_format`): BIDS-Motion,
    HDF5, C3D, or ``table`` for any other text file with a column map; None when the text
    decides."""
    if p.name.endswith("_motion.tsv"):
        if columns is not None:
            raise InputError(
                p, "a BIDS-Motion file: its _channels.tsv names the columns, not a map"
            )
        return "bids-motion"
    with open(p, "rb") as fh:
        head = fh.read(65536)
    if head.startswith(_HDF5_SIGNATURE):
        if columns is not None:
            raise InputError(p, "an HDF5 file: a column map applies to text tables and C3D files")
        return "apdm-h5"
    if _looks_c3d(p, head):
        return "c3d"
    if b"\x00" in head[:4096]:
        raise InputError(
            p, "not an IMU file this compendium reads (a binary file, not HDF5 or C3D)"
        )
    return "table" if columns is not None else None


def _looks_c3d(p: Path, head: bytes) -> bool:
    """A C3D header: parameter-block pointer >= 2 and the 0x50 key byte; or a .c3d name."""
    if p.suffix.lower() == ".c3d":
        return True
    return len(head) >= 512 and head[1] == 0x50 and head[0] >= 2 and b"\x00" in head[:512]


# ----------------------------------------------------------------------------- per format
def _opal(p: Path, names, notes, magnetometer: bool) -> tuple[dict, dict, str]:
    if names is None:
        sensors = read_opal(p)
    else:
        sensors = read_opal(p, labels=names, notes=notes, magnetometer=magnetometer)
    for n in names or ():
        if n not in sensors:
            raise InputError(
                f"{p}:{n}", f"sensor not found; available: {', '.join(sensor_names(p))}"
            )
    t0 = min(int(s.time_us[0]) for s in sensors.values() if s.n_samples) if sensors else 0
    series = {n: s.series(t0_us=t0) for n, s in sensors.items()}
    info = {
        n: ImuSensorInfo(s.sensor_id, s.label, s.rate_hz, "apdm-h5", str(p))
        for n, s in sensors.items()
    }
    return series, info, f"Opal Time, s since {t0} us after the Unix epoch"


def _xsens_one(p: Path, names, notes, rate_hz) -> tuple[dict, dict, str]:
    s = read_xsens(p, rate_hz=rate_hz, notes=notes)
    keys = [SensorKey("", s.device_id, aliases=(p.stem,))]
    chosen = [s.device_id] if names is None else list(dict.fromkeys(names))
    for n in chosen:
        resolve_sensor(p, keys, n)
    info = ImuSensorInfo(s.device_id, s.device_id, s.rate_hz, "xsens-txt", str(p))
    return {n: s.series for n in chosen}, {n: info for n in chosen}, f"Xsens {s.clock}"


def _apdm_csv(p: Path, names, notes) -> tuple[dict, dict, str]:
    got = read_apdm_csv(p, names, notes=notes)
    info = {
        n: ImuSensorInfo(s.sensor_id or s.label, s.label, s.rate_hz, "apdm-csv", str(p))
        for n, s in got.items()
    }
    return {n: s.series for n, s in got.items()}, info, "APDM CSV Time"


def _sto(p: Path, names, notes) -> tuple[dict, dict, str]:
    from analysis.io.sto_imu import read_sto_imu  # imported on use (above)

    got = read_sto_imu(p, names, notes=notes)
    info = {
        n: ImuSensorInfo(s.name, s.name, s.rate_hz, "opensim-sto", str(p)) for n, s in got.items()
    }
    return {n: s.series for n, s in got.items()}, info, "OpenSim table time"


def _c3d(p: Path, names, notes, columns) -> tuple[dict, dict, str]:
    from analysis.io.c3d import read_c3d  # imported on use (above)
    from analysis.io.c3d_imu import read_c3d_imu

    md = read_c3d(p)
    notes.extend(md.notes)
    clock = "C3D analog clock (t = 0 s at the first frame)"
    if columns is None:
        got = read_c3d_imu(p, names, notes=notes, marker_data=md)
        info = {n: ImuSensorInfo(s.name, s.name, s.rate_hz, "c3d", str(p)) for n, s in got.items()}
        return {n: s.series for n, s in got.items()}, info, clock
    return _c3d_with_map(p, md, names, notes, columns) + (clock,)


def _c3d_with_map(p: Path, md, names, notes, columns) -> tuple[dict, dict]:
    where = "columns" if isinstance(columns, Mapping) else str(columns)
    cmap = load_column_map(columns, where)
    for key in ("time", "rate_hz"):
        if key in cmap:
            raise InputError(
                f"{where}:{key}", "does not apply to a C3D file (its analog clock is used)"
            )
    keys = column_map_sensor_keys(cmap)
    chosen = [k.name for k in keys] if names is None else list(dict.fromkeys(names))
    series, info = {}, {}
    for want in chosen:
        k = keys[resolve_sensor(p, keys, want)]
        spec = cmap["sensors"][k.name]
        series[want] = column_map_series(
            where,
            k.name,
            spec,
            md.analog,
            md.analog_time_s,
            units=md.analog_units,
            what=f"{p} (analog channels)",
            notes=notes,
        )
        info[want] = ImuSensorInfo(k.sensor_id, k.name, float(md.analog_rate_hz), "c3d", str(p))
    return series, info


def _table(p: Path, names, notes, columns) -> tuple[dict, dict, str]:
    got = read_imu_table(p, columns, names, notes=notes)
    info = {
        n: ImuSensorInfo(s.sensor_id, s.name, s.rate_hz, "table", str(p)) for n, s in got.items()
    }
    return {n: s.series for n, s in got.items()}, info, "the table's time column (or row / rate_hz)"


def _bids(p: Path, names, notes) -> tuple[dict, dict, str]:
    from analysis.io.bids import motion_imu, read_motion  # imported on use (above)

    rec = read_motion(p, notes)
    got = motion_imu(rec, names)
    notes.extend(got.notes[len(rec.notes) :])
    return dict(got.sensors), dict(got.info), got.clock


# ----------------------------------------------------------------------------- public
def read_imu(
    path: str | Path,
    names: Sequence[str] | None = None,
    *,
    columns: str | Path | Mapping | None = None,
    notes: list[str] | None = None,
    rate_hz: float | None = None,
    magnetometer: bool = True,
) -> ImuRecording:
    """Read an IMU recording (module docstring): a multi-sensor file (Opal ``.h5``, APDM
    CSV, OpenSim ``.sto`` tables, a C3D file's analog IMU channels, a BIDS-Motion
    ``_motion.tsv``, a plain table with a column map ``columns``) or one Xsens export. ``names``: the sensors asked for (None:
    every sensor). ``rate_hz`` overrides an Xsens file's sample rate (used there only).
    ``magnetometer=False``: an Opal file's magnetometers are not read (``mag_ut`` None; for a
    caller whose orientation option does not use them, as the onboard one; with ``names``
    only); the table formats keep theirs, read with the other columns.
    Notes are appended to ``notes`` and kept in :attr:`ImuRecording.notes`. Bad input is a
    one-line InputError naming the file or ``file:field``."""
    p = check_input_file(path)
    notes = [] if notes is None else notes
    start = len(notes)
    names = None if names is None else [str(n) for n in names]
    fmt = detect_imu_format(p, columns=columns)
    if rate_hz is not None and fmt != "xsens-txt":
        raise InputError(
            f"{p}:rate_hz", f"applies to Xsens exports only; a {fmt} file states its own times"
        )
    if fmt == "apdm-h5":
        series, info, clock = _opal(p, names, notes, magnetometer)
    elif fmt == "xsens-txt":
        series, info, clock = _xsens_one(p, names, notes, rate_hz)
    elif fmt == "apdm-csv":
        series, info, clock = _apdm_csv(p, names, notes)
    elif fmt == "opensim-sto":
        series, info, clock = _sto(p, names, notes)
    elif fmt == "c3d":
        series, info, clock = _c3d(p, names, notes, columns)
    elif fmt == "bids-motion":
        series, info, clock = _bids(p, names, notes)
    else:
        series, info, clock = _table(p, names, notes, columns)
    return ImuRecording(series, info, tuple(notes[start:]), fmt, clock)


def read_imu_files(
    paths: Mapping[str, str | Path],
    *,
    rate_hz: float | None = None,
    notes: list[str] | None = None,
) -> ImuRecording:
    """One Xsens export per sensor (``{"thigh": f1, "shank": f2}``), the files of one
    recording, on one clock: PacketCounter (16-bit wrap unwrapped), else SampleTimeFine,
    else the UTC columns, else the row (:func:`analysis.io.xsens.xsens_clocks`); t = 0 s at
    the recording's first sample. Keyed by the caller's names."""
    notes = [] if notes is None else notes
    start = len(notes)
    for name, f in paths.items():
        try:
            fmt = detect_imu_format(f)
        except InputError:
            fmt = "xsens-txt"  # not recognised: the Xsens reader says what is wrong with it
        if fmt != "xsens-txt":
            raise InputError(
                f, f"{name}: a {fmt} file; one file per sensor is read for Xsens exports only"
            )
    got = read_xsens_files(paths, rate_hz=rate_hz, notes=notes)
    info = {
        n: ImuSensorInfo(s.device_id, s.device_id, s.rate_hz, "xsens-txt", str(s.path))
        for n, s in got.items()
    }
    clock = f"Xsens {next(iter(got.values())).clock}" if got else ""
    return ImuRecording(
        {n: s.series for n, s in got.items()}, info, tuple(notes[start:]), "xsens-txt", clock
    )


def read_imu_mappings(path: str | Path) -> tuple[str, dict[str, str]]:
    """An OpenSense ``XsensDataReaderSettings`` file (``myIMUMappings.xml``): its
    ``trial_prefix`` and ``{sensor: name_in_model}`` (e.g. ``_00B4227C`` -> ``femur_r_imu``),
    in file order. One-line InputError naming the file for XML it cannot parse or a sensor
    without a name."""
    p = check_input_file(path)
    try:
        root = ET.fromstring(read_text(p, "an XML file"))
    except ET.ParseError as exc:
        raise InputError(p, f"not valid XML ({exc})") from None
    prefix = (root.findtext(".//trial_prefix") or "").strip()
    out: dict[str, str] = {}
    for el in root.iter("ExperimentalSensor"):
        sensor = (el.get("name") or "").strip()
        model = (el.findtext("name_in_model") or "").strip()
        if not sensor or not model:
            raise InputError(
                f"{p}:ExperimentalSensor", "needs a name attribute and a name_in_model"
            )
        out[sensor] = model
    if not out:
        raise InputError(p, "no ExperimentalSensor entries: not an OpenSense IMU mappings file")
    return prefix, out


def _mapping_keys(mapping: Mapping[str, str]) -> list[SensorKey]:
    """Names of an OpenSense folder's sensors: the body name (``femur_r_imu``), the sensor's
    ID with or without its leading ``_``, and the body name without ``_imu`` (``femur_r``)."""
    keys = []
    for sensor, model in mapping.items():
        aliases = tuple(a for a in (sensor.lstrip("_"), model.removesuffix("_imu")) if a)
        keys.append(SensorKey(model, sensor, aliases))
    return keys


def read_imu_folder(
    folder: str | Path,
    trial_prefix: str | None = None,
    mappings: str | Path | Mapping[str, str] | None = None,
    names: Sequence[str] | None = None,
    *,
    rate_hz: float | None = None,
    notes: list[str] | None = None,
) -> ImuRecording:
    """An OpenSense folder of Xsens exports: the file of sensor ``S`` is
    ``<folder>/<trial_prefix><S>.txt`` (OpenSim's ``XsensDataReader`` rule). ``mappings``
    is ``myIMUMappings.xml`` (whose ``trial_prefix`` is used when none is given) or a dict
    ``{sensor: name}``. The sensors are keyed by their mapped names (``femur_r_imu``) and can
    be asked for by those, by their IDs (``_00B4227C`` or ``00B4227C``) or by the name
    without ``_imu`` (``femur_r``); only the sensors asked for are read, on one clock
    (:func:`read_imu_files`)."""
    d = Path(folder)
    if not d.is_dir():
        raise InputError(d, "folder not found")
    if mappings is None:
        raise InputError(d, "an OpenSense folder needs its IMU mappings (myIMUMappings.xml)")
    if isinstance(mappings, Mapping):
        prefix, mapping = "", {str(k): str(v) for k, v in mappings.items()}
    else:
        prefix, mapping = read_imu_mappings(mappings)
    prefix = prefix if trial_prefix is None else trial_prefix
    keys = _mapping_keys(mapping)
    chosen = [k.name for k in keys] if names is None else list(dict.fromkeys(str(n) for n in names))
    files = {}
    for want in chosen:
        k = keys[resolve_sensor(d, keys, want)]
        f = d / f"{prefix}{k.sensor_id}.txt"
        if not f.is_file():
            raise InputError(f, f"file of sensor {k.sensor_id} ({k.label}) not found")
        files[want] = f
    rec = read_imu_files(files, rate_hz=rate_hz, notes=notes)
    by_file = {str(f): keys[resolve_sensor(d, keys, w)] for w, f in files.items()}
    info = {
        n: ImuSensorInfo(
            by_file[i.path].sensor_id, by_file[i.path].label, i.rate_hz, i.format, i.path
        )
        for n, i in rec.info.items()
    }
    return ImuRecording(rec.sensors, info, rec.notes, rec.format, rec.clock)


def imu_sensor_names(path: str | Path, *, columns=None) -> list[str]:
    """What a recording offers as sensor names, ``"label (ID)"`` or the one there is (for
    "not found" messages)."""
    p = check_input_file(path)
    fmt = detect_imu_format(p, columns=columns)
    if fmt == "apdm-h5":
        return sensor_names(p)
    if fmt == "apdm-csv":
        return [k.described() for k in apdm_sensor_keys(p)]
    if fmt in ("table",) or (fmt == "c3d" and columns is not None):
        return [k.described() for k in column_map_sensor_keys(load_column_map(columns))]
    return [
        f"{i.label} ({i.sensor_id})" if i.label != i.sensor_id else i.label
        for i in read_imu(p).info.values()
    ]


def require_signals(
    recording: ImuRecording,
    name: str,
    *,
    gyro: bool = False,
    orientation: bool = False,
    acc: bool = False,
    mag: bool = False,
    why: str = "the method",
) -> ImuSeries:
    """The series of sensor ``name``, after checking that it has the signals a method option
    needs (``why`` says which, e.g. ``"--orientation vqf-offline"``). One-line InputError
    ``file:name`` saying what is missing, e.g. an acceleration-only Xsens export: "no
    gyroscope and no orientation: the method needs one of them"."""
    s = recording.sensors[name]
    where = f"{recording.info[name].path}:{name}"
    if gyro and s.gyro_rad_s is None:
        raise InputError(where, f"no gyroscope and no orientation: {why} needs one of them")
    missing = [
        what
        for need, have, what in (
            (orientation, s.quat_wxyz, "an onboard orientation"),
            (acc, s.acc_m_s2, "an accelerometer"),
            (mag, s.mag_ut, "a magnetometer"),
        )
        if need and have is None
    ]
    if missing:
        raise InputError(where, f"{why} needs {' and '.join(missing)}, which this file lacks")
    return s
