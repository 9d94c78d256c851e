"""OpenSim inverse kinematics: the paper's truth knee angle (section 3.3).

Paper 3.3: the optical markers are "low-pass filtered with a 30 Hz, 6th order Butterworth
filter and then processed in OpenSim, with inverse kinematics computed via OpenSim's gait
2392 model". Here the model is the project's own (:mod:`analysis.opensim.model`, scaled by
:mod:`analysis.opensim.scale`).

* :func:`ik_trial` - trial markers -> the project's one marker low-pass
  (:func:`analysis.core.kinematics.filtering.filter_markers`: 30 Hz, -3 dB, effective 6th order, zero
  phase; see that module for why -3 dB) -> anatomical markers only (IMU triads and any other
  labels are dropped and listed in the result) -> TRC in OpenSim's frame
  (:func:`analysis.io.trc.write_trc`) -> :func:`run_ik`.
* :func:`run_ik` - any model + TRC (in OpenSim's frame) + task set (weights dict or an
  IKTaskSet XML) -> OpenSim ``InverseKinematicsTool`` -> ``.mot`` (degrees) and the tool's
  marker-error report, read back with :func:`analysis.io.mot.read_mot`; returns an
  :class:`IKResult` with coordinates in degrees and per-frame RMS / max marker error (m). The
  same function runs the public OpenSim example (tests/opensim/test_realdata_ik.py). The
  ``.mot`` is written under a temporary name and renamed into place only when the tool
  succeeded (:func:`analysis.files.atomic_path`).

Performance (paper cohort: 150 trials of 10-14 s at 100 Hz). The project model has 16
coordinates and no kinematic constraints. ``params/opensim.yaml`` sets ``accuracy`` 1e-9, not
OpenSim's default 1e-5 (the function's default): at 1e-5 the solver stops where the last digits
of the arithmetic steer it, and another BLAS kernel (``OPENBLAS_CORETYPE=Sandybridge`` against
the machine's Haswell) moved joint angles by up to 0.17 degrees and the knee by 0.05 (subject
Y4, trial 12); at 1e-9 by 1.7e-5 and 2e-6 degrees (up to 6e-5 over the cohort), which
still moved last printed digits, so OpenSim now runs one kernel on every x86-64 CPU
(:data:`analysis.opensim.runtime.OPENSIM_BLAS_CORETYPE`; README, *Checking the published
outputs*). 1e-4 would move the knee by up to 0.35 degrees (1e-3:
3.3 degrees). Locking the contralateral leg was ~7x *slower* in OpenSim 4.6. About 1.7-2.5 ms CPU
per frame for the solve, plus ~1.5 s per process of imports and model loading, so one process
runs all of a subject's trials.

Input problems raise :class:`analysis.errors.InputError`: required anatomical markers absent
from the data or from the model, an IK window outside the trial. Markers in the data that the
model lacks are not an error: they are dropped and listed (``IKResult.dropped_markers``).
Required markers are found by :meth:`analysis.io.markers.MarkerData.find_label` (exact label,
then ignoring spaces, then a unique ``<subject>:<label>``).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.core.kinematics.filtering import filter_markers
from analysis.errors import InputError
from analysis.files import atomic_path
from analysis.io.markers import MarkerData, read_markers
from analysis.io.mot import read_mot
from analysis.io.trc import write_trc
from analysis.opensim.model import lab_to_osim, model_marker_names
from analysis.opensim.runtime import (
    DEFAULT_LOG,
    import_opensim,
    load_params,
    opensim_log,
)

__all__ = ["IKResult", "IkSettings", "run_ik", "read_ik_outputs", "lowpass_for_ik", "ik_trial"]


@dataclass
class IKResult:
    """Result of one inverse-kinematics run (paper section 3.3 truth).

    ``time_s`` (N,); ``coordinates_deg`` {name: (N,)} rotational coordinates in degrees,
    translations in metres (as in the .mot, ``inDegrees=yes``); ``rms_error_m`` and
    ``max_error_m`` (N,) per-frame marker errors from the IK tool's report (metres);
    ``mot_path`` and ``errors_path`` the files written; ``markers_used`` the IK tasks
    applied; ``dropped_markers`` data labels not used; ``elapsed_s`` wall time and
    ``cpu_s`` process CPU time of the OpenSim solve.
    """

    time_s: np.ndarray
    coordinates_deg: dict[str, np.ndarray]
    rms_error_m: np.ndarray
    max_error_m: np.ndarray
    mot_path: Path
    errors_path: Path
    markers_used: list[str] = field(default_factory=list)
    dropped_markers: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    cpu_s: float = 0.0

    def knee_deg(self, side: str) -> np.ndarray:
        """Knee flexion (degrees, flexion positive) of side ``"r"`` or ``"l"``."""
        return self.coordinates_deg[f"knee_angle_{side.lower()}"]

    def summary(self) -> dict:
        """Trial-level numbers: RMS over frames of the per-frame RMS error, overall max (m)."""
        return {
            "n_frames": int(self.time_s.size),
            "marker_rms_m": float(np.sqrt(np.mean(self.rms_error_m**2))),
            "marker_max_m": float(np.max(self.max_error_m)),
            "elapsed_s": float(self.elapsed_s),
            "cpu_s": float(self.cpu_s),
        }


def _task_set(
    osim,
    weights: dict[str, float] | None,
    task_set_xml: str | Path | None,
    coord_tasks: dict | None = None,
):
    if task_set_xml is not None:
        p = Path(task_set_xml)
        if not p.is_file():
            raise InputError(p, "IK task set file not found")
        return osim.IKTaskSet(str(p))
    ts = osim.IKTaskSet()
    for name, w in (weights or {}).items():
        t = osim.IKMarkerTask()
        t.setName(name)
        t.setWeight(float(w))
        t.setApply(float(w) > 0)
        ts.cloneAndAppend(t)
    for name, (value_deg, w) in (coord_tasks or {}).items():
        t = osim.IKCoordinateTask()
        t.setName(name)
        t.setWeight(float(w))
        t.setValueType(osim.IKCoordinateTask.ManualValue)
        t.setValue(math.radians(float(value_deg)))
        t.setApply(True)
        ts.cloneAndAppend(t)
    return ts


@dataclass(frozen=True)
class IkSettings:
    """What :func:`run_ik` solves: the tasks from ``task_set_xml`` (an ``IKTaskSet`` file) or
    ``marker_weights`` {marker: weight} (exactly one must be given); ``start_s``/``end_s``
    bound the solve (default: the whole file); the tool's ``accuracy`` and
    ``constraint_weight``."""

    marker_weights: dict[str, float] | None = None
    task_set_xml: str | Path | None = None
    start_s: float | None = None
    end_s: float | None = None
    accuracy: float = 1e-5
    constraint_weight: float = math.inf


def _stem(out_mot: Path) -> str:
    return out_mot.name[:-4] if out_mot.name.endswith((".mot", ".sto")) else out_mot.name


def run_ik(
    model_path: str | Path,
    trc_path: str | Path,
    out_mot: str | Path,
    settings: IkSettings,
    *,
    log_path: str | Path | None = None,
    log_level: str = "Warn",
) -> IKResult:
    """Run OpenSim's InverseKinematicsTool on a model and a TRC (paper section 3.3).

    ``trc_path`` must already be in the model's frame (OpenSim: Y up). ``settings``
    (:class:`IkSettings`): the tasks, the time window, the tool's accuracy. Writes ``out_mot`` (coordinates, degrees) and ``<out stem>_marker_errors.sto``
    (the tool's per-frame total squared, RMS and max marker error, metres). Returns an
    :class:`IKResult`. InputError for a missing file or a window outside the data.
    """
    osim = import_opensim()

    if (settings.marker_weights is None) == (settings.task_set_xml is None):
        raise InputError("run_ik", "give exactly one of marker_weights or task_set_xml")
    model_path, trc_path, out_mot = Path(model_path), Path(trc_path), Path(out_mot)
    for p in (model_path, trc_path):
        if not p.is_file():
            raise InputError(p, "file not found")
    out_mot.parent.mkdir(parents=True, exist_ok=True)
    errors_path = out_mot.with_name(_stem(out_mot) + "_marker_errors.sto")
    try:
        with opensim_log(log_path, log_level):
            return _run_ik(osim, model_path, trc_path, out_mot, errors_path, settings, log_path)
    except RuntimeError as e:  # OpenSim's C++ exceptions: unreadable model / TRC, ...
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(
            trc_path, f"OpenSim could not run IK with model {model_path}: {msg}"
        ) from None


def _run_ik(osim, model_path, trc_path, out_mot, errors_path, settings: IkSettings, log_path):
    """Body of :func:`run_ik`, called with OpenSim's log redirected."""
    stem, start_s, end_s = _stem(out_mot), settings.start_s, settings.end_s
    table = osim.TimeSeriesTableVec3(str(trc_path))
    times = np.array(table.getIndependentColumn())
    data_labels = list(table.getColumnLabels())
    t0, t1 = float(times[0]), float(times[-1])
    s = t0 if start_s is None else float(start_s)
    e = t1 if end_s is None else float(end_s)
    tol = 1e-9
    if s < t0 - tol or e > t1 + tol or e <= s:
        raise InputError(
            trc_path,
            f"IK window {s:g}-{e:g} s is outside the trial ({t0:g}-{t1:g} s, {len(times)} frames)",
        )
    model = osim.Model(str(model_path))
    model.initSystem()
    ts = _task_set(osim, settings.marker_weights, settings.task_set_xml)
    ik = osim.InverseKinematicsTool()
    ik.setName(stem.replace(".", "_"))  # OpenSim treats a dot in the tool name as an extension
    ik.setModel(model)
    ik.setMarkerDataFileName(str(trc_path))
    ik.set_IKTaskSet(ts)
    ik.setStartTime(s)
    ik.setEndTime(e)
    ik.set_accuracy(float(settings.accuracy))
    ik.set_constraint_weight(float(settings.constraint_weight))
    ik.set_report_errors(True)
    ik.setResultsDir(str(out_mot.parent))
    produced = out_mot.parent / f"{stem.replace('.', '_')}_ik_marker_errors.sto"
    with atomic_path(out_mot, ".mot") as tmp_mot:  # the .mot appears only when IK succeeded
        ik.setOutputMotionFileName(str(tmp_mot))
        tic, cpu = time.perf_counter(), time.process_time()
        ok = ik.run()
        elapsed, cpu = time.perf_counter() - tic, time.process_time() - cpu
        if not ok or not tmp_mot.is_file():
            raise InputError(
                trc_path, f"OpenSim inverse kinematics failed (see {log_path or DEFAULT_LOG})"
            )
        os.replace(produced, errors_path)
    used = [
        ts.get(i).getName()
        for i in range(ts.getSize())
        if ts.get(i).getApply() and ts.get(i).getConcreteClassName() == "IKMarkerTask"
    ]
    res = read_ik_outputs(out_mot, errors_path)
    res.markers_used = [u for u in used if u in data_labels]
    res.dropped_markers = sorted(set(data_labels) - set(used))
    res.elapsed_s, res.cpu_s = elapsed, cpu
    return res


def read_ik_outputs(mot_path: str | Path, errors_path: str | Path) -> IKResult:
    """An :class:`IKResult` from the files of one IK run (:func:`analysis.io.mot.read_mot`):
    the coordinates ``.mot`` (degrees, ``inDegrees=yes``) and the marker-error ``.sto``
    (``marker_error_RMS`` / ``marker_error_max``, metres). InputError when a column is absent."""
    mot, header = read_mot(mot_path)
    err, _ = read_mot(errors_path)
    if header.in_degrees is False:
        raise InputError(f"{mot_path}:inDegrees", "expected a motion in degrees")
    for col in ("marker_error_RMS", "marker_error_max"):
        if col not in err.columns:
            raise InputError(f"{errors_path}:{col}", "column missing from the IK error report")
    return IKResult(
        time_s=mot["time"].to_numpy(),
        coordinates_deg={c: mot[c].to_numpy() for c in mot.columns if c != "time"},
        rms_error_m=err["marker_error_RMS"].to_numpy(),
        max_error_m=err["marker_error_max"].to_numpy(),
        mot_path=Path(mot_path),
        errors_path=Path(errors_path),
    )


def lowpass_for_ik(points_mm: np.ndarray, rate_hz: float, params: dict) -> np.ndarray:
    """The marker low-pass of the truth (paper 3.3) with the settings of ``params['filter']``.

    :func:`analysis.core.kinematics.filtering.filter_markers` with ``cutoff_hz``, ``design_order``
    (single-pass order, 3 = effective 6th order), ``correct_cutoff`` (True: -3 dB at the
    cutoff) and ``bridge_gaps`` (``params/opensim.yaml``; the schema fills defaults).
    (N, M, 3) mm in and out.
    """
    f = params["filter"]
    return filter_markers(
        points_mm,
        rate_hz,
        cutoff_hz=float(f["cutoff_hz"]),
        order=int(f["design_order"]),
        correct_cutoff=bool(f["correct_cutoff"]),
        bridge_gaps=bool(f["bridge_gaps"]),
    )


def _ik_window(md: MarkerData, start_s, end_s, where: Path) -> tuple[float, float]:
    t = md.time_s
    s = float(t[0]) if start_s is None else float(start_s)
    e = float(t[-1]) if end_s is None else float(end_s)
    if s < t[0] - 1e-9 or e > t[-1] + 1e-9 or e <= s:
        raise InputError(
            where,
            f"trial ({t[0]:g}-{t[-1]:g} s, {md.n_frames} frames) is shorter than the IK window {s:g}-{e:g} s",
        )
    return s, e


def ik_trial(
    model_path: str | Path,
    markers_path: str | Path,
    out_mot: str | Path,
    *,
    start_s: float | None = None,
    end_s: float | None = None,
    params: dict | None = None,
    log_path: str | Path | None = None,
) -> IKResult:
    """Truth knee angle of one trial: filter, anatomical markers, OpenSim frame, IK (3.3).

    ``markers_path`` C3D/TRC in the lab frame (Z up, mm). The required markers are the
    keys of ``params['ik']['marker_weights']`` with weight > 0: each must be in the data
    (with at least one finite sample in the window; :meth:`MarkerData.require_labels`) and in the
    model, otherwise InputError naming the file. All other data labels (IMU triads, HEAD,
    ...) are dropped and listed in the result. The markers are low-passed by
    :func:`lowpass_for_ik`, rotated to OpenSim's frame and written next to ``out_mot`` as
    ``<stem>_markers.trc`` (:func:`analysis.io.trc.write_trc`, gaps as ``NaN``).
    """
    prm = params or load_params()
    model_path, markers_path, out_mot = Path(model_path), Path(markers_path), Path(out_mot)
    if not model_path.is_file():
        raise InputError(model_path, "model file not found")
    weights = {k: float(v) for k, v in prm["ik"]["marker_weights"].items()}
    required = [k for k, v in weights.items() if v > 0]
    lacking = [m for m in required if m not in set(model_marker_names(model_path))]
    if lacking:
        raise InputError(model_path, f"model lacks required markers: {' '.join(lacking)}")
    md = read_markers(markers_path)
    labels = md.require_labels(required, "required anatomical markers missing")
    s, e = _ik_window(md, start_s, end_s, markers_path)
    pts = md.markers(labels)
    t = md.time_s
    win = (t >= s - 1e-9) & (t <= e + 1e-9)
    empty = [m for k, m in enumerate(required) if not np.isfinite(pts[win, k]).all(axis=1).any()]
    if empty:
        raise InputError(
            markers_path, f"required markers have no data in the IK window: {' '.join(empty)}"
        )
    stem = out_mot.name[:-4] if out_mot.name.endswith(".mot") else out_mot.name
    trc = write_trc(
        out_mot.with_name(stem + "_markers.trc"),
        required,
        lab_to_osim(lowpass_for_ik(pts, md.rate_hz, prm)),
        md.rate_hz,
        start_time_s=md.start_time_s,
    )
    settings = IkSettings(
        marker_weights={m: weights[m] for m in required},
        start_s=s,
        end_s=e,
        accuracy=float(prm["ik"].get("accuracy", 1e-5)),
        constraint_weight=float(prm["ik"].get("constraint_weight", math.inf)),
    )
    res = run_ik(model_path, trc, out_mot, settings, log_path=log_path)
    res.dropped_markers = sorted(set(md.labels) - set(labels))
    return res
