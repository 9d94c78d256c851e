"""A recording's two IMUs, whatever form the manifest lists them in (section 3.3, "IMU").

The one place the pipeline reads a trial's (or the static trial's) IMU files: the ingest
(:mod:`analysis.ingest.trial`), stage 03's static datum and stage 10's whole recordings all
call :func:`read_recording` (or :func:`recording_on_vicon`, :func:`static_imus`). The files come
from :func:`analysis.io.manifest.imu_files`; per form:

* one file holding both sensors (kinds ``imu_h5``, ``imu``): the format is found from the
  content (:func:`analysis.io.imu.detect_imu_format`). Any format but Opal is read by
  :func:`analysis.io.imu.read_imu` with the subject's two sensor names and the ``imu_columns``
  map the manifest gives. An Opal file is read by :func:`analysis.io.opal.read_opal` (the same
  reader ``read_imu`` dispatches to, by the same name rule) because the ingest needs what the
  format-neutral record does not carry: the Opal Time in µs since the Unix epoch (the lag
  convention's clock) and the ``Trigger`` annotation on it
  (:func:`analysis.io.opal.read_annotations`);
* one Xsens export per sensor (``imu_thigh`` + ``imu_shank``): :func:`analysis.io.imu.read_imu_files`,
  the two files paired by PacketCounter; the manifest's ``rate_hz``, when given, is their
  sample rate (MT Manager 2019 and later exports state none, and OpenSim's 40 Hz would be
  wrong). The sensors are the roles of the rows; their device IDs name them in messages.

**Clock.** Every sensor's :attr:`RecordedSensor.time_us` is on the IMU clock, in integer µs:
since the Unix epoch for an Opal file, else the reader's ``time_s`` (s since the recording's
first sample, the file's own time column, or the C3D analog clock; :attr:`Recording.clock`)
rounded to the µs. The compendium's lag convention (:mod:`analysis.core.sensors.sync`) reads
``t_vicon = t_imu_s - lag_s`` on that clock; :meth:`RecordedSensor.vicon_time_s` applies it
(from the epoch µs for Opal, from ``time_s`` exactly otherwise). A ``same_file`` recording (the
IMU channels of the trial's own markers C3D, :attr:`analysis.io.manifest.ImuFiles.same_file`)
is on the markers' clock: lag 0.

**A sensor not found** is not an error here: it is absent from :attr:`Recording.sensors` and
:attr:`Recording.missing` says why (the ingest's "missing IMU data" exclusion, as for an
Opal file that lost a sensor). Every other problem of a file is its reader's one-line
InputError. Reading notes are kept in :attr:`Recording.notes`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.sync import vicon_time_s
from analysis.errors import InputError
from analysis.io.imu import detect_imu_format, read_imu, read_imu_files
from analysis.io.manifest import ImuFiles, imu_files, subject_info
from analysis.io.markers import ReadWarning
from analysis.io.opal import read_annotations, read_opal

__all__ = [
    "SEGMENTS",
    "RecordedSensor",
    "Recording",
    "read_recording",
    "recording_on_vicon",
    "static_imus",
    "sensor_labels",
]

#: the two sensors of a recording, in this order everywhere
SEGMENTS = ("thigh", "shank")


@dataclass(frozen=True)
class RecordedSensor:
    """One sensor of a :class:`Recording`: ``name`` (the label asked for, or an Xsens file's
    device ID), ``sensor_id``, ``rate_hz``, ``series`` (its samples, ``time_s`` on the IMU
    clock: since the sensors' first sample for Opal, the reader's times otherwise), ``time_us``
    (N,) int64 on the IMU clock (module docstring) and ``epoch`` (``time_us`` counts from the
    Unix epoch: an Opal file)."""

    name: str
    sensor_id: str
    rate_hz: float
    series: ImuSeries
    time_us: np.ndarray
    epoch: bool

    @property
    def quat_wxyz(self) -> np.ndarray | None:
        """Onboard orientation (N, 4), scalar first, sensor -> Earth, or None."""
        return self.series.quat_wxyz

    @property
    def gyro_rad_s(self) -> np.ndarray | None:
        """Body-frame angular velocity (N, 3), rad/s, or None."""
        return self.series.gyro_rad_s

    @property
    def acc_m_s2(self) -> np.ndarray | None:
        """Body-frame specific force (N, 3), m/s^2, or None."""
        return self.series.acc_m_s2

    @property
    def mag_ut(self) -> np.ndarray | None:
        """Body-frame magnetic field (N, 3), µT, or None."""
        return self.series.mag_ut

    def vicon_time_s(self, lag_s: float) -> np.ndarray:
        """The sample times on the Vicon clock, s: ``t_vicon = t_imu_s - lag_s`` (section 3.3,
        :func:`analysis.core.sensors.sync.vicon_time_s` for the epoch µs of an Opal file)."""
        if self.epoch:
            return vicon_time_s(self.time_us, lag_s)
        return self.series.time_s - float(lag_s)

    def on_vicon(self, lag_s: float) -> ImuSeries:
        """The series with its times on the Vicon clock (:meth:`vicon_time_s`)."""
        return replace(self.series, time_s=self.vicon_time_s(lag_s))


@dataclass(frozen=True)
class Recording:
    """The two IMUs of one recording (module docstring): ``sensors`` {"thigh"|"shank":
    :class:`RecordedSensor`} (those found), ``missing`` {segment: why it is absent},
    ``format`` (:data:`analysis.io.imu.IMU_FORMATS`), ``clock`` (how the times were made),
    ``notes`` (reading notes), ``files`` (the manifest's :class:`~analysis.io.manifest.ImuFiles`)
    and ``trigger_time_us`` (the Opal trigger annotation, µs since the epoch, or None)."""

    sensors: dict
    missing: dict
    format: str
    clock: str
    notes: tuple
    files: ImuFiles
    trigger_time_us: int | None = None

    @property
    def same_clock(self) -> bool:
        """The IMUs are the analog channels of the markers' own C3D: on its clock (lag 0)."""
        return self.files.same_file and self.format == "c3d"


def _as_us(time_s: np.ndarray) -> np.ndarray:
    """Seconds on a non-epoch IMU clock as int64 µs (rounded)."""
    return np.round(np.asarray(time_s, float) * 1e6).astype(np.int64)


def _annotation_time_us(path: Path, name: str, notes: list[str]) -> int | None:
    """Time (µs) of the first annotation called ``name`` in an Opal file, or None; an
    unreadable annotation table is a reading note (the trigger then counts as absent)."""
    try:
        ann = read_annotations(path)
    except InputError as exc:
        note = f"{exc}; the annotations are not used"
        notes.append(note)
        warnings.warn(note, ReadWarning, stacklevel=2)
        return None
    sel = ann[ann["annotation"].astype(str).str.strip() == name]
    return None if sel.empty else int(sel["time_us"].iloc[0])


def _opal(files: ImuFiles, labels: dict, trigger: str, notes: list[str]) -> Recording:
    """An Opal file: the two sensors by name (:func:`analysis.io.opal.read_opal`), epoch µs."""
    path = files.paths[""]
    got = read_opal(path, labels=[labels[s] for s in SEGMENTS], notes=notes)
    sensors, missing = {}, {}
    first = [np.asarray(got[labels[s]].time_us) for s in SEGMENTS if labels[s] in got]
    t0_us = int(first[0][0]) if first and first[0].size else 0  # the first sensor's first sample
    for seg in SEGMENTS:
        o = got.get(labels[seg])
        if o is None:
            missing[seg] = f"sensor '{labels[seg]}' not in {path.name}"
            continue
        t_us = np.asarray(o.time_us).astype(np.int64)
        sensors[seg] = RecordedSensor(
            labels[seg], o.sensor_id, float(o.rate_hz), o.series(t0_us=t0_us), t_us, True
        )
    ann = _annotation_time_us(path, trigger, notes)
    clock = f"Opal Time, µs since the Unix epoch (time_s since {t0_us} µs)"
    return Recording(sensors, missing, "apdm-h5", clock, (), files, ann)


def _not_found(exc: InputError, path: Path, labels: dict) -> dict | None:
    """{segment: why} when the reader's error is a sensor name the file lacks, else None."""
    if not exc.what.startswith("sensor not found"):
        return None
    for seg in SEGMENTS:
        if exc.where.endswith(f":{labels[seg]}"):
            offered = exc.what.partition("; ")[2]
            return {seg: f"sensor '{labels[seg]}' not in {path.name} ({offered})"}
    return None


def _one_file(files: ImuFiles, labels: dict, notes: list[str]) -> Recording:
    """One file of any other format (:func:`analysis.io.imu.read_imu`)."""
    path = files.paths[""]
    try:
        rec = read_imu(path, [labels[s] for s in SEGMENTS], columns=files.columns, notes=notes)
    except InputError as exc:
        missing = _not_found(exc, path, labels)
        if missing is None:
            raise
        fmt = detect_imu_format(path, columns=files.columns)
        return Recording({}, missing, fmt, "", (), files)
    sensors = {}
    for seg in SEGMENTS:
        s, i = rec.sensors[labels[seg]], rec.info[labels[seg]]
        sensors[seg] = RecordedSensor(
            labels[seg], i.sensor_id, float(i.rate_hz), s, _as_us(s.time_s), False
        )
    return Recording(sensors, {}, rec.format, rec.clock, (), files)


def _pair(files: ImuFiles, notes: list[str]) -> Recording:
    """One Xsens export per sensor (:func:`analysis.io.imu.read_imu_files`)."""
    rate = files.rate_hz if np.isfinite(files.rate_hz) else None
    rec = read_imu_files(files.paths, rate_hz=rate, notes=notes)
    sensors = {}
    for seg in SEGMENTS:
        s, i = rec.sensors[seg], rec.info[seg]
        sensors[seg] = RecordedSensor(
            i.sensor_id, i.sensor_id, float(i.rate_hz), s, _as_us(s.time_s), False
        )
    return Recording(sensors, {}, rec.format, rec.clock, (), files)


def read_recording(
    manifest: pd.DataFrame,
    subject: str,
    trial: int | None,
    labels: dict,
    *,
    trigger: str = "Trigger",
    files: ImuFiles | None = None,
) -> Recording | None:
    """The two IMUs of a trial (``trial=None``: of the subject's static trial), read from the
    files the manifest lists (:func:`analysis.io.manifest.imu_files`, or ``files``) in any form
    (module docstring); None when the manifest has no IMU row for it. ``labels`` {"thigh",
    "shank": sensor name} (unused for one file per sensor); ``trigger`` the Opal annotation
    of the external trigger. One-line InputError for an unreadable or absent file, two
    segments naming one sensor, or a reader's error other than a sensor not found."""
    files = imu_files(manifest, subject, trial) if files is None else files
    if files is None:
        return None
    notes: list[str] = []
    if files.form == "imu_pair":
        rec = _pair(files, notes)
    else:
        if labels["thigh"] == labels["shank"]:
            raise InputError(
                f"{files.paths['']}:{labels['thigh']}", "thigh and shank name the same sensor"
            )
        fmt = detect_imu_format(files.paths[""], columns=files.columns)
        if fmt == "apdm-h5" and files.columns is None:
            rec = _opal(files, labels, trigger, notes)
        else:
            rec = _one_file(files, labels, notes)
    return replace(rec, notes=tuple(dict.fromkeys(notes)))


def sensor_labels(manifest: pd.DataFrame, subject: str, params: dict) -> dict:
    """{"thigh", "shank": sensor name}: the subject parameters' ``imu_thigh_label`` /
    ``imu_shank_label``, else the subjects table's (docs/architecture.md, ``subjects.csv``)."""
    out = {}
    for seg in SEGMENTS:
        key = f"imu_{seg}_label"
        value = params.get(key)
        if not value:
            info, path = subject_info(manifest, subject)
            value = info.get(key)
            if not value:
                raise InputError(f"{path}:{key}", f"missing for subject {subject}")
        out[seg] = str(value)
    return out


def recording_on_vicon(
    manifest: pd.DataFrame, subject: str, trial: int, labels: dict, lag_s: float
) -> dict | None:
    """The whole IMU recording of a trial, both sensors, as :class:`ImuSeries` on the Vicon
    clock (``t_vicon = t_imu_s - lag_s``, module docstring; ``lag_s`` the ingest's): what the
    orientation filters of the stages run on (they get the samples before and after the trial
    bounds). None when the manifest lists no IMU file, a file is absent, a sensor is missing
    or ``lag_s`` is not finite (the ingest's accounting says why)."""
    if not np.isfinite(lag_s):
        return None
    files = imu_files(manifest, subject, trial)
    if files is None or not all(Path(f).is_file() for f in files.paths.values()):
        return None
    rec = read_recording(manifest, subject, trial, labels, files=files)
    if rec.missing:
        return None
    return {seg: rec.sensors[seg].on_vicon(lag_s) for seg in SEGMENTS}


def static_imus(
    manifest: pd.DataFrame, subject: str, labels: dict
) -> tuple[ImuSeries, ImuSeries, str]:
    """The two sensors of the subject's static (standing) trial on their own clock, and the
    file(s) they came from, for the ``static`` datum (:mod:`analysis.core.datum.resolve`). One-line
    InputError saying why there is none: no static IMU row, a sensor not in the file."""
    rec = read_recording(manifest, subject, None, labels)
    if rec is None:
        raise InputError(
            f"manifest:{subject}",
            "no static_imu_h5 row (nor static_imu, or static_imu_thigh + static_imu_shank)",
        )
    where = ", ".join(str(p) for p in rec.files.paths.values())
    for seg in SEGMENTS:
        if seg in rec.missing:
            raise InputError(f"{where}:{labels[seg]}", "sensor label not in the static trial")
    return rec.sensors["thigh"].series, rec.sensors["shank"].series, where
