"""Stage 04, Seel et al. (2014) axis + the paper's angle on the simulated IMU ("simSeel",
Table 1, section 4.1), and the time each axis estimate takes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.axis.pca import estimate_axis, flexion_from_axes, relative_angular_velocity
from analysis.core.axis.seel import seel_axis
from analysis.core.kinematics.metrics import rmse
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.errors import AxisError, InputError
from analysis.ingest.store import read_ingested
from analysis.layout import ingest_path
from analysis.stages.common import TRUTH_SOURCES, read_truth, triad_imu, truth_on
from analysis.stages.pca import estimate_simimu


# ------------------------------------------------------------------------------ Seel stage
def flexion_given_axes(
    q_a: np.ndarray,
    q_b: np.ndarray,
    axis_a: np.ndarray,
    axis_b: np.ndarray,
    reference_axis_b: np.ndarray,
) -> np.ndarray:
    """The paper's angle calculation (eqs. 2–3, z–x–y) for given axes (e.g. Seel's).

    The axes' common sign is taken from ``reference_axis_b`` — the PCA result of the same
    trial, whose sign the truth-free rule of :func:`analysis.core.flexion.knee_flexion` decided —
    so both estimators report flexion with the same sign convention.
    """
    if float(np.dot(axis_b, reference_axis_b)) < 0:
        axis_a, axis_b = -np.asarray(axis_a), -np.asarray(axis_b)
    theta, _, _ = flexion_from_axes(
        quat_wxyz_to_matrix(q_a), quat_wxyz_to_matrix(q_b), axis_a, axis_b
    )
    return theta


def seel_subject(
    build_dir: str | Path, params: dict, manifest: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Seel et al. (2014) axis + the paper's angle on the simulated IMU ("simSeel", Table 1).

    Returns ``(per_trial, timing)``: zero-mean/absolute RMSE against both truths, the angle
    between the Seel and PCA axes (deg), and in ``timing`` the wall time of each axis
    estimate on the same samples (not deterministic: kept out of the published tables).
    """

    subject = params["subject"]
    rows, timing = [], []
    for trial in params["trials"]:
        tr = read_ingested(ingest_path(build_dir, subject, trial))
        th = triad_imu(tr, params["thigh_triad"])
        sh = triad_imu(tr, params["shank_triad"])
        ok = np.isfinite(th.gyro_rad_s).all(1) & np.isfinite(sh.gyro_rad_s).all(1)
        row = {
            "subject": subject,
            "trial": int(trial),
            "included": bool(tr.included),
            "reason": tr.reason,
        }
        try:
            t0 = time.perf_counter()
            w_rel = relative_angular_velocity(
                th.d_lab_s, sh.d_lab_s, th.gyro_rad_s, sh.gyro_rad_s, "B"
            )
            pca_axis = estimate_axis(w_rel).axis
            t_pca = time.perf_counter() - t0
            t0 = time.perf_counter()
            sr = seel_axis(
                th.gyro_rad_s[ok],
                sh.gyro_rad_s[ok],
                quat_thigh_wxyz=th.quat_wxyz[ok],
                quat_shank_wxyz=sh.quat_wxyz[ok],
            )
            t_seel = time.perf_counter() - t0
            ref = estimate_simimu(tr, params).result
            if ref is None:
                raise AxisError("PCA reference for the flexion sign failed")
            flex = flexion_given_axes(th.quat_wxyz, sh.quat_wxyz, sr.axis_A, sr.axis_B, ref.axis_B)
            row["axis_diff_pca_deg"] = float(
                np.degrees(np.arccos(min(1.0, abs(float(sr.axis_B @ pca_axis)))))
            )
            row["seel_converged"] = bool(sr.converged)
            row["error"] = ""
            timing.append(
                {
                    "subject": subject,
                    "trial": int(trial),
                    "n": int(ok.sum()),
                    "pca_s": t_pca,
                    "seel_s": t_seel,
                }
            )
        except AxisError as exc:
            flex = np.full(tr.time_s.shape, np.nan)
            row.update({"axis_diff_pca_deg": np.nan, "seel_converged": False, "error": str(exc)})
        for src in TRUTH_SOURCES:
            try:
                t_t, t_deg = read_truth(manifest, build_dir, subject, trial, src, params["side"])
                m = rmse(truth_on(tr.time_s, t_t, t_deg), flex)
            except InputError:
                m = rmse(np.full(1, np.nan), np.full(1, np.nan))
            row[f"rmse0_{src}_deg"] = m.zero_mean
            row[f"rmse_abs_{src}_deg"] = m.absolute
            row[f"n_{src}"] = m.n
        rows.append(row)
    return pd.DataFrame(rows), pd.DataFrame(timing)
