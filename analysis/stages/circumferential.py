"""Stage 05, circumferential-angle measures per trial (section 3.4): eq. 5 for thigh and
shank, the thigh width-to-length ratio from the static trial, and e_axis (the estimated axis
against the epicondyle axis), with the simulated-IMU zero-mean RMSE as the response.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.circumferential import (
    axis_error_deg,
    static_thigh_width_to_length,
    trial_circumferential,
)
from analysis.core.kinematics.filtering import filter_markers
from analysis.errors import InputError
from analysis.ingest.store import read_ingested
from analysis.io.manifest import manifest_file
from analysis.io.markers import read_markers
from analysis.layout import ingest_path
from analysis.stages.common import TRUTH_SOURCES, triad_imu

__all__ = ["static_wl", "circumferential_subject"]


# ------------------------------------------------------------------------------ circumferential stage
def _marker_map(labels: list[str], points_mm: np.ndarray) -> dict[str, np.ndarray]:
    return {lab: points_mm[:, i, :] for i, lab in enumerate(labels)}


def static_wl(manifest: pd.DataFrame, subject: str, side: str, params: dict) -> dict:
    """Thigh width-to-length ratio from the subject's static trial (section 3.4)."""

    path = manifest_file(manifest, "static_c3d", subject, None)
    if path is None:
        raise InputError(
            f"manifest:{subject}", "no static_c3d row (needed for the thigh width-to-length ratio)"
        )
    md = read_markers(path)
    pts = filter_markers(
        md.points_mm,
        md.rate_hz,
        cutoff_hz=float(params["lowpass_hz"]),
        order=int(params["lowpass_order"]) // 2,
    )
    return static_thigh_width_to_length(_marker_map(md.labels, pts), side, source=str(path))


def circumferential_subject(
    manifest: pd.DataFrame, build_dir: str | Path, params: dict, pca: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Section 3.4 measures per trial: ᾱ_T, σα_T, ᾱ_S, σα_S (eq. 5), W/L thigh, e_axis.

    ``pca`` is the subject's PCA-stage table: e_axis uses its simulated-IMU axis in frame B
    (the shank triad frame), the response columns its simulated-IMU zero-mean RMSE against
    each truth. Returns ``(per_trial, alpha_series)``.
    """

    subject, side = params["subject"], params["side"]
    wl = static_wl(manifest, subject, side, params)
    rows, series = [], []
    for trial in params["trials"]:
        tr = read_ingested(ingest_path(build_dir, subject, trial))
        mk = _marker_map(tr.labels, tr.markers_mm)
        where = str(ingest_path(build_dir, subject, trial))
        c = trial_circumferential(
            mk,
            side,
            thigh_triad=tuple(params["thigh_triad"]),
            shank_triad=tuple(params["shank_triad"]),
            source=where,
        )
        sim = pca[(pca.trial == int(trial)) & (pca.estimator == "simIMU")]
        row = {
            "subject": subject,
            "trial": int(trial),
            "included": bool(tr.included),
            **{k: c[k] for k in ("alpha_T_mean", "alpha_T_sd", "alpha_S_mean", "alpha_S_sd")},
            "wl_thigh": wl["ratio"],
            "thigh_width_mm": wl["width"],
            "thigh_length_mm": wl["length"],
        }
        axis = (
            sim[[f"axis_B_{x}" for x in "xyz"]].iloc[0].to_numpy(float)
            if len(sim)
            else np.full(3, np.nan)
        )
        if np.isfinite(axis).all():
            sh = triad_imu(tr, params["shank_triad"])
            row["e_axis"] = axis_error_deg(axis, sh.d_lab_s, mk[f"{side}KNE"], mk[f"{side}KNM"])
        else:
            row["e_axis"] = np.nan
        for src in TRUTH_SOURCES:
            r = sim[sim.truth == src]
            row[f"rmse0_simimu_{src}_deg"] = float(r.iloc[0].rmse0_deg) if len(r) else np.nan
        rows.append(row)
        series.append(
            pd.DataFrame(
                {
                    "subject": subject,
                    "trial": int(trial),
                    "time_s": tr.time_s,
                    "alpha_T_deg": c["alpha_T_deg"],
                    "alpha_S_deg": c["alpha_S_deg"],
                }
            )
        )
    return pd.DataFrame(rows), pd.concat(series, ignore_index=True)
