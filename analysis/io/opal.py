"""APDM Opal v5 HDF5 files through h5py (read and write).

Layout (docs/architecture.md, "Opal HDF5 (v5 layout)"; APDM's "HDF5 file format,
version 5" description of Motion Studio exports)::

    / (attrs: FileFormatVersion=5, CaseIdList=[...])
    /Sensors/<id>/Accelerometer   (N,3) float64 m/s^2
    /Sensors/<id>/Gyroscope       (N,3) float64 rad/s
    /Sensors/<id>/Magnetometer    (N,3) float64 uT
    /Sensors/<id>/Time            (N,)  uint64 us since the Unix epoch
    /Sensors/<id>/Configuration   attrs "Label 0" (e.g. "Right Thigh"), "Sample Rate"
    /Processed/<id>/Orientation   (N,4) float64 scalar-first, sensor -> Earth
    /Annotations                  compound (Time uint64, Sensor ID uint64, Annotation S64)

Signals are in the sensor frame; the onboard orientation maps sensor to the Earth frame
(ENU-like, Z up, arbitrary heading), scalar first (architecture "Conventions").

The reader checks structure, dtypes and lengths and names the offending ``file:field``
in a one-line :class:`InputError`; it does *not* repair timestamps. Timestamp checks
(monotonic, no duplicates, rate consistent, dropouts) are a separate step,
:func:`validate_timestamps`, so that the ingest can record them as exclusion reasons
(paper section 3.2: trials with incomplete IMU data were excluded).

The writer is deterministic (no object timestamps, fixed attribute order, fixed HDF5
library format bounds, groups created in sorted order) and atomic (temporary file in the
same folder, then :func:`os.replace`).
"""

from __future__ import annotations

import contextlib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.sync import vicon_time_s
from analysis.errors import InputError
from analysis.files import atomic_path, check_input_file
from analysis.io._common import read_note

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "OpalSensor",
    "OpalPieces",
    "open_opal_pieces",
    "read_opal",
    "sensor_names",
    "read_annotations",
    "write_opal",
    "validate_timestamps",
    "ANNOTATION_DTYPE",
    "RATE_TOLERANCE",
]

#: compound dtype of /Annotations
ANNOTATION_DTYPE = np.dtype([("Time", "<u8"), ("Sensor ID", "<u8"), ("Annotation", "S64")])

#: relative tolerance between "Sample Rate" and the median timestamp step
RATE_TOLERANCE = 0.01

#: HDF5 format bounds used by the writer (fixed so that bytes do not depend on h5py defaults)
LIBVER = ("earliest", "v110")

_SIGNALS = (
    ("Accelerometer", "acc_m_s2", 3),
    ("Gyroscope", "gyro_rad_s", 3),
    ("Magnetometer", "mag_ut", 3),
)


@dataclass
class OpalSensor:
    """One Opal sensor of a file.

    ``time_us`` (N,) uint64 microseconds since the Unix epoch, as recorded;
    ``acc_m_s2``, ``gyro_rad_s``, ``mag_ut`` (N, 3) float64 in the sensor frame (``mag_ut``
    None when a sensor read by name has no magnetometer dataset); ``quat_wxyz`` (N, 4)
    float64 scalar-first sensor -> Earth, or None when the file has no ``/Processed``
    orientation for this sensor.
    """

    sensor_id: str
    label: str
    rate_hz: float
    time_us: np.ndarray
    acc_m_s2: np.ndarray
    gyro_rad_s: np.ndarray
    mag_ut: np.ndarray | None
    quat_wxyz: np.ndarray | None

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.time_us.shape[0])

    def series(self, *, t0_us: int | None = None, lag_s: float | None = None) -> ImuSeries:
        """This sensor as an :class:`~analysis.core.sensors.imu.ImuSeries` (the Opal reader's one
        constructor). Times in seconds: on the Vicon clock ``t_vicon = t_imu_epoch_s - lag_s``
        when ``lag_s`` is given (the ingest's mapping, :func:`analysis.core.sensors.sync.vicon_time_s`),
        else since ``t0_us`` (µs since the Unix epoch; default: this sensor's first sample)."""
        t_us = np.asarray(self.time_us).astype(np.int64)
        if lag_s is not None:
            t = vicon_time_s(t_us, lag_s)
        else:
            t = (t_us - (int(t_us[0]) if t0_us is None else int(t0_us))) / 1e6
        return ImuSeries(t, self.quat_wxyz, self.gyro_rad_s, self.acc_m_s2, self.mag_ut)


def _text(v) -> str:
    """An HDF5 attribute value as a str (bytes, numpy bytes/str, 1-element arrays)."""
    if isinstance(v, np.ndarray):
        if v.size != 1:
            raise ValueError("not a scalar")
        v = v.reshape(-1)[0]
    if isinstance(v, bytes | np.bytes_):
        return bytes(v).decode("utf-8", errors="replace").rstrip("\x00").strip()
    return str(v).strip()


@contextmanager
def _corrupt_guard(p: Path):
    """Turn h5py/HDF5 errors raised while walking a damaged file into one-line InputErrors."""
    try:
        yield
    except InputError:
        raise
    except (
        OSError,
        RuntimeError,
        KeyError,
        ValueError,
        TypeError,
        AttributeError,
        IndexError,
    ) as exc:
        what = " ".join(str(exc).split())[:100]
        raise InputError(
            p, f"truncated or corrupt HDF5 file ({type(exc).__name__}: {what})"
        ) from None


def _open(p: Path):
    import h5py

    try:
        is_h5 = h5py.is_hdf5(str(p))
    except OSError:
        is_h5 = False
    if not is_h5:
        raise InputError(p, "not an HDF5 file")
    try:
        return h5py.File(str(p), "r")
    except OSError as exc:
        raise InputError(
            p, f"truncated or corrupt HDF5 file ({' '.join(str(exc).split())[:100]})"
        ) from None


def _as_kind(arr: np.ndarray, kind: str, where: str) -> np.ndarray:
    """A dataset's values as float64 (``kind="float"``) or uint64 microseconds (``"time"``)."""
    if kind == "float":
        if not np.issubdtype(arr.dtype, np.number):
            raise InputError(where, f"must be numeric, found dtype {arr.dtype}")
        return arr.astype(np.float64, copy=False)
    if not np.issubdtype(arr.dtype, np.integer):
        raise InputError(where, f"must be integer microseconds (uint64), found dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.signedinteger) and (arr < 0).any():
        raise InputError(where, "negative timestamps")
    return arr.astype(np.uint64)


def _read_ds(p: Path, f, key: str, ncols: int | None, kind: str) -> np.ndarray:
    """One dataset, checked: present, readable, numeric of ``kind``, shape (N,) or (N, ncols)."""
    import h5py

    where = f"{p}:{key}"
    if key not in f:
        raise InputError(where, "missing dataset")
    obj = f[key]
    if not isinstance(obj, h5py.Dataset):
        raise InputError(where, "is not a dataset")
    # a real (float or integer) dataset is converted to float64 by HDF5 as it is read (as
    # numpy's astype would, without a second full-length copy of a float32 file's samples);
    # anything else is read as stored and checked by _as_kind
    real = np.issubdtype(obj.dtype, np.floating) or np.issubdtype(obj.dtype, np.integer)
    convert = kind == "float" and real
    try:
        arr = np.asarray(obj.astype(np.float64)[()] if convert else obj[()])
    except (OSError, RuntimeError, ValueError) as exc:
        raise InputError(
            where, f"unreadable (truncated or corrupt file: {' '.join(str(exc).split())[:80]})"
        ) from None
    arr = _as_kind(arr, kind, where)
    if ncols is None and arr.ndim != 1:
        raise InputError(where, f"must have shape (N,), found {arr.shape}")
    if ncols is not None and (arr.ndim != 2 or arr.shape[1] != ncols):
        raise InputError(where, f"must have shape (N, {ncols}), found {arr.shape}")
    return arr


def _read_configuration(p: Path, f, sid: str) -> tuple[str, float]:
    """A sensor's ``Label 0`` and ``Sample Rate`` (Hz) from its Configuration attributes."""
    cfg_key = f"/Sensors/{sid}/Configuration"
    if cfg_key not in f:
        raise InputError(f"{p}:{cfg_key}", "missing group")
    attrs = f[cfg_key].attrs
    for a in ("Label 0", "Sample Rate"):
        if a not in attrs:
            raise InputError(f"{p}:{cfg_key}:{a}", "missing attribute")
    try:
        label = _text(attrs["Label 0"])
    except ValueError:
        raise InputError(f"{p}:{cfg_key}:Label 0", "must be a single string") from None
    if not label:
        raise InputError(f"{p}:{cfg_key}:Label 0", "empty label")
    try:
        rate_hz = float(np.asarray(attrs["Sample Rate"]).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        raise InputError(f"{p}:{cfg_key}:Sample Rate", "not a number") from None
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise InputError(f"{p}:{cfg_key}:Sample Rate", f"must be > 0, got {rate_hz}")
    return label, rate_hz


def _read_sensor(p: Path, f, sid: str, has_processed: bool) -> OpalSensor:
    """One sensor: configuration, signals, timestamps and onboard orientation (if any), all
    of the same length."""
    base = f"/Sensors/{sid}"
    label, rate_hz = _read_configuration(p, f, sid)
    time_us = _read_ds(p, f, f"{base}/Time", None, "time")
    sig = {attr: _read_ds(p, f, f"{base}/{name}", nc, "float") for name, attr, nc in _SIGNALS}
    quat = _orientation_checked(p, f, sid, has_processed, time_us, sig)
    return OpalSensor(sid, label, rate_hz, time_us, quat_wxyz=quat, **sig)


def _orientation_checked(p: Path, f, sid: str, has_processed: bool, time_us, sig: dict):
    """The onboard orientation (or None), after checking that every signal of ``sig`` (None:
    absent) and the orientation have as many samples as Time."""
    q_key = f"/Processed/{sid}/Orientation"
    quat = _read_ds(p, f, q_key, 4, "float") if has_processed and q_key in f else None
    n = time_us.shape[0]
    for name, attr, _nc in _SIGNALS:
        if sig[attr] is not None and sig[attr].shape[0] != n:
            raise InputError(
                f"{p}:/Sensors/{sid}/{name}", f"has {sig[attr].shape[0]} samples but Time has {n}"
            )
    if quat is not None and quat.shape[0] != n:
        raise InputError(f"{p}:{q_key}", f"has {quat.shape[0]} samples but Time has {n}")
    return quat


def read_opal(
    path: str | Path, labels=None, *, notes: list[str] | None = None, magnetometer: bool = True
) -> dict[str, OpalSensor]:
    """Read the sensors of an APDM Opal v5 HDF5 file (architecture "Opal HDF5").

    Units: acceleration m/s^2, angular velocity rad/s (sensor frame), magnetic field uT,
    time us since the Unix epoch (uint64), orientation scalar-first sensor -> Earth.

    ``labels`` None: every sensor, keyed by its ``Label 0``, strictly - InputError naming
    ``file:field`` for a missing ``/Sensors`` group or sensor dataset, a missing ``Label 0`` /
    ``Sample Rate``, wrong shapes or dtypes, mismatched lengths, duplicated labels (the
    compendium's own files). ``labels`` a list of names: only those sensors, keyed by the
    name asked for (a name absent from the file is absent from the result; the caller says
    so, :func:`sensor_names` lists what there is). A name matches a ``Label 0``, else a
    sensor ID (the ``/Sensors`` group name, for sensors without a label), else a unique
    case-insensitive label. The other sensors are not read, so a damaged or unlabelled
    sensor the user did not ask for cannot refuse the file. A sensor read by name may lack
    ``Sample Rate`` (then the Time steps give it, with a note) and ``Magnetometer``
    (``mag_ut`` None; only the 9D orientation option needs it); ``magnetometer=False`` does not
    read the sensors' magnetometers at all (``mag_ut`` None, for a caller whose orientation
    option does not use them; with ``labels`` only: the whole file is read strictly). Notes go to ``notes`` and
    are emitted as :class:`~analysis.io._common.ReadWarning`. Timestamps are returned as
    recorded; check them with :func:`validate_timestamps`.
    """
    import h5py

    p = check_input_file(path)
    notes = [] if notes is None else notes
    with _corrupt_guard(p), _open(p) as f:
        if "Sensors" not in f or not isinstance(f["Sensors"], h5py.Group):
            raise InputError(f"{p}:/Sensors", _no_sensors_group(f))
        ids = sorted(f["Sensors"].keys())
        if not ids:
            raise InputError(f"{p}:/Sensors", "contains no sensors")
        has_processed = "Processed" in f and isinstance(f["Processed"], h5py.Group)
        if labels is not None:
            known = {sid: _lenient_label(f, sid) for sid in ids}
            out = {}
            for name in dict.fromkeys(str(x) for x in labels):
                sid = _resolve(p, known, name)
                if sid is not None:
                    out[name] = _read_named_sensor(
                        p, f, sid, known[sid], has_processed, notes, magnetometer
                    )
            return out
        out: dict[str, OpalSensor] = {}
        for sid in ids:
            sensor = _read_sensor(p, f, sid, has_processed)
            if sensor.label in out:
                raise InputError(
                    f"{p}:/Sensors/{sid}/Configuration:Label 0",
                    f"label {sensor.label!r} used by sensors {out[sensor.label].sensor_id} "
                    f"and {sid}",
                )
            out[sensor.label] = sensor
    return out


def _no_sensors_group(f) -> str:
    """Why a file without ``/Sensors`` is refused (the pre-v5 APDM layout named as such)."""
    version = f.attrs.get("FileFormatVersion", f.attrs.get("File_Format_Version"))
    if version is not None or "CaseIdList" in f.attrs or "CaseIdList" in f:
        v = "" if version is None else f" (FileFormatVersion {_attr_text(version)})"
        return (
            f"missing group: an APDM file of the pre-v5 layout{v} (per-case groups with "
            "Calibrated/ data) is not read here; export it from Mobility Lab / Motion Studio "
            "as HDF5 version 5"
        )
    return "missing group (not an Opal v5 file?)"


def _attr_text(v) -> str:
    try:
        return _text(v)
    except ValueError:
        return str(v)


def _lenient_label(f, sid: str) -> str:
    """A sensor's ``Label 0`` for look-up, or "" when it is missing or unreadable."""
    try:
        attrs = f[f"/Sensors/{sid}/Configuration"].attrs
        return _text(attrs["Label 0"]) if "Label 0" in attrs else ""
    except (KeyError, ValueError, TypeError, OSError):
        return ""


def _resolve(p: Path, labels: dict[str, str], name: str) -> str | None:
    """The sensor ID a name refers to (label, else ID, else unique case-insensitive label),
    from ``labels`` (sensor ID -> :func:`_lenient_label`, in sorted ID order)."""
    ids = list(labels)
    for match in (
        lambda sid: labels[sid] == name,
        lambda sid: sid == name,
        lambda sid: labels[sid].casefold() == name.casefold(),
    ):
        found = [sid for sid in ids if match(sid)]
        if len(found) > 1:
            raise InputError(
                f"{p}:{name}",
                f"label used by sensors {', '.join(found)}: name one by its sensor ID",
            )
        if found:
            return found[0]
    return None


def sensor_names(path: str | Path) -> list[str]:
    """What a file offers to :func:`read_opal`'s ``labels``: ``"<label> (<ID>)"`` per sensor,
    or the ID alone for a sensor without a label (for "not found" messages)."""
    import h5py

    p = check_input_file(path)
    with _corrupt_guard(p), _open(p) as f:
        if "Sensors" not in f or not isinstance(f["Sensors"], h5py.Group):
            return []
        out = []
        for sid in sorted(f["Sensors"].keys()):
            lab = _lenient_label(f, sid)
            out.append(f"{lab} ({sid})" if lab else sid)
    return out


def _named_rate(p: Path, f, sid: str, time_us: np.ndarray, notes: list[str]) -> float:
    """``Sample Rate`` when present and valid, else from the Time steps (with a note)."""
    key = f"/Sensors/{sid}/Configuration"
    attrs = f[key].attrs if key in f else {}
    try:
        rate_hz = float(np.asarray(attrs["Sample Rate"]).reshape(-1)[0])
    except (KeyError, TypeError, ValueError, IndexError):
        rate_hz = float("nan")
    if np.isfinite(rate_hz) and rate_hz > 0:
        return rate_hz
    steps = np.diff(time_us.astype(np.int64))
    steps = steps[steps > 0]
    if steps.size == 0:
        raise InputError(f"{p}:/Sensors/{sid}/Time", "no increasing timestamps to give a rate")
    # the mean step without dropouts (APDM's 128 Hz alternates 7812/7813 us steps)
    rate_hz = 1e6 / float(steps[steps < 1.5 * np.median(steps)].mean())
    read_note(notes, f"{p}:{key}:Sample Rate", f"absent or invalid; {rate_hz:.6g} Hz from Time")
    return rate_hz


def _read_named_sensor(
    p: Path, f, sid: str, label: str, has_processed: bool, notes: list, magnetometer: bool = True
) -> OpalSensor:
    """One sensor asked for by name: as :func:`_read_sensor`, with the lenient label (``""``:
    none, the ID stands for it), rate and magnetometer of :func:`read_opal` (``magnetometer``
    False: not read, ``mag_ut`` None)."""
    base = f"/Sensors/{sid}"
    time_us = _read_ds(p, f, f"{base}/Time", None, "time")
    sig = {}
    for name, attr, nc in _SIGNALS:
        if name == "Magnetometer" and not magnetometer:
            sig[attr] = None
        elif name == "Magnetometer" and f"{base}/{name}" not in f:
            read_note(notes, f"{p}:{base}/{name}", "absent (no 9D orientation from this file)")
            sig[attr] = None
        else:
            sig[attr] = _read_ds(p, f, f"{base}/{name}", nc, "float")
    quat = _orientation_checked(p, f, sid, has_processed, time_us, sig)
    rate_hz = _named_rate(p, f, sid, time_us, notes)
    return OpalSensor(sid, label or sid, rate_hz, time_us, quat_wxyz=quat, **sig)


def read_annotations(path: str | Path) -> pd.DataFrame:
    """The ``/Annotations`` table: columns ``time_us`` (int64, us since the Unix epoch),
    ``sensor_id`` (str) and ``annotation`` (str), in file order; empty when absent.

    The external trigger is the annotation ``"Trigger"`` (architecture "Opal HDF5").
    """
    import pandas as pd

    p = check_input_file(path)
    empty = pd.DataFrame(
        {
            "time_us": pd.Series([], dtype=np.int64),
            "sensor_id": pd.Series([], dtype=str),
            "annotation": pd.Series([], dtype=str),
        }
    )
    where = f"{p}:/Annotations"
    with _corrupt_guard(p), _open(p) as f:
        if "Annotations" not in f:
            return empty
        with _corrupt_guard(where):
            arr = np.asarray(f["Annotations"][()])
    names = arr.dtype.names or ()
    for need in ("Time", "Sensor ID", "Annotation"):
        if need not in names:
            raise InputError(where, f"missing field {need!r} (found {', '.join(names) or 'none'})")
    arr = arr.reshape(-1)
    if arr.size == 0:
        return empty
    return pd.DataFrame(
        {
            "time_us": arr["Time"].astype(np.int64),
            "sensor_id": [str(int(v)) for v in arr["Sensor ID"]],
            "annotation": [_text(v) for v in arr["Annotation"]],
        }
    )


def _check_time(t, where: str) -> np.ndarray:
    """A writer's timestamps: (N,) non-negative integers, as uint64 microseconds."""
    t = np.asarray(t)
    if t.ndim != 1 or not (np.issubdtype(t.dtype, np.integer)):
        raise InputError(f"{where}:time_us", f"must be (N,) integers, got {t.dtype} {t.shape}")
    if np.issubdtype(t.dtype, np.signedinteger) and (t < 0).any():
        raise InputError(f"{where}:time_us", "negative timestamps")
    return t.astype(np.uint64)


def _check_sensor(target: Path, label: str, d: dict) -> dict:
    """One sensor dict of :func:`write_opal`, checked and converted (float64 signals)."""
    where = f"{target}:{label}"
    for k in ("sensor_id", "time_us", "acc_m_s2", "gyro_rad_s", "mag_ut", "rate_hz"):
        if k not in d:
            raise InputError(where, f"sensor dict lacks {k!r}")
    sid = str(d["sensor_id"]).strip()
    if not sid or "/" in sid:
        raise InputError(where, f"invalid sensor_id {d['sensor_id']!r}")
    out = {"sensor_id": sid, "time_us": _check_time(d["time_us"], where), "quat_wxyz": None}
    n = out["time_us"].shape[0]
    columns = [(attr, nc) for _name, attr, nc in _SIGNALS]
    if d.get("quat_wxyz") is not None:
        columns.append(("quat_wxyz", 4))
    for attr, nc in columns:
        a = np.asarray(d[attr], dtype=np.float64)
        if a.shape != (n, nc):
            raise InputError(f"{where}:{attr}", f"must have shape ({n}, {nc}), got {a.shape}")
        out[attr] = a
    rate = float(d["rate_hz"])
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"{where}:rate_hz", f"must be > 0, got {rate}")
    out["rate_hz"] = rate
    return out


def _annotation_table(target: Path, annotations) -> np.ndarray:
    """``[(time_us, sensor_id, text)]`` as the /Annotations compound array (text <= 64 bytes)."""
    ann = np.zeros(len(annotations or []), dtype=ANNOTATION_DTYPE)
    for i, a in enumerate(annotations or []):
        try:
            tm, sid, text = a
            ann[i] = (int(tm), int(sid), str(text).encode("utf-8"))
        except (TypeError, ValueError):
            raise InputError(
                f"{target}:annotations", f"entry {i} must be (time_us, sensor_id, text), got {a!r}"
            ) from None
        if len(str(text).encode("utf-8")) > 64:
            raise InputError(f"{target}:annotations", f"entry {i} text longer than 64 bytes")
    return ann


def _write_sensor(f, sid: str, label: str, d: dict) -> None:
    """One sensor's groups: /Sensors/<id>/... and, with an orientation, /Processed/<id>."""
    kw = {"track_times": False}
    g = f["Sensors"].create_group(sid)
    g.create_dataset("Accelerometer", data=d["acc_m_s2"], dtype="<f8", **kw)
    g.create_dataset("Gyroscope", data=d["gyro_rad_s"], dtype="<f8", **kw)
    g.create_dataset("Magnetometer", data=d["mag_ut"], dtype="<f8", **kw)
    g.create_dataset("Time", data=d["time_us"], dtype="<u8", **kw)
    cfg = g.create_group("Configuration")
    cfg.attrs.create("Label 0", np.bytes_(label.encode("utf-8")))
    rate = d["rate_hz"]
    cfg.attrs.create(
        "Sample Rate", np.uint16(rate) if rate == int(rate) and rate < 65536 else np.float64(rate)
    )
    if d["quat_wxyz"] is not None:
        g_p = f["Processed"] if "Processed" in f else f.create_group("Processed")
        g_p.create_group(sid).create_dataset("Orientation", data=d["quat_wxyz"], dtype="<f8", **kw)


def write_opal(
    path: str | Path,
    sensors: dict[str, dict],
    annotations: list[tuple[int, int | str, str]] | None = None,
) -> Path:
    """Write an APDM Opal v5 HDF5 file (layout in the module docstring).

    ``sensors``: {label -> dict(sensor_id, time_us (N,) uint64 us, acc_m_s2 (N,3),
    gyro_rad_s (N,3), mag_ut (N,3), quat_wxyz (N,4) scalar-first sensor -> Earth or None
    (then no /Processed entry), rate_hz)}. ``annotations``: [(time_us, sensor_id, text)].
    Timestamps are written as given (faults are not repaired). Deterministic: the same
    input gives byte-identical files (no HDF5 object timestamps, sorted groups, fixed
    attribute order, libver fixed to ``LIBVER``). Atomic. Returns the path.
    """
    import h5py

    target = Path(path)
    if not sensors:
        raise InputError(target, "no sensors to write")
    checked = {str(lab): _check_sensor(target, str(lab), d) for lab, d in sensors.items()}
    by_id: dict[str, str] = {}
    for lab, d in checked.items():
        if d["sensor_id"] in by_id:
            raise InputError(
                target, f"sensor_id {d['sensor_id']} used by {by_id[d['sensor_id']]!r} and {lab!r}"
            )
        by_id[d["sensor_id"]] = lab
    ann = _annotation_table(target, annotations)
    ids = sorted(by_id)
    with (
        atomic_path(target) as tmp,
        h5py.File(str(tmp), "w", libver=LIBVER, track_order=False) as f,
    ):
        f.attrs.create("FileFormatVersion", np.int32(5))
        f.attrs.create(
            "CaseIdList", np.array([s.encode() for s in ids], dtype=f"S{max(len(s) for s in ids)}")
        )
        f.create_group("Sensors")
        for sid in ids:
            _write_sensor(f, sid, by_id[sid], checked[by_id[sid]])
        f.create_dataset("Annotations", data=ann, dtype=ANNOTATION_DTYPE, track_times=False)
    return target


class OpalPieces:
    """Two (or more) sensors of one Opal file, read in pieces of samples (a day-long
    recording in bounded memory; :func:`open_opal_pieces`).

    ``n_samples`` the fewest timestamps of the sensors (:meth:`check`: every dataset read is
    there, of that length), ``rate_hz`` the first sensor's ``Sample
    Rate`` (else from its first Time steps), ``info`` name -> (sensor ID, label), ``t0_us``
    the time origin (the earliest first timestamp, as :func:`analysis.io.imu.read_imu` has
    it). :meth:`piece` reads samples ``[i0, i1)`` of each sensor asked for as an
    :class:`~analysis.core.sensors.imu.ImuSeries` (orientation, gyroscope, accelerometer;
    the magnetometer is not read: the onboard orientation does not use it), each dataset
    sliced by h5py so that only the piece is in memory; the signals are read in the file's
    dtype (an Opal's float32) and widened piece by piece."""

    def __init__(self, p: Path, f, sids: dict[str, str], labels: dict[str, str], notes: list):
        self.path, self._f, self._sids = p, f, sids
        self.info = {n: (sid, labels[sid] or sid) for n, sid in sids.items()}
        first = next(iter(sids.values()))
        lens = {}
        for sid in sids.values():
            base = f"/Sensors/{sid}"
            keys = [f"{base}/Time", f"{base}/Gyroscope", f"/Processed/{sid}/Orientation"]
            if f"{base}/Accelerometer" in f:
                keys.append(f"{base}/Accelerometer")
            for key in keys:
                lens[key] = int(f[key].shape[0]) if key in f else None
        self._lens = lens
        times = [v for k, v in lens.items() if k.endswith("/Time") and v is not None]
        self.n_samples = min(times) if len(times) == len(sids) else 0
        t0 = [int(f[f"/Sensors/{sid}/Time"][0]) for sid in sids.values() if self.n_samples]
        self.t0_us = min(t0) if t0 else 0
        self.rate_hz = float("nan")
        if self.n_samples > 1:
            probe = np.asarray(f[f"/Sensors/{first}/Time"][: min(self.n_samples, 4096)])
            with contextlib.suppress(InputError, TypeError, ValueError):  # read whole: said there
                self.rate_hz = _named_rate(p, f, first, probe.astype(np.uint64), notes)
        self._acc = {n: f"/Sensors/{sid}/Accelerometer" in f for n, sid in sids.items()}

    def check(self) -> None:
        """InputError naming a missing dataset, or the shortest one unless every dataset read
        has ``n_samples`` (pieces pair the sensors sample by sample)."""
        for key, n in self._lens.items():
            if n is None:
                raise InputError(f"{self.path}:{key}", "missing dataset")
        key = min(self._lens, key=self._lens.get)
        if self._lens[key] != max(self._lens.values()):
            raise InputError(
                f"{self.path}:{key}",
                f"has {self._lens[key]} samples but another dataset {max(self._lens.values())}",
            )

    def _slice(self, key: str, i0: int, i1: int, ncols: int | None) -> np.ndarray:
        where = f"{self.path}:{key}"
        try:
            arr = np.asarray(self._f[key][i0:i1])
        except (OSError, RuntimeError, ValueError) as exc:
            raise InputError(
                where, f"unreadable (truncated or corrupt file: {' '.join(str(exc).split())[:80]})"
            ) from None
        if ncols is not None and (arr.ndim != 2 or arr.shape[1] != ncols):
            raise InputError(where, f"must have shape (N, {ncols}), found {arr.shape}")
        if ncols is None:
            return _as_kind(arr, "time", where)
        if not np.issubdtype(arr.dtype, np.number):
            raise InputError(where, f"must be numeric, found dtype {arr.dtype}")
        return arr

    def piece(self, i0: int, i1: int) -> dict[str, ImuSeries]:
        """Samples ``[i0, i1)`` of each sensor, times in s since :attr:`t0_us`."""
        out = {}
        for n, sid in self._sids.items():
            base = f"/Sensors/{sid}"
            t_us = self._slice(f"{base}/Time", i0, i1, None).astype(np.int64)
            out[n] = ImuSeries(
                (t_us - self.t0_us) / 1e6,
                self._slice(f"/Processed/{sid}/Orientation", i0, i1, 4),
                self._slice(f"{base}/Gyroscope", i0, i1, 3),
                self._slice(f"{base}/Accelerometer", i0, i1, 3) if self._acc[n] else None,
            )
        return out


@contextmanager
def open_opal_pieces(path: str | Path, labels, *, notes: list[str] | None = None):
    """The sensors ``labels`` of an Opal v5 file as an :class:`OpalPieces` (names resolved as
    :func:`read_opal` resolves them; a name the file lacks is a one-line InputError listing
    what it has), the file open while the context lasts."""
    import h5py

    p = check_input_file(path)
    notes = [] if notes is None else notes
    with _corrupt_guard(p), _open(p) as f:
        if "Sensors" not in f or not isinstance(f["Sensors"], h5py.Group):
            raise InputError(f"{p}:/Sensors", _no_sensors_group(f))
        known = {sid: _lenient_label(f, sid) for sid in sorted(f["Sensors"].keys())}
        sids = {}
        for name in dict.fromkeys(str(x) for x in labels):
            sid = _resolve(p, known, name)
            if sid is None:
                raise InputError(
                    f"{p}:{name}", f"sensor not found; available: {', '.join(sensor_names(p))}"
                )
            sids[name] = sid
        yield OpalPieces(p, f, sids, known, notes)


def validate_timestamps(
    time_us: np.ndarray, rate_hz: float, where: str, rate_tolerance: float = RATE_TOLERANCE
) -> list[tuple[int, int]]:
    """Check one sensor's timestamps; return its dropouts.

    ``time_us`` (N,) integer microseconds; ``rate_hz`` the declared "Sample Rate".
    Raises :class:`InputError` at ``where`` when timestamps go backwards, repeat, or when
    the median step disagrees with 1/rate_hz by more than ``rate_tolerance`` (relative,
    default 1 %). Returns the gaps longer than 1.5 nominal sample periods as
    ``[(start_us, end_us), ...]``: the last sample before and the first sample after each
    gap (paper section 3.2: incomplete IMU data).
    """
    t = np.asarray(time_us)
    if t.ndim != 1:
        raise InputError(where, f"timestamps must be 1-D, got shape {t.shape}")
    if t.size < 2:
        raise InputError(where, f"need at least 2 timestamps, got {t.size}")
    t = t.astype(np.int64)
    dt = np.diff(t)
    if (dt < 0).any():
        i = int(np.argmax(dt < 0))
        raise InputError(
            where, f"timestamps go backwards at sample {i + 1} ({t[i]} -> {t[i + 1]} us)"
        )
    if (dt == 0).any():
        i = int(np.argmax(dt == 0))
        raise InputError(where, f"duplicated timestamp {t[i]} us at sample {i + 1}")
    period_us = 1e6 / float(rate_hz)
    med = float(np.median(dt))
    if abs(med / period_us - 1.0) > rate_tolerance:
        raise InputError(
            where,
            f"Sample Rate {rate_hz:g} Hz disagrees with the timestamps (median step {med:g} us = "
            f"{1e6 / med:.4g} Hz; tolerance {100 * rate_tolerance:g} %)",
        )
    gap = np.nonzero(dt > 1.5 * period_us)[0]
    return [(int(t[i]), int(t[i + 1])) for i in gap]
