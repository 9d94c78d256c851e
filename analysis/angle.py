"""The method on files: knee flexion from a marker file or an IMU recording (sections 2, 3.3).

What the command line (:mod:`analysis.cli`) does with a user's files, as functions, so that a
script or a notebook gets the same numbers without the command line:

* :func:`angle_from_markers` / :func:`angle_from_marker_data` - simulated IMUs from two marker
  triads of a C3D/TRC file (section 3.3) after the ingest's preparation (short gaps filled, the
  paper's 30 Hz zero-phase low-pass);
* :func:`angle_from_imu` (one file of any IMU format :mod:`analysis.io.imu` reads),
  :func:`angle_from_imu_files` (one Xsens export per sensor), :func:`angle_from_imu_folder`
  (an OpenSense folder), all through :func:`angle_from_recording` and
  :func:`angle_from_sensors` - two measured IMUs;
* :func:`angle_from_motion` - a BIDS-Motion recording, markers or IMUs (docs/bids.md), and
  :func:`write_bids_derivative` - the result as a BIDS derivative;

both through the one estimation path (:mod:`analysis.core.estimate`) with one
:class:`~analysis.core.options.MethodOptions`, and :func:`write_outputs` - the CSV
(``time_s,flexion_deg``, one row per input sample, empty where it cannot be computed) and its
JSON sidecar (the axis in both IMU frames, its quality, every sign rule's verdict and the
deciding one, the motion classes of the recording with their timeline, the datum with its
evidence and uncertainty, the sample rate, the inputs and their sha256, the reading notes). A standing recording for the ``static`` datum is given as
``options.static`` = its path: it is read with the same labels, the same way as the trial.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from analysis import __version__
from analysis.core.daylong import LONG_RECORDING_S, flexion_from_pieces
from analysis.core.estimate import DEFAULT_OPTIONS, flexion_from_imus, flexion_from_triads
from analysis.core.flexion import FlexionResult
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ
from analysis.core.options import MethodOptions, StaticRecording, field_name
from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.io.imu import (
    ImuRecording,
    detect_imu_format,
    read_imu,
    read_imu_files,
    read_imu_folder,
    require_signals,
)
from analysis.io.knee_table import PARQUET_SUFFIXES, write_knee_csv, write_knee_parquet
from analysis.io.opal import open_opal_pieces

if TYPE_CHECKING:
    from analysis.io.bids import MotionRecording
    from analysis.io.markers import MarkerData

# The marker, BIDS and .mot modules (and pandas and ezc3d behind them) are imported by the
# functions that use them, not here: the command on an IMU file does not pay for them at
# start-up (README Speed).

__all__ = [
    "prepared_triads",
    "shared_markers",
    "angle_from_markers",
    "angle_from_marker_data",
    "angle_from_imu",
    "angle_from_long_opal",
    "angle_from_imu_files",
    "angle_from_imu_folder",
    "angle_from_recording",
    "angle_from_sensors",
    "angle_from_motion",
    "knee_side",
    "method_sidecar",
    "write_bids_derivative",
    "write_outputs",
    "MAX_GAP_FILL_S",
]

#: gaps up to this long are filled before filtering (the ingest's 10 frames at 100 Hz)
MAX_GAP_FILL_S = 0.1


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def prepared_triads(
    md: MarkerData, thigh: Sequence[str], shank: Sequence[str], lowpass_hz: float
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The two triads' (N, 3) trajectories after the ingest's preparation (short gaps filled,
    zero-phase low-pass, :func:`analysis.ingest.trial.ingest_markers`; ``lowpass_hz=0`` skips
    both); InputError naming ``source:label`` for a missing marker."""
    from analysis.ingest.trial import ingest_markers

    pts = md.points_mm
    if lowpass_hz > 0:
        gap_frames = int(round(MAX_GAP_FILL_S * md.rate_hz))
        pts, _ = ingest_markers(md, {"lowpass_hz": lowpass_hz, "gap_fill_max_frames": gap_frames})
    # exact label, else ignoring surrounding spaces, else a unique "<prefix>:<label>"
    # (MarkerData.resolve_label); a marker twice in one triad is an error, a marker in both
    # triads is allowed (shared_markers)
    names = md.resolve_labels(list(thigh)) + md.resolve_labels(list(shank))
    cols = [md.labels.index(lab) for lab in names]
    return [pts[:, i, :] for i in cols[:3]], [pts[:, i, :] for i in cols[3:]]


def shared_markers(md: MarkerData, thigh: Sequence[str], shank: Sequence[str]) -> list[str]:
    """The file's labels of the markers that are in both triads (e.g. a knee marker used for
    both segments, as marker sets without clusters invite), in the thigh triad's order."""
    on_shank = set(md.resolve_labels(list(shank)))
    return [lab for lab in md.resolve_labels(list(thigh)) if lab in on_shank]


def _shared_warning(shared: list[str]) -> str:
    names = ", ".join(repr(s) for s in shared)
    return (
        f"marker {names} is in both triads: it cannot be rigid with both segments, so one "
        "virtual IMU turns partly with the other segment and the angle is approximate "
        "(README, The command-line tool)"
    )


def angle_from_marker_data(
    md: MarkerData,
    thigh: Sequence[str],
    shank: Sequence[str],
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    lowpass_hz: float = PAPER_LOWPASS_HZ,
    source: str = "<markers>",
    static_md: MarkerData | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from two marker triads of a read marker file (section 3.3 simulated IMU).

    The markers get the ingest's preparation first (short gaps filled, the paper's 30 Hz
    zero-phase low-pass, :func:`analysis.ingest.trial.ingest_markers`; ``lowpass_hz=0`` skips
    both), then :func:`analysis.core.estimate.flexion_from_triads` - the stages' function -
    with ``options`` (``static_md``: a standing recording with the same labels, prepared the
    same way, for the static datum). Returns ``(time_s (N,), FlexionResult, info dict)``;
    raises InputError (unknown label, too few usable frames, bad datum option) or AxisError
    (axis undefined).
    """
    tri_t, tri_s = prepared_triads(md, thigh, shank, lowpass_hz)
    standing = None
    if static_md is not None:
        st_t, st_s = prepared_triads(static_md, thigh, shank, lowpass_hz)
        where = str(options.static_path or static_md.source)
        standing = StaticRecording(st_t, st_s, static_md.rate_hz, where)
    start = float(getattr(md, "start_time_s", 0.0))
    est = flexion_from_triads(
        tri_t,
        tri_s,
        float(md.rate_hz),
        options,
        where=source,
        start_time_s=start,
        standing=standing,
    )
    time_s = start + np.arange(md.n_frames) / float(md.rate_hz)
    info = {
        "kind": "markers",
        "file": source,
        "labels": {"thigh": list(thigh), "shank": list(shank)},
        "rate_hz": float(md.rate_hz),
        "n_frames": int(md.n_frames),
        "n_usable_frames": est.n_usable,
        "lowpass_hz": float(lowpass_hz),
        "geometry": _geometry_info(est.geometry, "mm"),
        "datum": _datum_info(est),
        "method_options": {"axis": est.axis_method, "axis_quality": est.axis_quality},
    }
    shared = shared_markers(md, thigh, shank)
    if shared:
        info["method_options"]["warnings"] = [_shared_warning(shared)]
    return time_s, est.result, info


def angle_from_markers(
    path: str | Path,
    thigh: Sequence[str],
    shank: Sequence[str],
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    lowpass_hz: float = PAPER_LOWPASS_HZ,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from two marker triads in a C3D/TRC file: :func:`angle_from_marker_data`
    on :func:`analysis.io.markers.read_markers` (also for the standing recording, when
    ``options.static`` is a path); ``info`` also carries the files' sha256 and reading notes."""
    from analysis.io.markers import read_markers

    path = Path(path)
    md = read_markers(path)
    static_path = options.static_path
    static_md = None if static_path is None else read_markers(static_path)
    time_s, res, info = angle_from_marker_data(
        md, thigh, shank, options, lowpass_hz=lowpass_hz, source=str(path), static_md=static_md
    )
    info["sha256"] = _sha256(path)
    # legal but unusual files read by a documented rule (analysis.io: MarkerData.notes)
    info["reading_notes"] = list(md.notes) + ([] if static_md is None else list(static_md.notes))
    if static_path is not None:
        info["datum"]["static_sha256"] = _sha256(static_path)
    return time_s, res, info


def _geometry_info(geom, unit: str) -> dict:
    if geom is None:
        return {"source": "none (no accelerometers: the gait rules decide the sign)"}
    return {
        "source": geom.source,
        "u_A": geom.u_a.tolist(),
        "u_B": geom.u_b.tolist(),
        "unit": unit,
        "residual_rms": geom.residual_rms,
    }


def _datum_info(est) -> dict:
    """The sidecar's datum record: the datum applied (value, rule, evidence, one-sigma) and
    the value of every datum computed."""
    d = est.datum.as_dict()
    d["all_datums_deg"] = {
        k: (float(v.value_deg) if np.isfinite(v.value_deg) else None) for k, v in est.datums.items()
    }
    return d


def _pick(sensors: Mapping[str, ImuSeries], names: tuple[str, str], source: str):
    """The thigh and shank series of a mapping name -> :class:`ImuSeries`; one-line
    InputError (``source:name``) listing what the mapping has."""
    for name in names:
        if name not in sensors:
            raise InputError(
                f"{source}:{name}", f"sensor label not found; available: {', '.join(sensors)}"
            )
    return sensors[names[0]], sensors[names[1]]


def angle_from_sensors(
    sensors: Mapping[str, ImuSeries],
    thigh: str,
    shank: str,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    source: str = "<imu>",
    static_sensors: Mapping[str, ImuSeries] | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from two of a recording's sensors (section 3.3 "IMU").

    ``sensors`` maps sensor names to :class:`~analysis.core.sensors.imu.ImuSeries` on one clock (what
    the IMU readers of :mod:`analysis.io` return); ``thigh`` / ``shank`` name the two. They go
    through :func:`analysis.core.estimate.flexion_from_imus` - the stages' function, whose
    :func:`~analysis.core.estimate.pair_imu_clocks` pairs their clocks - with ``options``;
    ``time_s`` starts at 0 at the first paired sample. ``static_sensors``: a standing
    recording of the same names, for the static datum. Only ``orientation="onboard"`` needs
    the file's orientation.
    """
    a, b = _pick(sensors, (thigh, shank), source)
    standing = None
    if static_sensors is not None:
        where = str(options.static_path or "static")
        sa, sb = _pick(static_sensors, (thigh, shank), where)
        standing = StaticRecording(sa, sb, where=where)
    for name, s in ((thigh, a), (shank, b)):
        if options.orientation == "onboard" and s.quat_wxyz is None:
            raise InputError(f"{source}:{name}", "no onboard orientation for this sensor")
    est = flexion_from_imus(a, b, options, where=source, standing=standing)
    info = {
        "kind": "imu",
        "file": source,
        "labels": {"thigh": thigh, "shank": shank},
        "rate_hz": est.rate_hz,
        "n_frames": int(est.time_s.size),
        "geometry": _geometry_info(est.geometry, "m"),
        "datum": _datum_info(est),
        "method_options": {
            "orientation": est.orientation,
            "orientation_info": est.orientation_info,
            "axis": est.axis_method,
            "axis_quality": est.axis_quality,
            "warnings": list(est.warnings),
        },
    }
    return est.time_s - est.time_s[0], est.result, info


#: what each orientation source needs of a sensor (:func:`analysis.io.imu.require_signals`)
_NEEDS = {
    "onboard": {"orientation": True, "gyro": True},
    "vqf-offline": {"gyro": True, "acc": True, "mag": True},
    "vqf6d-heading": {"gyro": True, "acc": True},
}


def _needs_magnetometer(options: MethodOptions) -> bool:
    """Whether ``options.orientation`` uses the magnetometers (:data:`_NEEDS`)."""
    return _NEEDS[options.orientation].get("mag", False)


def angle_from_recording(
    rec: ImuRecording,
    thigh: str,
    shank: str,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    source: str,
    static: ImuRecording | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from two sensors of a read IMU recording (:class:`analysis.io.imu.
    ImuRecording`, any format): the signals ``options.orientation`` needs are checked
    (:func:`analysis.io.imu.require_signals`: one line naming the file, the sensor and what it
    lacks), then :func:`angle_from_sensors`. ``static``: a standing recording read the same
    way (same names). ``info`` also carries the sensors' IDs, labels, formats and files, the
    files' sha256 and the reading notes."""
    why = f"{field_name('orientation')} {options.orientation!r}"
    for name in (thigh, shank):
        require_signals(rec, name, why=why, **_NEEDS[options.orientation])
    a, b = rec.info[thigh], rec.info[shank]
    if (a.sensor_id, a.path) == (b.sensor_id, b.path):  # one name twice, or label and ID
        why = (
            "requested twice"
            if thigh == shank
            else f"and {shank!r} name one sensor ({a.sensor_id})"
        )
        raise InputError("--thigh/--shank", f"sensor {thigh!r} {why}")
    time_s, res, info = angle_from_sensors(
        rec.sensors,
        thigh,
        shank,
        options,
        source=source,
        static_sensors=None if static is None else static.sensors,
    )
    info["format"] = rec.format
    info["clock"] = rec.clock
    info["sensors"] = {
        seg: {"id": i.sensor_id, "label": i.label, "format": i.format, "file": i.path}
        for seg, i in (("thigh", a), ("shank", b))
    }
    files = list(dict.fromkeys([a.path, b.path]))
    info["sha256"] = (
        _sha256(Path(files[0])) if len(files) == 1 else {f: _sha256(Path(f)) for f in files}
    )
    info["reading_notes"] = list(rec.notes) + ([] if static is None else list(static.notes))
    if static is not None:
        sfiles = list(dict.fromkeys(i.path for i in static.info.values()))
        info["datum"]["static_sha256"] = (
            _sha256(Path(sfiles[0])) if len(sfiles) == 1 else {f: _sha256(Path(f)) for f in sfiles}
        )
    return time_s, res, info


def angle_from_imu(
    path: str | Path,
    thigh: str,
    shank: str,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    columns: str | Path | None = None,
    rate_hz: float | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from two sensors of one IMU file of any format that
    :func:`analysis.io.imu.read_imu` reads (APDM Opal HDF5 or CSV, an Xsens export, OpenSim
    ``.sto`` tables, a C3D file's analog IMU channels, a plain table with the column map
    ``columns``); ``thigh``/``shank`` name the sensors (label, ID, case-insensitive label,
    alias). The standing recording of ``options.static`` (a path) is read the same way.
    :func:`angle_from_recording` does the rest."""
    if columns is None and rate_hz is None and options.orientation == "onboard":
        day = angle_from_long_opal(path, thigh, shank, options)
        if day is not None:
            return day
    # a magnetometer is read only for the orientation option that uses it (an hour of two
    # Opal sensors: 22 MB less to read and hold; README Speed)
    kw = {"columns": columns, "rate_hz": rate_hz, "magnetometer": _needs_magnetometer(options)}
    rec = read_imu(path, [thigh, shank], **kw)
    static = None
    if options.static_path is not None:
        static = read_imu(options.static_path, [thigh, shank], **kw)
    return angle_from_recording(rec, thigh, shank, options, source=str(path), static=static)


class _Pair:
    """Two named sensors of an :class:`analysis.io.opal.OpalPieces` as the source of
    :func:`analysis.core.daylong.flexion_from_pieces` (``piece -> (thigh, shank)``)."""

    def __init__(self, pieces, thigh: str, shank: str):
        self._p, self._names = pieces, (thigh, shank)
        self.n_samples, self.rate_hz = pieces.n_samples, pieces.rate_hz

    def piece(self, i0: int, i1: int):
        d = self._p.piece(i0, i1)
        return d[self._names[0]], d[self._names[1]]


def angle_from_long_opal(
    path: str | Path, thigh: str, shank: str, options: MethodOptions = DEFAULT_OPTIONS
) -> tuple[np.ndarray, FlexionResult, dict] | None:
    """Knee flexion of an Opal file longer than :data:`analysis.core.daylong.LONG_RECORDING_S`
    (sections 2, 3.3 on a day-long recording), read in pieces in bounded memory
    (:func:`analysis.core.daylong.flexion_from_pieces`: the method on the informative windows,
    then every sample's angle and motion class); None for another file (not an Opal HDF5
    file, or a shorter recording: :func:`angle_from_imu` reads it whole). ``info`` as
    :func:`angle_from_recording`'s, with ``motion`` the day's timeline summary and
    ``long_recording`` the windows analysed and the rule that chose them."""
    p = Path(path)
    try:
        if detect_imu_format(p) != "apdm-h5":
            return None
    except InputError:
        return None
    notes: list[str] = []
    with open_opal_pieces(p, [thigh, shank], notes=notes) as pieces:
        if not pieces.n_samples > LONG_RECORDING_S * pieces.rate_hz:
            return None  # also a file without timestamps or rate: read whole, said there
        pieces.check()
        (ida, laba), (idb, labb) = pieces.info[thigh], pieces.info[shank]
        if ida == idb:
            why = "requested twice" if thigh == shank else f"and {shank!r} name one sensor ({ida})"
            raise InputError("--thigh/--shank", f"sensor {thigh!r} {why}")
        static, standing = None, None
        if options.static_path is not None:
            static = read_imu(
                options.static_path, [thigh, shank], magnetometer=_needs_magnetometer(options)
            )
            sa, sb = _pick(static.sensors, (thigh, shank), str(options.static_path))
            standing = StaticRecording(sa, sb, where=str(options.static_path))
        day = flexion_from_pieces(
            _Pair(pieces, thigh, shank), options, where=str(p), standing=standing
        )
        t0_us = pieces.t0_us
    ex = day.excerpt
    t0 = float(day.time_s[0])
    info = {
        "kind": "imu",
        "file": str(p),
        "labels": {"thigh": thigh, "shank": shank},
        "rate_hz": day.rate_hz,
        "n_frames": int(day.time_s.size),
        "geometry": _geometry_info(ex.geometry, "m"),
        "datum": _datum_info(ex),
        "method_options": {
            "orientation": ex.orientation,
            "orientation_info": ex.orientation_info,
            "axis": ex.axis_method,
            "axis_quality": ex.axis_quality,
            "warnings": list(ex.warnings),
        },
        "format": "apdm-h5",
        "clock": f"Opal Time, s since {t0_us} us after the Unix epoch",
        "sensors": {
            "thigh": {"id": ida, "label": laba, "format": "apdm-h5", "file": str(p)},
            "shank": {"id": idb, "label": labb, "format": "apdm-h5", "file": str(p)},
        },
        "sha256": _sha256(p),
        "reading_notes": notes + ([] if static is None else list(static.notes)),
        "motion": day.summary,
        "long_recording": {
            **day.selection,
            "windows_s": [[round(a - t0, 3), round(b - t0, 3)] for a, b in day.windows],
            "motion_of_windows": ex.result.motion.as_dict()["seconds"],
        },
    }
    if static is not None:
        sfiles = list(dict.fromkeys(i.path for i in static.info.values()))
        info["datum"]["static_sha256"] = (
            _sha256(Path(sfiles[0])) if len(sfiles) == 1 else {f: _sha256(Path(f)) for f in sfiles}
        )
    return day.time_s - t0, day.result, info


def angle_from_imu_files(
    thigh_path: str | Path,
    shank_path: str | Path,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    static_paths: tuple[str | Path, str | Path] | None = None,
    rate_hz: float | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from one Xsens export per sensor (:func:`analysis.io.imu.read_imu_files`:
    the two clocks paired by PacketCounter, else SampleTimeFine, else UTC, else by row);
    ``static_paths``: the standing recording's two files, for ``datum="static"``."""
    rec = read_imu_files({"thigh": thigh_path, "shank": shank_path}, rate_hz=rate_hz)
    static = None
    if static_paths is not None:
        static = read_imu_files(
            {"thigh": static_paths[0], "shank": static_paths[1]}, rate_hz=rate_hz
        )
    return angle_from_recording(
        rec, "thigh", "shank", options, source=f"{thigh_path},{shank_path}", static=static
    )


def angle_from_imu_folder(
    folder: str | Path,
    trial_prefix: str | None,
    mappings: str | Path,
    thigh: str,
    shank: str,
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    static_prefix: str | None = None,
    rate_hz: float | None = None,
) -> tuple[np.ndarray, FlexionResult, dict]:
    """Knee flexion from an OpenSense folder of Xsens exports (``<folder>/<trial_prefix><ID>.txt``
    named by ``myIMUMappings.xml``, :func:`analysis.io.imu.read_imu_folder`); ``thigh`` /
    ``shank`` by the mapping's body names (``femur_r``), their IDs or ``femur_r_imu``;
    ``static_prefix``: the standing trial's prefix in the same folder."""
    rec = read_imu_folder(folder, trial_prefix, mappings, [thigh, shank], rate_hz=rate_hz)
    static = None
    if static_prefix is not None:
        static = read_imu_folder(folder, static_prefix, mappings, [thigh, shank], rate_hz=rate_hz)
    src = f"{folder}/{trial_prefix or ''}"
    return angle_from_recording(rec, thigh, shank, options, source=src, static=static)


def angle_from_motion(
    path: str | Path,
    thigh: str | Sequence[str],
    shank: str | Sequence[str],
    options: MethodOptions = DEFAULT_OPTIONS,
    *,
    lowpass_hz: float = PAPER_LOWPASS_HZ,
) -> tuple[np.ndarray, FlexionResult, dict, MotionRecording]:
    """Knee flexion from one BIDS-Motion recording (``*_motion.tsv`` with its siblings,
    :func:`analysis.io.bids.read_motion`), on either path: ``thigh``/``shank`` as three marker
    labels each (tracked points of ``POS`` channels, :func:`angle_from_marker_data`), or as one
    tracked point each (the IMUs, :func:`angle_from_recording`). The standing recording of
    ``options.static`` (a ``_motion.tsv``) is read the same way. Returns the result of the
    path, plus the recording read (for :func:`write_bids_derivative`)."""
    from analysis.io.bids import motion_imu, motion_markers, read_motion

    rec = read_motion(path)
    static_path = options.static_path
    static = None if static_path is None else read_motion(static_path)
    if not isinstance(thigh, str):
        md = motion_markers(rec)
        static_md = None if static is None else motion_markers(static)
        time_s, res, info = angle_from_marker_data(
            md,
            thigh,
            shank,
            options,
            lowpass_hz=lowpass_hz,
            source=str(rec.path),
            static_md=static_md,
        )
        info["sha256"] = _sha256(rec.path)
        info["reading_notes"] = list(md.notes) + ([] if static_md is None else static_md.notes)
    else:
        imu = motion_imu(rec, [thigh, shank])
        simu = None if static is None else motion_imu(static, [thigh, shank])
        time_s, res, info = angle_from_recording(
            imu, thigh, shank, options, source=str(rec.path), static=simu
        )
    info["bids"] = {k: v for k, v in rec.entities.items() if k != "suffix"}
    return time_s, res, info, rec


def _finite_or_none(x: float):
    return float(x) if np.isfinite(x) else None


def _sign_record(res: FlexionResult) -> dict:
    """The sidecar's sign fields (docs/sign-rule.md)."""
    return {
        "sign_rule": res.sign_rule,
        "sign_margin": _finite_or_none(res.sign_margin),
        "sign_margin_unit": res.sign_margin_unit,
        "sign_evidence": [
            {
                "rule": e.rule,
                "vote": e.vote,
                "decisive": e.decisive,
                "margin": _finite_or_none(e.margin),
                "unit": e.unit,
                "detail": e.detail,
            }
            for e in res.sign_evidence
        ],
        "sign_margin_deg": _finite_or_none(res.sign_margin_deg),
        "sign_confident": res.sign_confident,
        "straight_leg_deg": _finite_or_none(res.straight_leg_deg),
        "sign_median_deg": _finite_or_none(res.sign_median_deg),
        "sign_midrange_deg": _finite_or_none(res.sign_midrange_deg),
    }


#: the ``info`` entries that have their own place in the sidecar
_NOT_INPUTS = ("rate_hz", "datum", "method_options", "motion", "long_recording")


def method_sidecar(res: FlexionResult, info: dict, outputs: dict) -> dict:
    """The JSON sidecar of a result (section 2: the axis in both IMU frames, its quality,
    every sign rule's verdict, the motion classes, the datum, the inputs and their sha256,
    the reading notes); ``outputs`` names the files written with it."""
    return {
        "method": "McGrath, Fineman & Stirling (2018) PCA knee axis, eqs. 1-3",
        "package_version": __version__,
        "frame": res.frame,
        "axis_A": res.axis_A.tolist(),
        "axis_B": res.axis_B.tolist(),
        "quality": res.quality,
        "quality_A": res.quality_A,
        "quality_B": res.quality_B,
        "axis_agreement": _finite_or_none(res.axis_agreement),
        "n_used": res.n_used,
        "sample_rate_hz": info["rate_hz"],
        **_sign_record(res),
        "eq2_helper": {"A": res.helper_A, "B": res.helper_B},
        "warnings": list(res.warnings),
        "motion": info["motion"]
        if "motion" in info
        else (None if res.motion is None else res.motion.as_dict()),
        "datum": info.get("datum"),
        "method_options": info.get("method_options"),
        **({"long_recording": info["long_recording"]} if "long_recording" in info else {}),
        "inputs": {k: v for k, v in info.items() if k not in _NOT_INPUTS},
        "outputs": outputs,
    }


def knee_side(info: dict, side: str | None = None) -> str:
    """``r`` or ``l``: ``side`` when given, else from the thigh's name (a marker label or a
    sensor / tracked-point name starting with ``R``/``Right`` or ``L``/``Left``, any case);
    one-line InputError asking for ``--side`` when the name does not tell (the OpenSim column
    is ``knee_angle_r`` or ``knee_angle_l``)."""
    if side is not None:
        s = str(side).strip().lower()[:1]
        if s not in ("r", "l"):
            raise InputError("--side", f"must be r or l, got {side!r}")
        return s
    thigh = info.get("labels", {}).get("thigh")
    name = str(thigh[0] if isinstance(thigh, list) else thigh or "").strip().lower()
    for word, s in (("right", "r"), ("left", "l")):
        if name.startswith(word):
            return s
    if name[:1] in ("r", "l"):
        return name[:1]
    raise InputError("--side", f"cannot tell the leg from the thigh {thigh!r}; give --side r|l")


def write_outputs(
    out: Path, time_s: np.ndarray, res: FlexionResult, info: dict, *, side: str | None = None
) -> Path:
    """Write ``out`` and its JSON sidecar (same stem, :func:`method_sidecar`); returns the
    sidecar's path. ``out`` is a CSV ``time_s,flexion_deg`` (one row per input sample, empty
    where the angle cannot be computed; :func:`analysis.io.knee_table.write_knee_csv`), named
    ``.parquet``/``.pq`` the same columns as a Parquet table (null where not computable;
    :func:`analysis.io.knee_table.write_knee_parquet`), or, named ``.mot``/``.sto``, an
    OpenSim Storage table ``time, knee_angle_<side>`` in degrees
    (:func:`analysis.io.mot.write_knee_mot`; ``side`` by :func:`knee_side`). InputError naming
    ``out`` when it cannot be written."""
    out = Path(out)
    sidecar = out.with_suffix(".json")
    suffix = out.suffix.lower()
    opensim = suffix in (".mot", ".sto")
    parquet = suffix in PARQUET_SUFFIXES
    if opensim:
        col = f"knee_angle_{knee_side(info, side)}"
        outputs = {"mot": str(out), "columns": ["time", col], "inDegrees": True}
    elif parquet:
        outputs = {"parquet": str(out), "columns": ["time_s", "flexion_deg"]}
    else:
        outputs = {"csv": str(out), "columns": ["time_s", "flexion_deg"]}
    meta = method_sidecar(res, info, outputs)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if opensim:
            from analysis.io.mot import write_knee_mot

            write_knee_mot(out, time_s, res.flexion_deg, col)
        elif parquet:
            write_knee_parquet(out, time_s, res.flexion_deg, sidecar=sidecar.name)
        else:
            write_knee_csv(out, time_s, res.flexion_deg)
        sidecar.write_text(json.dumps(meta, indent=2) + "\n")
    except OSError as e:
        raise InputError(out, f"cannot write output: {e.strerror or e}") from None
    return sidecar


def _git_commit() -> str | None:
    """The repository's commit (``git rev-parse HEAD``), None without git or a checkout."""
    import subprocess

    try:
        r = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else None


def write_bids_derivative(
    deriv_root: str | Path,
    source: MotionRecording,
    time_s: np.ndarray,
    res: FlexionResult,
    info: dict,
    *,
    side: str | None = None,
) -> Path:
    """The result as a BIDS derivative of the recording ``source``
    (:func:`analysis.io.bids.write_knee_derivative`: ``DatasetType: derivative``,
    ``GeneratedBy`` with the package version and git commit, a ``desc-knee`` JNTANG
    ``_motion.tsv`` in degrees whose ``_motion.json`` carries :func:`method_sidecar`)."""
    from analysis.io.bids import write_knee_derivative

    commit = _git_commit()
    generated_by = {
        "Name": "knee-pca (analysis)",
        "Version": __version__,
        "Description": "McGrath, Fineman & Stirling (2018) PCA knee flexion; "
        + (f"git commit {commit}" if commit else "git commit unknown (not a git checkout)"),
    }
    s = knee_side(info, side)
    meta = method_sidecar(res, info, {"bids": str(deriv_root), "channel": f"knee_angle_{s}"})
    return write_knee_derivative(
        deriv_root,
        source,
        time_s,
        res.flexion_deg,
        s,
        meta,
        generated_by,
        rate_hz=float(info["rate_hz"]),
    )
