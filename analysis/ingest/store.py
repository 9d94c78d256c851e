"""The ingest stage's tidy per-trial record and its HDF5 file (``build/ingest/<S>/<S>_TUG<tt>.h5``).

:class:`IngestedTrial` holds what the later stages need: filtered, gap-filled markers on the
Vicon clock inside the trial bounds, the IMU samples on the same clock, the synchronisation and
the exclusion reason. :func:`write_ingested` writes it with deterministic bytes;
:func:`read_ingested` reads it back (one-line :class:`~analysis.errors.InputError` if the file
is malformed). The layout is in ``docs/architecture.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from analysis.core.kinematics.filtering import GAP_COLUMNS
from analysis.errors import InputError
from analysis.files import atomic_path, check_input_file

__all__ = ["IngestedTrial", "write_ingested", "read_ingested"]


@dataclass
class IngestedTrial:
    """Tidy result of one trial's ingest (paper sections 3.2-3.3).

    time_s : (N,) Vicon clock (C3D first frame = 0), the frames inside [start_s, end_s]
        (all frames when the bounds failed).
    labels : marker labels; markers_mm : (N, M, 3) filtered, gap-filled, NaN where unfilled.
    imu : {"thigh"|"shank": {"time_s" (Vicon clock), "quat_wxyz", "gyro_rad_s", "acc_m_s2",
        "mag_ut"}}; samples from the last one at/before start_s to the first at/after end_s; a
        signal the IMU file does not have (e.g. no onboard orientation in a C3D file's analog
        channels) is absent from the dict. Empty when the IMU data are missing or unusable.
    start_s, end_s : trial bounds (s, Vicon clock; NaN when they failed).
    sync_method : "trigger", "xcorr", "acq_time" (BIDS-Motion), "same file" (the IMU channels of the trial's own C3D,
        on its clock) or "none"; lag_s : offset with ``t_vicon = t_imu_s - lag_s``, ``t_imu_s``
        the IMU clock (s since the Unix epoch for an Opal file, the reader's clock otherwise;
        :mod:`analysis.ingest.recording`; NaN when unknown); sync_quality : peak pooled
        correlation of the xcorr estimate (NaN when not computed).
    sync_check_s : the lag used minus the xcorr offset (s) for "trigger" and "same file",
        else NaN.
    included : True when the trial passes every check; reason : first failing check or "".
    gaps : gap table (:data:`analysis.core.kinematics.filtering.GAP_COLUMNS`) of the whole recording.
    diagnostics : the detectors' figures (deg, rad/s) for the inventory.
    """

    subject: str
    trial: int
    time_s: np.ndarray
    labels: list[str]
    markers_mm: np.ndarray
    imu: dict = field(default_factory=dict)
    start_s: float = np.nan
    end_s: float = np.nan
    sync_method: str = "none"
    lag_s: float = np.nan
    sync_quality: float = np.nan
    sync_check_s: float = np.nan
    included: bool = False
    reason: str = ""
    marker_rate_hz: float = 100.0
    gaps: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=GAP_COLUMNS))
    diagnostics: dict = field(default_factory=dict)


def write_ingested(path: str | Path, trial: IngestedTrial) -> Path:
    """Write the tidy per-trial HDF5 file (build/ingest/<S>/<S>_TUG06.h5), deterministic bytes.

    Layout: ``/time_s`` (N,), ``/markers`` (N, M, 3) mm with ``/marker_labels`` (M,) strings,
    ``/imu/thigh`` and ``/imu/shank`` groups with ``time_s`` (Vicon clock), ``quat_wxyz``,
    ``gyro_rad_s``, ``acc_m_s2``, ``mag_ut`` (a signal the IMU file lacks has no dataset);
    ``/gaps/<column>``; root attrs ``subject``,
    ``trial``, ``start_s``, ``end_s``, ``sync_method``, ``lag_s`` (``t_vicon = t_imu_s -
    lag_s``), ``sync_quality``, ``sync_check_s``, ``included``, ``reason``, ``marker_rate_hz``.
    Written to a temporary name then renamed (atomic).
    """
    path = Path(path)
    kw = {"track_times": False}
    with atomic_path(path) as tmp, h5py.File(tmp, "w", track_order=False) as f:
        f.create_dataset("time_s", data=np.asarray(trial.time_s, np.float64), **kw)
        f.create_dataset("markers", data=np.asarray(trial.markers_mm, np.float64), **kw)
        f.create_dataset(
            "marker_labels",
            data=np.array(trial.labels, dtype=object),
            dtype=h5py.string_dtype(),
            **kw,
        )
        gi = f.create_group("imu")
        for seg in sorted(trial.imu):
            g = gi.create_group(seg)
            for k in ("time_s", "quat_wxyz", "gyro_rad_s", "acc_m_s2", "mag_ut"):
                if trial.imu[seg].get(k) is not None:  # a signal the file lacks: no dataset
                    g.create_dataset(k, data=np.asarray(trial.imu[seg][k], np.float64), **kw)
        _write_gaps(f.create_group("gaps"), trial.gaps)
        for key, cast in _ATTRS:
            f.attrs[key] = cast(getattr(trial, key))
    return path


#: root attributes of the ingest file and their types
_ATTRS = (
    ("subject", str),
    ("trial", int),
    ("start_s", float),
    ("end_s", float),
    ("sync_method", str),
    ("lag_s", float),
    ("sync_quality", float),
    ("sync_check_s", float),
    ("included", bool),
    ("reason", str),
    ("marker_rate_hz", float),
)


def _write_gaps(group, gaps: pd.DataFrame) -> None:
    """The gap table (:data:`analysis.core.kinematics.filtering.GAP_COLUMNS`), one dataset per column."""
    kw = {"track_times": False}
    for c in GAP_COLUMNS:
        col = gaps[c].to_numpy() if c in gaps else np.array([])
        if c in ("label", "note"):
            data = np.array([str(x) for x in col], dtype=object)
            group.create_dataset(c, data=data, dtype=h5py.string_dtype(), **kw)
        elif c == "filled":
            group.create_dataset(c, data=col.astype(bool), **kw)
        elif c in ("start_frame", "length_frames"):
            group.create_dataset(c, data=col.astype(np.int64), **kw)
        else:
            group.create_dataset(c, data=col.astype(np.float64), **kw)


def read_ingested(path: str | Path) -> IngestedTrial:
    """Read a file written by :func:`write_ingested`; InputError naming the file if malformed."""

    p = check_input_file(path)
    try:
        with h5py.File(p, "r") as f:
            a = f.attrs
            imu = {seg: {k: f["imu"][seg][k][()] for k in f["imu"][seg]} for seg in f["imu"]}
            g = f["gaps"]
            gaps = pd.DataFrame({c: g[c][()] for c in GAP_COLUMNS}, columns=GAP_COLUMNS)
            for c in ("label", "note"):
                gaps[c] = [x.decode() if isinstance(x, bytes) else str(x) for x in gaps[c]]
            return IngestedTrial(
                subject=str(a["subject"]),
                trial=int(a["trial"]),
                time_s=f["time_s"][()],
                labels=[
                    x.decode() if isinstance(x, bytes) else str(x) for x in f["marker_labels"][()]
                ],
                markers_mm=f["markers"][()],
                imu=imu,
                start_s=float(a["start_s"]),
                end_s=float(a["end_s"]),
                sync_method=str(a["sync_method"]),
                lag_s=float(a["lag_s"]),
                sync_quality=float(a["sync_quality"]),
                sync_check_s=float(a["sync_check_s"]),
                included=bool(a["included"]),
                reason=str(a["reason"]),
                marker_rate_hz=float(a["marker_rate_hz"]),
                gaps=gaps,
            )
    except (OSError, KeyError) as e:
        raise InputError(p, f"not a valid ingest file: {e}") from None
