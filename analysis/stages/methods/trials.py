"""Stage 10, per trial: every (estimator, orientation, axis) option against both truths.

For the simulated IMU (triads) every axis estimator, and for the measured IMU every orientation
source x axis estimator (:data:`OPTIONS`), through the one estimation path
(:func:`analysis.core.estimate.flexion_from_imus` / :func:`~analysis.core.estimate.flexion_from_triads`
with :class:`~analysis.core.options.MethodOptions`): zero-mean and absolute RMSE (eq. 4) against
both truths, the axis error e_axis against the marker-defined knee axis (section 3.4), and the
quality figure of the axis (:func:`methods_trial`, :func:`summarise`).

**Raw signals and lead-in.** The filters of the VQF options run on the whole IMU recording
(the IMU file(s) of the manifest, on the Vicon clock through the ingest's ``lag_s``: they get
the 1-4 s recorded before the Vicon and the quiet sitting before the trial starts, and the
offline filter its backward pass), and the method is then evaluated inside the trial bounds
(``span_s``), exactly where the onboard orientation's result of stage 03 is. The ingest file
keeps only the samples inside the bounds (``IngestedTrial.imu``), which is why this stage
reads the IMU recording again (:func:`raw_imu`).

Time bases: every estimate is compared at the Vicon frames inside the trial bounds, like
stage 03 (the IMU estimate at 128 Hz interpolated onto them, :func:`on_frames`).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.circumferential import axis_error_deg
from analysis.core.estimate import flexion_from_imus, flexion_from_triads
from analysis.core.kinematics.metrics import rmse
from analysis.core.kinematics.rotations import frame_alignment, wrap_deg
from analysis.core.options import AXES, MethodOptions
from analysis.core.sensors.imu import ImuSeries
from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import AxisError, InputError
from analysis.ingest.recording import recording_on_vicon, sensor_labels
from analysis.ingest.store import IngestedTrial, read_ingested
from analysis.layout import ingest_path
from analysis.stages.common import TRUTH_SOURCES, read_truth, triad_imu, triad_points, truth_on

__all__ = ["OPTIONS", "raw_imu", "on_frames", "methods_trial", "summarise"]

#: (estimator, orientation, axis) combinations that apply: the triads have one orientation
OPTIONS = [("simIMU", "markers", a) for a in AXES] + [
    ("IMU", o, a) for o in ORIENTATIONS for a in AXES
]


def raw_imu(manifest: pd.DataFrame, tr: IngestedTrial, params: dict) -> dict | None:
    """The whole IMU recording of a trial, both sensors, as :class:`ImuSeries` on the Vicon
    clock (``t_vicon = t_imu_s - lag_s``, docs/architecture.md), in whichever form the
    manifest lists it (:func:`analysis.ingest.recording.recording_on_vicon`, the one reading
    of a recording's IMUs); None when the trial has no usable IMU file or synchronisation."""
    labels = sensor_labels(manifest, tr.subject, params)
    return recording_on_vicon(manifest, tr.subject, tr.trial, labels, tr.lag_s)


def on_frames(time_s: np.ndarray, est_time_s: np.ndarray, flexion_deg: np.ndarray) -> np.ndarray:
    """An IMU-rate angle (deg, wrapped into (-180, 180]) on the Vicon frames ``time_s``:
    unwrapped, linearly interpolated (NaN outside the IMU coverage), wrapped again (as stage
    03 does)."""
    x = np.asarray(flexion_deg, float).copy()
    ok = np.isfinite(x)
    x[ok] = np.unwrap(x[ok], period=360.0)
    return wrap_deg(np.interp(time_s, est_time_s, x, left=np.nan, right=np.nan))


def _truths(manifest, build_dir, tr: IngestedTrial, side: str) -> dict:
    out = {}
    for src in TRUTH_SOURCES:
        try:
            t_t, t_deg = read_truth(manifest, build_dir, tr.subject, tr.trial, src, side)
            out[src] = truth_on(tr.time_s, t_t, t_deg)
        except InputError:
            out[src] = np.full(tr.time_s.shape, np.nan)
    return out


def _e_axis(tr: IngestedTrial, params: dict, axis_triad_b: np.ndarray) -> float:
    """e_axis (section 3.4) of a frame-B axis expressed in the shank triad frame, deg."""
    side = params["side"]
    labels = tr.labels
    if f"{side}KNE" not in labels or f"{side}KNM" not in labels:
        return float("nan")
    sh = triad_imu(tr, params["shank_triad"])
    kne = tr.markers_mm[:, labels.index(f"{side}KNE"), :]
    knm = tr.markers_mm[:, labels.index(f"{side}KNM"), :]
    return float(axis_error_deg(axis_triad_b, sh.d_lab_s, kne, knm))


def _imu_to_triad(tr: IngestedTrial, params: dict, shank: ImuSeries) -> np.ndarray:
    """Constant rotation shank IMU frame -> shank triad frame, from the two angular velocities
    on the Vicon frames (:func:`analysis.core.kinematics.rotations.frame_alignment`)."""
    sh = triad_imu(tr, params["shank_triad"])
    g = np.column_stack(
        [
            np.interp(tr.time_s, shank.time_s, shank.gyro_rad_s[:, j], np.nan, np.nan)
            for j in range(3)
        ]
    )
    return frame_alignment(g, sh.gyro_rad_s)


def _row(tr, estimator, orientation, axis, flex, truths, result, extra) -> list[dict]:
    rows = []
    for src in TRUTH_SOURCES:
        m = rmse(truths[src], flex)
        rows.append(
            {
                "subject": tr.subject,
                "trial": int(tr.trial),
                "included": bool(tr.included),
                "estimator": estimator,
                "orientation": orientation,
                "axis": axis,
                "truth": src,
                "rmse0_deg": m.zero_mean,
                "rmse_abs_deg": m.absolute,
                "offset_deg": m.mean_offset,
                "n": m.n,
                "sign_rule": result.sign_rule if result is not None else "",
                **extra,
            }
        )
    return rows


def _simimu_rows(tr, params, truths, timing) -> list[dict]:
    rows = []
    thigh = triad_points(tr, params["thigh_triad"])
    shank = triad_points(tr, params["shank_triad"])
    for axis in AXES:
        t0 = time.perf_counter()
        try:
            opts = MethodOptions(frame=params["frame"], axis=axis)
            est = flexion_from_triads(
                thigh, shank, tr.marker_rate_hz, opts, where=f"{tr.subject} trial {tr.trial}"
            )
        except (AxisError, InputError) as exc:
            nan = np.full(tr.time_s.shape, np.nan)
            rows += _row(tr, "simIMU", "markers", axis, nan, truths, None, _fail(str(exc)))
            continue
        timing.append(_timing(tr, "simIMU", "markers", axis, time.perf_counter() - t0))
        extra = {
            "e_axis_deg": _e_axis(tr, params, est.result.axis_B),
            "quality_name": est.axis_quality["name"],
            "quality": est.axis_quality["value"],
            "error": "",
        }
        rows += _row(
            tr, "simIMU", "markers", axis, est.result.flexion_deg, truths, est.result, extra
        )
    return rows


def _fail(why: str) -> dict:
    return {"e_axis_deg": np.nan, "quality_name": "", "quality": np.nan, "error": why}


def _timing(tr, estimator, orientation, axis, seconds) -> dict:
    return {
        "subject": tr.subject,
        "trial": int(tr.trial),
        "estimator": estimator,
        "orientation": orientation,
        "axis": axis,
        "seconds": seconds,
    }


def methods_trial(
    manifest: pd.DataFrame, build_dir: str | Path, params: dict, trial: int
) -> tuple[list[dict], list[dict], dict]:
    """Every (estimator, orientation, axis) of :data:`OPTIONS` on one trial.

    Returns ``(rows, timing, batch)``: per option and truth the zero-mean / absolute RMSE
    (eq. 4), e_axis (deg), the axis quality figure and the sign rule; the wall time of each
    estimate (not deterministic: kept out of the published tables); and the measured-IMU
    estimates by orientation (``ImuFlexion``, PCA axis) for :func:`online_trial`.
    """
    tr = read_ingested(ingest_path(build_dir, params["subject"], trial))
    truths = _truths(manifest, build_dir, tr, params["side"])
    timing: list[dict] = []
    rows = _simimu_rows(tr, params, truths, timing)
    raw = raw_imu(manifest, tr, params) if tr.imu else None
    batch: dict = {}
    rot = _imu_to_triad(tr, params, raw["shank"]) if raw is not None else None
    for orientation in ORIENTATIONS:
        for axis in AXES:
            if raw is None:
                why = tr.reason or "no IMU data"
                nan = np.full(tr.time_s.shape, np.nan)
                rows += _row(tr, "IMU", orientation, axis, nan, truths, None, _fail(why))
                continue
            t0 = time.perf_counter()
            try:
                opts = MethodOptions(frame=params["frame"], orientation=orientation, axis=axis)
                est = flexion_from_imus(
                    raw["thigh"],
                    raw["shank"],
                    opts,
                    span_s=(tr.start_s, tr.end_s),
                    where=f"{tr.subject} trial {tr.trial}",
                )
            except (AxisError, InputError) as exc:
                nan = np.full(tr.time_s.shape, np.nan)
                rows += _row(tr, "IMU", orientation, axis, nan, truths, None, _fail(str(exc)))
                continue
            timing.append(_timing(tr, "IMU", orientation, axis, time.perf_counter() - t0))
            flex = on_frames(tr.time_s, est.time_s, est.result.flexion_deg)
            if axis == "pca":
                batch[orientation] = est
            extra = {
                "e_axis_deg": _e_axis(tr, params, rot @ est.result.axis_B),
                "quality_name": est.axis_quality["name"],
                "quality": est.axis_quality["value"],
                "error": "; ".join(est.warnings),
            }
            rows += _row(tr, "IMU", orientation, axis, flex, truths, est.result, extra)
    return rows, timing, batch


def summarise(rows: pd.DataFrame, truth: str) -> pd.DataFrame:
    """The methods table: one row per (estimator, orientation, axis) over the included trials.

    Medians over trials of the zero-mean RMSE against the OpenSim and the generator truth, of
    the excess of that option's RMSE0 over the simulated IMU's (PCA axis, same trial,
    ``truth``), of e_axis and of the absolute RMSE (``truth``, the paper's datum); n trials
    with an estimate.
    """
    inc = rows[rows.included]
    keys = ["subject", "trial", "estimator", "orientation", "axis"]
    piv = inc.set_index([*keys, "truth"])[["rmse0_deg", "rmse_abs_deg", "e_axis_deg"]].unstack()
    piv = piv.reindex(
        columns=pd.MultiIndex.from_product([piv.columns.levels[0], TRUTH_SOURCES]),
        fill_value=np.nan,
    )
    piv.columns = [f"{a}_{b}" for a, b in piv.columns]
    piv = piv.reset_index()
    ref = piv[(piv.estimator == "simIMU") & (piv.axis == "pca")][
        ["subject", "trial", f"rmse0_deg_{truth}"]
    ].rename(columns={f"rmse0_deg_{truth}": "ref"})
    piv = piv.merge(ref, on=["subject", "trial"], how="left")
    piv["excess"] = piv[f"rmse0_deg_{truth}"] - piv["ref"]
    out = []
    for est, orient, axis in OPTIONS:
        g = piv[(piv.estimator == est) & (piv.orientation == orient) & (piv.axis == axis)]
        ok = g[f"rmse0_deg_{truth}"].notna()
        out.append(
            {
                "estimator": est,
                "orientation": orient,
                "axis": axis,
                "n_trials": int(ok.sum()),
                "RMSE0 opensim (median)": g["rmse0_deg_opensim"].median(),
                "RMSE0 generator (median)": g["rmse0_deg_generator"].median(),
                f"excess over simIMU/pca ({truth}, median)": g["excess"].median(),
                "e_axis (median)": g[f"e_axis_deg_{truth}"].median(),
                f"absolute RMSE ({truth}, median)": g[f"rmse_abs_deg_{truth}"].median(),
            }
        )
    return pd.DataFrame(out)
