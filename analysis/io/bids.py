"""BIDS-Motion recordings in and out (BIDS 1.9 "Motion"; paper section 3.3, "IMU" and "Vicon").

A BIDS-Motion session holds, per tracking system ``K``, three files of one stem
``sub-X[_ses-S]_task-T_tracksys-K[_acq-A][_run-R]``: ``_motion.tsv`` (the samples, one column per
channel, **no header row**, ``n/a`` for a missing value), ``_channels.tsv`` (one row per column of
``_motion.tsv``, in the same order: ``name, component, type, tracked_point, units`` and optionally
``placement, sampling_frequency, status, ...``) and ``_motion.json`` (``SamplingFrequency``,
``TaskName``, ...). The session's ``scans.tsv`` may give each file's ``acq_time`` (the time of
its first sample).

Reading (:func:`read_motion`) checks what the specification requires and this method needs,
each failure one line naming the file and the field: the channel table's required columns, a
``_motion.tsv`` whose column count differs from the channel table's rows, a sidecar without a
numeric ``SamplingFrequency``, a value that is not a number. Then:

* time: the ``LATENCY`` channel (s since the first sample) when there is one, else
  ``k / SamplingFrequency``;
* bad channels: a ``status`` of ``bad`` makes the channel's values NaN (a reading note);
* :func:`motion_imu` - the IMUs, one :class:`~analysis.core.sensors.imu.ImuSeries` per
  ``tracked_point`` (:func:`imu_series`, the one constructor): ``ACCEL`` -> acceleration
  (``units`` m/s^2, g, ...), ``GYRO`` or ``ANGVEL`` -> angular velocity (rad/s, deg/s, ...),
  ``MAGN`` -> magnetic field (µT, T, gauss, ...), ``ORNT`` with components ``quat_w``,
  ``quat_x``, ``quat_y``, ``quat_z`` -> the onboard orientation (read as the tracked point's
  orientation in the system's global frame, sensor -> global, the BIDS quaternion of
  ``SpatialAxes``); units through :func:`analysis.io._common.imu_unit_factor`. A tracked point
  is named as an IMU sensor is (:func:`analysis.io._common.resolve_sensor`: exact, else
  case-insensitive, else its ``placement``); one that is not in the file is one line naming
  ``<channels.tsv>:tracked_point`` and listing those that are;
* :func:`motion_markers` - the ``POS`` channels as :class:`~analysis.io._common.MarkerData`
  (millimetres from ``units`` m, cm, mm), one marker per tracked point, labelled by it.

Two tracking systems of one session (IMUs and optical markers) are put on one clock by the
specification's preferred rule, the ``acq_time`` of each file's first sample in ``scans.tsv``
(:func:`system_offset_s`): a sample at time ``t`` of system A is at
``t + (acq_time_A - acq_time_B)`` on system B's clock. A session without both ``acq_time``
values is refused there (one line), never guessed.

Writing (:func:`write_motion`, :func:`write_knee_derivative`) produces files the BIDS
validator (``bids-validator-deno``, the specification's own) accepts; docs/bids.md gives the
mapping.
"""

from __future__ import annotations

import io
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.sensors.imu import ImuSeries, gyro_from_orientation
from analysis.errors import InputError
from analysis.files import atomic_write_text, check_input_file
from analysis.io._common import (
    UNIT_TO_MM,
    ImuRecording,
    ImuSensorInfo,
    MarkerData,
    SensorKey,
    imu_unit_factor,
    read_note,
    read_text,
    resolve_sensor,
)

__all__ = [
    "BIDS_VERSION",
    "CHANNEL_COLUMNS",
    "MotionRecording",
    "find_motion",
    "motion_acq_time",
    "motion_entities",
    "motion_imu",
    "motion_markers",
    "motion_stem",
    "read_motion",
    "system_offset_s",
    "write_dataset_description",
    "write_knee_derivative",
    "write_motion",
]

#: the BIDS version the written datasets declare (BIDS-Motion is part of BIDS since 1.9)
BIDS_VERSION = "1.10.0"
#: the required columns of ``_channels.tsv``, in the specification's order
CHANNEL_COLUMNS = ("name", "component", "type", "tracked_point", "units")
#: entities of a motion file name, in the specification's order
_ENTITIES = ("sub", "ses", "task", "tracksys", "acq", "run")
_ENTITY_RE = re.compile(r"^([a-zA-Z]+)-([a-zA-Z0-9+]+)$")
#: the IMU signals by channel type, and the kind of unit each has
_IMU_TYPES = {"ACCEL": "acc", "GYRO": "gyro", "ANGVEL": "gyro", "MAGN": "mag"}
_QUAT = ("quat_w", "quat_x", "quat_y", "quat_z")
_XYZ = ("x", "y", "z")


# ----------------------------------------------------------------------------- names
def motion_entities(path: str | Path) -> dict[str, str]:
    """The entities of a BIDS motion file name, ``{"sub": "01", "task": "TUG", ...}``, and
    its ``suffix``; one-line InputError naming the file for a name that is not
    ``sub-<label>_..._<suffix>.<ext>``."""
    p = Path(path)
    name = p.name.split(".", 1)[0]
    *parts, suffix = name.split("_")
    out: dict[str, str] = {}
    for part in parts:
        m = _ENTITY_RE.match(part)
        if m is None:
            raise InputError(p, f"not a BIDS file name (entity {part!r} is not key-label)")
        out[m.group(1)] = m.group(2)
    if "sub" not in out or "task" not in out:
        raise InputError(p, "not a BIDS motion file name (needs sub-<label> and task-<label>)")
    out["suffix"] = suffix
    return out


def motion_stem(entities: Mapping[str, str]) -> str:
    """``sub-X[_ses-S]_task-T_tracksys-K[_acq-A][_run-R]`` from entities (the
    specification's order; absent or empty ones left out)."""
    return "_".join(f"{k}-{entities[k]}" for k in _ENTITIES if entities.get(k))


def _sibling(tsv: Path, suffix: str) -> Path:
    base = tsv.name[: -len("_motion.tsv")]
    return tsv.with_name(f"{base}_{suffix}")


# ----------------------------------------------------------------------------- reading
@dataclass
class MotionRecording:
    """One tracking system's recording (module docstring).

    ``path``: the ``_motion.tsv``; ``entities``: its file-name entities; ``channels``: the
    channel table (a DataFrame of strings, one row per column of ``data``, with a ``status``
    column, ``good`` when the file gives none); ``data``: (N, C) float, NaN where ``n/a`` or the
    channel is bad; ``rate_hz``: ``SamplingFrequency``; ``time_s``: (N,) s since the first
    sample; ``sidecar``: the ``_motion.json``; ``acq_time``: the first sample's acquisition
    time from ``scans.tsv`` (None when not given); ``notes``: reading notes."""

    path: Path
    entities: dict[str, str]
    channels: pd.DataFrame
    data: np.ndarray
    rate_hz: float
    time_s: np.ndarray
    sidecar: dict
    acq_time: datetime | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def channels_path(self) -> Path:
        """The ``_channels.tsv`` beside the recording."""
        return _sibling(self.path, "channels.tsv")

    def tracked_points(self, types: Sequence[str]) -> list[str]:
        """The tracked points having a channel of one of ``types``, in file order."""
        ch = self.channels
        return list(dict.fromkeys(ch.loc[ch["type"].isin(types), "tracked_point"]))


def _read_channels(p: Path) -> pd.DataFrame:
    check_input_file(p)
    text = read_text(p, "a BIDS _channels.tsv")
    try:
        ch = pd.read_csv(io.StringIO(text), sep="\t", dtype=str, keep_default_na=False)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(p, f"unreadable table ({' '.join(str(exc).split())[:100]})") from None
    ch.columns = [str(c).strip() for c in ch.columns]
    for col in CHANNEL_COLUMNS:
        if col not in ch.columns:
            raise InputError(f"{p}:{col}", "required column missing (BIDS-Motion _channels.tsv)")
    ch = ch.apply(lambda c: c.str.strip())
    if "status" not in ch.columns:
        ch["status"] = "good"
    bad = ~ch["status"].str.lower().isin(["good", "bad", "n/a", ""])
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{p}:status", f"row {i + 2}: {ch['status'].iat[i]!r} (good, bad or n/a)")
    return ch


def _read_sidecar(p: Path) -> dict:
    check_input_file(p)
    try:
        meta = json.loads(read_text(p, "a JSON sidecar"))
    except json.JSONDecodeError as exc:
        raise InputError(p, f"not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(meta, dict):
        raise InputError(p, "not a JSON object")
    fs = meta.get("SamplingFrequency")
    if fs is None:
        raise InputError(f"{p}:SamplingFrequency", "missing (REQUIRED by BIDS-Motion)")
    if isinstance(fs, bool) or not isinstance(fs, int | float) or not (np.isfinite(fs) and fs > 0):
        raise InputError(f"{p}:SamplingFrequency", f"must be a number > 0, got {fs!r}")
    return meta


def _read_samples(p: Path, n_channels: int, channels: Path) -> np.ndarray:
    text = read_text(p, "a BIDS _motion.tsv")
    lines = [ln for ln in text.split("\n") if ln.strip()]
    if not lines:
        raise InputError(p, "no samples")
    n_fields = len(lines[0].split("\t"))
    if n_fields != n_channels:
        raise InputError(
            f"{p}:columns",
            f"{n_fields} columns, but {channels.name} lists {n_channels} channels (one row per "
            "column, in order)",
        )
    counts = np.array([ln.count("\t") + 1 for ln in lines])
    off = np.flatnonzero(counts != n_channels)
    if off.size:
        i = int(off[0])
        raise InputError(f"{p}:columns", f"line {i + 1} has {counts[i]} fields for {n_channels}")
    try:
        df = pd.read_csv(
            io.StringIO("\n".join(lines)),
            sep="\t",
            header=None,
            dtype=np.float64,
            na_values=["n/a"],
            keep_default_na=False,
            engine="c",
        )
    except ValueError:
        raw = pd.read_csv(io.StringIO("\n".join(lines)), sep="\t", header=None, dtype=str)
        num = raw.apply(pd.to_numeric, errors="coerce")
        bad = (num.isna() & raw.notna() & (raw != "n/a")).to_numpy()
        i, j = (int(v[0]) for v in np.nonzero(bad))
        raise InputError(
            f"{p}:column {j + 1}", f"line {i + 1}: not a number: {raw.iat[i, j]!r}"
        ) from None
    return df.to_numpy(dtype=np.float64)


def _scans_acq_time(tsv: Path, ent: Mapping[str, str]) -> datetime | None:
    """The ``acq_time`` of ``tsv`` in its session's (else subject's) ``scans.tsv``."""
    motion_dir = tsv.parent
    session_dir = motion_dir.parent
    stem = "_".join(f"{k}-{ent[k]}" for k in ("sub", "ses") if ent.get(k))
    scans = session_dir / f"{stem}_scans.tsv"
    if not scans.is_file():
        return None
    tab = pd.read_csv(scans, sep="\t", dtype=str, keep_default_na=False)
    if "filename" not in tab.columns or "acq_time" not in tab.columns:
        return None
    rel = f"{motion_dir.name}/{tsv.name}"
    row = tab.loc[tab["filename"].str.strip() == rel, "acq_time"]
    if row.empty or row.iat[0].strip() in ("", "n/a"):
        return None
    text = row.iat[0].strip()
    try:
        return datetime.fromisoformat(text)
    except ValueError:
        raise InputError(f"{scans}:acq_time", f"{rel}: not a BIDS date-time: {text!r}") from None


def motion_acq_time(path: str | Path) -> datetime | None:
    """The ``acq_time`` (its first sample's, ``scans.tsv``) of a ``_motion.tsv``, without reading
    the samples; None when the file is not a BIDS-Motion recording or its scans file gives
    none (what the ingest's ``acq_time`` sync needs of both files of a trial)."""
    p = Path(path)
    if not p.name.endswith("_motion.tsv") or not p.is_file():
        return None
    return _scans_acq_time(p, motion_entities(p))


def read_motion(path: str | Path, notes: list[str] | None = None) -> MotionRecording:
    """Read one tracking system's ``_motion.tsv`` with its ``_channels.tsv``, ``_motion.json``
    and ``scans.tsv`` ``acq_time`` (module docstring). One-line InputError naming the file
    and the field for what the specification or the method does not allow."""
    p = check_input_file(path)
    if not p.name.endswith("_motion.tsv"):
        raise InputError(p, "not a BIDS-Motion recording (a *_motion.tsv file)")
    ent = motion_entities(p)
    notes = [] if notes is None else notes
    start = len(notes)
    ch_path = _sibling(p, "channels.tsv")
    ch = _read_channels(ch_path)
    meta = _read_sidecar(_sibling(p, "motion.json"))
    data = _read_samples(p, len(ch), ch_path)
    bad = ch["status"].str.lower().to_numpy() == "bad"
    if bad.any():
        data[:, bad] = np.nan
        names = ", ".join(ch.loc[bad, "name"])
        read_note(notes, ch_path, f"status bad: channel(s) {names} read as missing")
    rate = float(meta["SamplingFrequency"])
    lat = np.flatnonzero(ch["type"].to_numpy() == "LATENCY")
    if lat.size:
        t = data[:, int(lat[0])] * _time_factor(ch, int(lat[0]), ch_path)
        if not np.all(np.isfinite(t)) or (t.size > 1 and (np.diff(t) <= 0).any()):
            raise InputError(f"{p}:LATENCY", "must be finite and increasing")
    else:
        t = np.arange(data.shape[0]) / rate
    return MotionRecording(p, ent, ch, data, rate, t, meta, _scans_acq_time(p, ent), notes[start:])


def _time_factor(ch: pd.DataFrame, i: int, where: Path) -> float:
    unit = ch["units"].iat[i]
    return 1.0 if unit in ("s", "seconds", "n/a") else imu_unit_factor("time", unit, where)


# ----------------------------------------------------------------------------- IMUs
def _vector(rec: MotionRecording, point: str, types: Sequence[str], comps, kind) -> tuple:
    """The (N, k) channels of ``point`` of one of ``types`` with components ``comps``, in SI
    (``kind`` of :data:`analysis.io._common.IMU_UNITS`, None for quaternions); None when the
    point has no such channel, or when one of them is bad (a note says so)."""
    ch = rec.channels
    sel = ch[(ch["tracked_point"] == point) & ch["type"].isin(types)]
    if sel.empty:
        return None, None
    where = rec.channels_path
    cols, units = [], []
    for comp in comps:
        row = sel[sel["component"] == comp]
        if row.empty:
            got = ", ".join(sel["component"])
            raise InputError(
                f"{where}:component", f"{point} {'/'.join(types)}: no {comp!r} (has {got})"
            )
        cols.append(int(row.index[0]))
        units.append(row["units"].iat[0])
    if (ch.loc[cols, "status"].str.lower() == "bad").any():
        return None, f"{point} {'/'.join(types)} has a bad channel: read as absent"
    x = rec.data[:, cols].copy()
    if kind is not None:
        for j, u in enumerate(units):
            x[:, j] *= imu_unit_factor(kind, u, f"{where}:units")
    return x, None


def imu_series(rec: MotionRecording, point: str, notes: list[str]) -> ImuSeries:
    """One tracked point's IMU channels as an :class:`ImuSeries` (module docstring): the one
    constructor of this reader. A point with an orientation but no gyroscope gets the
    orientation's derivative (a note)."""
    got = {}
    for kind, types in (("acc", ["ACCEL"]), ("gyro", ["GYRO", "ANGVEL"]), ("mag", ["MAGN"])):
        got[kind], why = _vector(rec, point, types, _XYZ, kind)
        if why:
            read_note(notes, rec.channels_path, why)
    ch = rec.channels
    ornt = ch[(ch["tracked_point"] == point) & (ch["type"] == "ORNT")]
    quat = None
    if not ornt.empty:
        if set(ornt["component"]) >= set(_QUAT):
            quat, why = _vector(rec, point, ["ORNT"], _QUAT, None)
            if why:
                read_note(notes, rec.channels_path, why)
        else:
            read_note(
                notes,
                rec.channels_path,
                f"{point}: ORNT as Euler angles ({', '.join(ornt['component'])}) is not read "
                "(no rotation order this method can trust); give quat_w..quat_z",
            )
    if quat is not None:
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    gyro = got["gyro"]
    if gyro is None and quat is not None:
        gyro = gyro_from_orientation(rec.time_s, quat)
        read_note(notes, rec.channels_path, f"{point}: no GYRO; the orientation's derivative used")
    return ImuSeries(rec.time_s, quat, gyro, got["acc"], got["mag"])


def _sensor_keys(rec: MotionRecording) -> list[SensorKey]:
    ch = rec.channels
    keys = []
    for point in rec.tracked_points(["ACCEL", "GYRO", "ANGVEL", "MAGN", "ORNT"]):
        place = ch.loc[ch["tracked_point"] == point].get("placement")
        alias = () if place is None else tuple(a for a in dict.fromkeys(place) if a != "n/a")
        keys.append(SensorKey(point, point, alias))
    return keys


def motion_imu(rec: MotionRecording, names: Sequence[str] | None = None) -> ImuRecording:
    """The IMUs of a recording as an :class:`~analysis.io.imu.ImuRecording` keyed by the names
    asked for (None: every tracked point with IMU channels). A name not among the tracked
    points is one line naming ``<channels.tsv>:tracked_point``."""
    keys = _sensor_keys(rec)
    if not keys:
        raise InputError(
            f"{rec.channels_path}:type", "no IMU channels (ACCEL, GYRO, ANGVEL, MAGN, ORNT)"
        )
    chosen = [k.name for k in keys] if names is None else list(dict.fromkeys(map(str, names)))
    notes = list(rec.notes)
    series, info = {}, {}
    for want in chosen:
        k = keys[resolve_sensor(f"{rec.channels_path}:tracked_point", keys, want)]
        series[want] = imu_series(rec, k.name, notes)
        info[want] = ImuSensorInfo(k.name, k.name, rec.rate_hz, "bids-motion", str(rec.path))
    clock = "BIDS-Motion: s since the first sample (LATENCY, else row / SamplingFrequency)"
    return ImuRecording(series, info, tuple(notes), "bids-motion", clock)


# ----------------------------------------------------------------------------- markers
def motion_markers(rec: MotionRecording) -> MarkerData:
    """The ``POS`` channels as :class:`MarkerData` (mm, the system's frame as stored, NaN
    gaps), one marker per tracked point labelled by it; t = 0 s at the first sample."""
    ch = rec.channels
    points = rec.tracked_points(["POS"])
    if not points:
        raise InputError(f"{rec.channels_path}:type", "no POS channels (marker positions)")
    out = np.full((rec.data.shape[0], len(points), 3), np.nan)
    for j, point in enumerate(points):
        sel = ch[(ch["tracked_point"] == point) & (ch["type"] == "POS")]
        for a, comp in enumerate(_XYZ):
            row = sel[sel["component"] == comp]
            if row.empty:
                raise InputError(f"{rec.channels_path}:component", f"{point} POS: no {comp!r}")
            unit = row["units"].iat[0].strip().lower()
            if unit not in UNIT_TO_MM:
                raise InputError(
                    f"{rec.channels_path}:units", f"{point} POS in {unit!r}; expected m, cm or mm"
                )
            out[:, j, a] = rec.data[:, int(row.index[0])] * UNIT_TO_MM[unit]
    return MarkerData(
        points,
        out,
        rec.rate_hz,
        source=str(rec.path),
        start_time_s=float(rec.time_s[0]),
        notes=list(rec.notes),
    )


# ----------------------------------------------------------------------------- sessions
def system_offset_s(a: MotionRecording, b: MotionRecording) -> float:
    """Seconds to add to a time on ``a``'s clock to put it on ``b``'s: ``acq_time(a) -
    acq_time(b)`` (each the time of its file's first sample, ``scans.tsv``; module docstring).
    One-line InputError naming the session's scans file when either is not given."""
    for r in (a, b):
        if r.acq_time is None:
            raise InputError(
                f"{r.path.parent.parent}:scans.tsv:acq_time",
                f"{r.path.name}: no acq_time; two tracking systems are paired by acq_time",
            )
    return (a.acq_time - b.acq_time).total_seconds()


def find_motion(
    root: str | Path,
    subject: str,
    task: str,
    session: str | None = None,
    run: str | None = None,
    tracksys: str | None = None,
) -> list[Path]:
    """The ``_motion.tsv`` files of a BIDS dataset matching the entities given, indexed by
    pybids (:class:`bids.BIDSLayout`, the BIDS project's own indexer; docs/bids.md says why),
    sorted. One-line InputError naming the root when it is not a BIDS dataset or nothing
    matches (listing the subjects, tasks, sessions it has)."""
    from bids import BIDSLayout

    r = Path(root)
    if not (r / "dataset_description.json").is_file():
        raise InputError(r, "not a BIDS dataset (no dataset_description.json)")
    layout = BIDSLayout(r, validate=False, derivatives=False)
    query = {"subject": subject, "task": task, "suffix": "motion", "extension": ".tsv"}
    for key, val in (("session", session), ("run", run), ("tracksys", tracksys)):
        if val is not None:
            query[key] = int(val) if key == "run" and str(val).isdigit() else val
    files = sorted(Path(f.path) for f in layout.get(**query))
    if not files:
        have = {
            "subjects": layout.get_subjects(),
            "tasks": layout.get_tasks(),
            "sessions": layout.get_sessions(),
        }
        what = "; ".join(f"{k}: {', '.join(map(str, v)) or '(none)'}" for k, v in have.items())
        asked = ", ".join(f"{k}={v}" for k, v in query.items() if k not in ("suffix", "extension"))
        raise InputError(r, f"no _motion.tsv for {asked} ({what})")
    return files


# ----------------------------------------------------------------------------- writing
def write_motion(
    folder: str | Path,
    entities: Mapping[str, str],
    channels: pd.DataFrame,
    data: np.ndarray,
    sidecar: Mapping,
    *,
    float_format: str | None = None,
) -> Path:
    """Write one tracking system's ``_motion.tsv`` (no header, ``n/a`` for NaN; values in
    ``float_format``, default the shortest repr that reads back to the same float64),
    ``_channels.tsv`` and ``_motion.json`` into ``folder`` (atomically); returns the
    ``_motion.tsv`` path. ``channels`` has the :data:`CHANNEL_COLUMNS` first; ``sidecar`` must
    hold ``SamplingFrequency``."""
    folder = Path(folder)
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(channels):
        raise InputError(folder, f"data {data.shape} for {len(channels)} channels")
    if "SamplingFrequency" not in sidecar:
        raise InputError(folder, "sidecar needs SamplingFrequency")
    stem = motion_stem(entities)
    folder.mkdir(parents=True, exist_ok=True)
    body = pd.DataFrame(data).to_csv(
        sep="\t",
        header=False,
        index=False,
        na_rep="n/a",
        float_format=float_format,
        lineterminator="\n",
    )
    atomic_write_text(folder / f"{stem}_motion.tsv", body)
    atomic_write_text(
        folder / f"{stem}_channels.tsv", channels.to_csv(sep="\t", index=False, lineterminator="\n")
    )
    atomic_write_text(folder / f"{stem}_motion.json", json.dumps(dict(sidecar), indent=2) + "\n")
    return folder / f"{stem}_motion.tsv"


def write_dataset_description(root: str | Path, description: Mapping) -> Path:
    """``root/dataset_description.json`` with ``BIDSVersion`` (:data:`BIDS_VERSION`) and the
    fields given."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    out = {"Name": "", "BIDSVersion": BIDS_VERSION, **description}
    atomic_write_text(root / "dataset_description.json", json.dumps(out, indent=2) + "\n")
    return root / "dataset_description.json"


def write_knee_derivative(
    deriv_root: str | Path,
    source: MotionRecording | Mapping[str, str],
    time_s: np.ndarray,
    flexion_deg: np.ndarray,
    side: str,
    method_sidecar: Mapping,
    generated_by: Mapping,
    *,
    rate_hz: float,
) -> Path:
    """A BIDS derivative of one recording's knee flexion (docs/bids.md): the dataset's
    ``dataset_description.json`` (``DatasetType: derivative``, ``GeneratedBy``), and with the
    source's entities, its tracking system ``K`` named ``Kknee`` (``desc-knee`` would be the
    derivative convention, but the schema's motion rule has no ``desc`` entity and the
    validator refuses it), a ``_motion.tsv`` with a ``LATENCY`` channel (s) and
    the ``JNTANG`` channel ``knee_angle_<side>`` (deg, flexion positive), its
    ``_channels.tsv`` and a ``_motion.json`` carrying the method's sidecar under
    ``KneeFlexionMethod``. ``side`` is ``r`` or ``l``. Returns the ``_motion.tsv``."""
    side = str(side).lower()
    if side not in ("r", "l"):
        raise InputError("side", f"must be r or l, got {side!r}")
    ent = dict(source.entities if isinstance(source, MotionRecording) else source)
    ent.pop("suffix", None)
    src_sys = ent.get("tracksys", "")
    ent["tracksys"] = f"{src_sys}knee"  # the schema's motion files take no desc entity
    task = ent["task"]
    root = Path(deriv_root)
    write_dataset_description(
        root,
        {
            "Name": "Knee flexion (McGrath, Fineman & Stirling 2018 PCA method)",
            "DatasetType": "derivative",
            "GeneratedBy": [dict(generated_by)],
        },
    )
    folder = root / f"sub-{ent['sub']}"
    if ent.get("ses"):
        folder = folder / f"ses-{ent['ses']}"
    point = "RightKnee" if side == "r" else "LeftKnee"
    channels = pd.DataFrame(
        {
            "name": ["latency", f"knee_angle_{side}"],
            "component": ["n/a", "n/a"],
            "type": ["LATENCY", "JNTANG"],
            "tracked_point": ["n/a", point],
            "units": ["s", "deg"],
        }
    )
    data = np.column_stack([np.asarray(time_s, float), np.asarray(flexion_deg, float)])
    sidecar = {
        "SamplingFrequency": float(rate_hz),
        "TaskName": task,
        "TrackingSystemName": f"knee flexion computed from tracksys-{src_sys}",
        "MotionChannelCount": 2,
        "JNTANGChannelCount": 1,
        "LATENCYChannelCount": 1,
        "KneeFlexionMethod": dict(method_sidecar),
    }
    return write_motion(folder / "motion", ent, channels, data, sidecar)
