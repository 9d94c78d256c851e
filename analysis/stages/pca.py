"""Stage 03, the PCA method on simulated and measured IMUs, per trial (sections 2, 3.3).

Time bases: everything is compared at the Vicon frames inside the trial bounds
(``IngestedTrial.time_s``), as the paper does ("the IMU-based knee angle estimates were
downsampled to 100 Hz"): the measured-IMU estimate, computed at 128 Hz on the synchronised IMU
clock, is interpolated onto those frames. Errors are eq. 4's absolute and zero-mean RMSE
against both truths.

Absolute-angle datums (:mod:`analysis.core.datum.resolve`): every estimate is computed once with the
paper's datum (eq. 3 as published: the ``simIMU``/``IMU`` series and the ``rmse_abs_deg``
column, Table 1's "Absolute RMSE"), and the same call also returns the ``auto`` datum (from
the recording alone) and, where the manifest lists the subject's standing trial
(``static_c3d`` for the triads, ``static_imu_h5`` / ``static_imu`` / ``static_imu_thigh`` +
``static_imu_shank`` for the IMUs), the ``static`` datum; their
series are ``<estimator>_auto`` / ``<estimator>_static`` and their errors
``rmse_abs_<datum>_deg`` / ``offset_<datum>_deg``. In the cohort the housings slip on the skin
from trial to trial (``analysis.cohort.world.draw_placement``), so a static trial's datum
carried to a later trial includes that slip.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.datum.resolve import unavailable_datum
from analysis.core.estimate import (
    flexion_from_imus,
    flexion_from_triads,
)
from analysis.core.flexion import FlexionResult
from analysis.core.kinematics.metrics import rmse
from analysis.core.kinematics.rotations import wrap_deg
from analysis.core.options import MethodOptions, StaticRecording
from analysis.core.sensors.imu import ImuSeries
from analysis.core.sign.decide import sign_agreement
from analysis.errors import AxisError, InputError
from analysis.ingest.recording import recording_on_vicon, sensor_labels, static_imus
from analysis.ingest.store import IngestedTrial, read_ingested
from analysis.ingest.trial import ingest_markers
from analysis.io.manifest import manifest_file
from analysis.io.markers import read_markers
from analysis.layout import ingest_path
from analysis.stages.common import TRUTH_SOURCES, read_truth, triad_points, truth_on

__all__ = [
    "TrialEstimate",
    "static_recordings",
    "estimate_simimu",
    "imu_series",
    "whole_recording",
    "estimate_imu",
    "EXTRA_DATUMS",
    "datum_columns",
    "pca_subject",
]


@dataclass
class TrialEstimate:
    """One estimator's knee flexion on the trial's Vicon frames."""

    estimator: str  # "simIMU" or "IMU"
    flexion_deg: np.ndarray  # (N,) on IngestedTrial.time_s, the paper's datum
    result: FlexionResult | None
    error: str  # why there is no estimate ("" when there is)
    datums: dict = field(default_factory=dict)  # method -> analysis.core.datum.resolve.DatumResult

    def with_datum(self, method: str) -> np.ndarray:
        """The series with datum ``method`` ("paper", "auto", "static"): ``wrap(paper - value)``,
        all NaN when that datum is unavailable."""
        d = self.datums.get(method)
        if d is None or not np.isfinite(d.value_deg):
            return np.full(self.flexion_deg.shape, np.nan)
        return wrap_deg(self.flexion_deg - d.value_deg)


# ------------------------------------------------------------------------------ static trials
def static_recordings(manifest: pd.DataFrame, params: dict) -> dict:
    """The subject's standing recordings for the ``static`` datum, per estimator.

    ``{"simIMU": StaticRecording | str, "IMU": StaticRecording | str}``: the triads of the
    ``static_c3d`` file (prepared like the trials: gap fill + the paper's low-pass) and the two
    sensors of the static trial's IMU recording in whichever form the manifest lists it
    (``static_imu_h5``, ``static_imu``, ``static_imu_thigh`` + ``static_imu_shank``;
    :func:`analysis.ingest.recording.static_imus`); a string says why there is none (no
    manifest row, unreadable file, missing label).
    """
    subject = params["subject"]
    out = {}
    path = manifest_file(manifest, "static_c3d", subject)
    try:
        if path is None:
            raise InputError(f"manifest:{subject}", "no static_c3d row")
        md = read_markers(path)
        opts = {
            "lowpass_hz": float(params["lowpass_hz"]),
            "filter_order_single_pass": int(params["lowpass_order"]) // 2,
            "gap_fill_max_frames": int(params["gap_fill_max_frames"]),
        }
        pts, _ = ingest_markers(md, opts)
        tri = []
        for labels in (params["thigh_triad"], params["shank_triad"]):
            missing = [lab for lab in labels if lab not in md.labels]
            if missing:
                raise InputError(f"{path}:{missing[0]}", "triad marker not in the static trial")
            tri.append([pts[:, md.labels.index(lab), :] for lab in labels])
        out["simIMU"] = StaticRecording(tri[0], tri[1], float(md.rate_hz), str(path))
    except InputError as exc:
        out["simIMU"] = str(exc)
    try:
        thigh, shank, where = static_imus(
            manifest, subject, sensor_labels(manifest, subject, params)
        )
        out["IMU"] = StaticRecording(thigh, shank, where=where)
    except InputError as exc:
        out["IMU"] = str(exc)
    return out


def _static_or_none(static: dict | None, estimator: str) -> StaticRecording | None:
    v = (static or {}).get(estimator)
    return v if isinstance(v, StaticRecording) else None


def _datums(est_datums: dict, static: dict | None, estimator: str) -> dict:
    """The estimate's datums, with the reason when there was no static recording."""
    out = dict(est_datums)
    why = (static or {}).get(estimator)
    if "static" not in out and isinstance(why, str):
        out["static"] = unavailable_datum("static", f"no static datum: {why}")
    return out


def estimate_simimu(tr: IngestedTrial, params: dict, static: dict | None = None) -> TrialEstimate:
    """The PCA method on the simulated IMUs of the triads (section 3.3), at the Vicon frames
    (:func:`analysis.core.estimate.flexion_from_triads`, the CLI's ``--markers`` path), in the
    paper's datum; ``datums`` also holds ``auto`` and, with ``static``
    (:func:`static_recordings`), ``static``."""
    where = f"{tr.subject} trial {tr.trial}"
    thigh = triad_points(tr, params["thigh_triad"])
    shank = triad_points(tr, params["shank_triad"])
    try:
        opts = MethodOptions(
            frame=params["frame"], datum="paper", static=_static_or_none(static, "simIMU")
        )
        est = flexion_from_triads(thigh, shank, tr.marker_rate_hz, opts, where=where)
    except (AxisError, InputError) as exc:
        return TrialEstimate("simIMU", np.full(tr.time_s.shape, np.nan), None, str(exc))
    datums = _datums(est.datums, static, "simIMU")
    return TrialEstimate("simIMU", est.result.flexion_deg, est.result, "", datums)


def imu_series(tr: IngestedTrial, segment: str) -> ImuSeries:
    """One sensor of an ingested trial as an :class:`~analysis.core.sensors.imu.ImuSeries`
    (times on the Vicon clock; a signal the IMU file lacks is None)."""
    d = tr.imu[segment]
    return ImuSeries(
        d["time_s"], d.get("quat_wxyz"), d["gyro_rad_s"], d.get("acc_m_s2"), d.get("mag_ut")
    )


def whole_recording(manifest: pd.DataFrame, tr: IngestedTrial, params: dict) -> dict | None:
    """The trial's whole IMU recording on the Vicon clock (the ingest's ``lag_s``), both
    sensors, for an orientation estimated from the raw signals
    (:func:`analysis.ingest.recording.recording_on_vicon`, as stage 10 reads it); None when
    the trial has no usable IMU data."""
    if not tr.imu:
        return None
    labels = sensor_labels(manifest, tr.subject, params)
    return recording_on_vicon(manifest, tr.subject, tr.trial, labels, tr.lag_s)


def estimate_imu(
    tr: IngestedTrial, params: dict, static: dict | None = None, raw: dict | None = None
) -> TrialEstimate:
    """The PCA method on the measured IMUs (orientation + gyroscope, section 3.3).

    :func:`analysis.core.estimate.flexion_from_imus` (the CLI's ``--imu`` path) at the IMU rate
    on the synchronised clock, then interpolated onto the trial's Vicon frames; NaN outside
    the IMU coverage (unwrapped before the interpolation). The orientation source is the
    subject's ``imu_orientation`` (default ``onboard``, the paper's; ``vqf-offline`` or
    ``vqf6d-heading`` estimate it from the raw signals, for files without an onboard
    orientation). The onboard orientation runs on the trial's samples; an estimated one on
    ``raw`` (:func:`whole_recording`: the filters get the samples before and after the trial
    bounds, as in stage 10) when given, the method then evaluated inside the bounds. A trial
    whose file lacks what the source needs is an estimate with its reason, not an error. The
    flexion sign uses the accelerometer joint-position geometry; datums as
    :func:`estimate_simimu`.
    """
    nan = np.full(tr.time_s.shape, np.nan)
    if not tr.imu or "thigh" not in tr.imu or "shank" not in tr.imu:
        return TrialEstimate("IMU", nan, None, tr.reason or "no IMU data")
    where = f"{tr.subject} trial {tr.trial}"
    orientation = params.get("imu_orientation", "onboard")
    try:
        opts = MethodOptions(
            frame=params["frame"],
            orientation=orientation,
            datum="paper",
            static=_static_or_none(static, "IMU"),
        )
        if orientation != "onboard" and raw is not None:
            thigh, shank, span = raw["thigh"], raw["shank"], (tr.start_s, tr.end_s)
        else:
            thigh, shank, span = imu_series(tr, "thigh"), imu_series(tr, "shank"), None
        est = flexion_from_imus(thigh, shank, opts, span_s=span, where=where)
    except (AxisError, InputError) as exc:
        return TrialEstimate("IMU", nan, None, str(exc))
    x = est.result.flexion_deg
    ok = np.isfinite(x)
    x = x.copy()
    x[ok] = np.unwrap(x[ok], period=360.0)
    flex = wrap_deg(np.interp(tr.time_s, est.time_s, x, left=np.nan, right=np.nan))
    return TrialEstimate("IMU", flex, est.result, "", _datums(est.datums, static, "IMU"))


def _estimate_imu(manifest, tr: IngestedTrial, params: dict, static) -> TrialEstimate:
    """:func:`estimate_imu` with the whole recording when the orientation is estimated."""
    raw = None
    if params.get("imu_orientation", "onboard") != "onboard":
        raw = whole_recording(manifest, tr, params)
    return estimate_imu(tr, params, static, raw)


# ------------------------------------------------------------------------------ PCA stage
#: the datums beside the paper's (analysis.core.datum.resolve)
EXTRA_DATUMS = ("auto", "static")


def datum_columns(e: TrialEstimate, truth_deg: np.ndarray) -> dict:
    """Per-trial columns of the ``auto`` and ``static`` datums against one truth: the datum
    (deg, its rule, one-sigma, confident), the absolute RMSE and mean offset (eq. 4) of the
    series with that datum, and why a datum is unavailable (``datum_<d>_note``)."""
    out = {}
    for name in EXTRA_DATUMS:
        d = e.datums.get(name)
        m = rmse(truth_deg, e.with_datum(name))
        out[f"rmse_abs_{name}_deg"] = m.absolute
        out[f"offset_{name}_deg"] = m.mean_offset
        out[f"datum_{name}_deg"] = d.value_deg if d is not None else np.nan
        out[f"datum_{name}_rule"] = d.rule if d is not None else ""
        out[f"datum_{name}_uncertainty_deg"] = d.uncertainty_deg if d is not None else np.nan
        out[f"datum_{name}_confident"] = bool(d.confident) if d is not None else False
        note = "; ".join(d.warnings) if d is not None else "no estimate or no static recording"
        out[f"datum_{name}_note"] = note
    return out


def pca_subject(
    manifest: pd.DataFrame, build_dir: str | Path, params: dict
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """PCA method on simulated and measured IMU for every trial of one subject (section 2, 3.3).

    Returns ``(per_trial, series)``: per trial × estimator × truth source the absolute and
    zero-mean RMSE (eq. 4), N, mean offset, axis in frames A and B, PC1 quality, sign rule and
    margin, the truth-free cross-check of the two estimators' signs (``r_with_other_estimator``
    and ``sign_agreement``, :func:`analysis.core.sign.decide.sign_agreement`), and the ``auto``/``static`` datums' columns (:func:`datum_columns`); and the
    per-frame series (trial, time_s, truth_opensim, truth_generator, simIMU, IMU in the paper's
    datum, and ``<estimator>_auto`` / ``<estimator>_static``) on the Vicon frames inside the
    trial bounds. The static recordings are read once (:func:`static_recordings`).
    """
    subject = params["subject"]
    rows, series = [], []
    static = static_recordings(manifest, params)
    for trial in params["trials"]:
        tr = read_ingested(ingest_path(build_dir, subject, trial))
        truths = {}
        for src in TRUTH_SOURCES:
            try:
                t_t, t_deg = read_truth(manifest, build_dir, subject, trial, src, params["side"])
                truths[src] = truth_on(tr.time_s, t_t, t_deg)
            except InputError as exc:
                truths[src] = np.full(tr.time_s.shape, np.nan)
                truths[src + "_error"] = str(exc)
        ests = [estimate_simimu(tr, params, static), _estimate_imu(manifest, tr, params, static)]
        s = pd.DataFrame({"subject": subject, "trial": int(trial), "time_s": tr.time_s})
        for src in TRUTH_SOURCES:
            s[f"truth_{src}"] = truths[src]
        for e in ests:
            s[e.estimator] = e.flexion_deg
        for e in ests:
            for name in EXTRA_DATUMS:
                s[f"{e.estimator}_{name}"] = e.with_datum(name)
        series.append(s)
        # truth-free cross-check of the measured-IMU sign: it should agree with the simulated
        # IMU of the same trial (reported, never used to change the estimate)
        both = np.isfinite(ests[0].flexion_deg) & np.isfinite(ests[1].flexion_deg)
        agree = (
            float(np.corrcoef(ests[0].flexion_deg[both], ests[1].flexion_deg[both])[0, 1])
            if both.sum() > 10
            else np.nan
        )
        for e in ests:
            r = e.result
            for src in TRUTH_SOURCES:
                m = rmse(truths[src], e.flexion_deg)
                rows.append(
                    {
                        "subject": subject,
                        "trial": int(trial),
                        "included": bool(tr.included),
                        "reason": tr.reason,
                        "estimator": e.estimator,
                        "truth": src,
                        "rmse_abs_deg": m.absolute,
                        "rmse0_deg": m.zero_mean,
                        "offset_deg": m.mean_offset,
                        "n": m.n,
                        "quality": r.quality if r else np.nan,
                        **{
                            f"axis_{f}_{c}": (getattr(r, f"axis_{f}")[i] if r else np.nan)
                            for f in "AB"
                            for i, c in enumerate("xyz")
                        },
                        "sign_rule": r.sign_rule if r else "",
                        "sign_margin_deg": r.sign_margin_deg if r else np.nan,
                        "sign_confident": bool(r.sign_confident) if r else False,
                        "r_with_other_estimator": agree,
                        "sign_agreement": sign_agreement(agree),
                        "error": e.error or truths.get(src + "_error", ""),
                        **datum_columns(e, truths[src]),
                    }
                )
    return pd.DataFrame(rows), pd.concat(series, ignore_index=True)
