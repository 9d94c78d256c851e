"""Stage 04, Seel et al. (2014) axis + the paper's angle on the simulated IMU ("simSeel",
Table 1, section 4.1), through the one estimation path.

Each trial's triads go through :func:`analysis.core.estimate.flexion_from_triads` with
``MethodOptions(axis="seel", datum="paper")``, the CLI's ``--markers ... --axis seel``: the
simulated IMUs, the PCA of the same samples for the truth-free flexion sign, Seel's axis in
its place with that sign (eqs. 2-3), in the paper's datum as the PCA stage's ``simIMU``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.estimate import flexion_from_triads
from analysis.core.kinematics.metrics import rmse
from analysis.core.options import MethodOptions
from analysis.errors import AxisError, InputError
from analysis.ingest.store import read_ingested
from analysis.layout import ingest_path
from analysis.stages.common import TRUTH_SOURCES, read_truth, triad_points, truth_on

__all__ = ["seel_subject", "seel_trial"]


def seel_trial(tr, params: dict):
    """The Seel axis and the paper's angle on one ingested trial's simulated IMUs (module
    docstring): :class:`analysis.core.estimate.TriadFlexion` of
    ``MethodOptions(frame=params["frame"], axis="seel", datum="paper")``. Raises
    :class:`~analysis.errors.AxisError` or :class:`~analysis.errors.InputError` as the one path
    does."""
    where = f"{tr.subject} trial {tr.trial}"
    opts = MethodOptions(frame=params["frame"], axis="seel", datum="paper")
    thigh = triad_points(tr, params["thigh_triad"])
    shank = triad_points(tr, params["shank_triad"])
    return flexion_from_triads(thigh, shank, tr.marker_rate_hz, opts, where=where)


def seel_subject(
    build_dir: str | Path, params: dict, manifest: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Seel et al. (2014) axis + the paper's angle on the simulated IMU ("simSeel", Table 1).

    Returns ``(per_trial, timing)``: zero-mean/absolute RMSE against both truths, the angle
    between the Seel and PCA axes in the shank frame (deg, ``axis_diff_pca_deg``), whether
    Seel's search converged, and in ``timing`` the wall time of each trial's estimate through
    the one path (:func:`seel_trial`; not deterministic: kept out of the published tables).
    """
    subject = params["subject"]
    rows, timing = [], []
    for trial in params["trials"]:
        tr = read_ingested(ingest_path(build_dir, subject, trial))
        row = {
            "subject": subject,
            "trial": int(trial),
            "included": bool(tr.included),
            "reason": tr.reason,
        }
        try:
            t0 = time.perf_counter()
            est = seel_trial(tr, params)
            t_seel = time.perf_counter() - t0
            flex = est.result.flexion_deg
            row["axis_diff_pca_deg"] = float(est.axis_quality["pca_axis_angle_deg"]["B"])
            row["seel_converged"] = bool(est.axis_quality["converged"])
            row["error"] = ""
            timing.append(
                {"subject": subject, "trial": int(trial), "n": est.n_usable, "seel_s": t_seel}
            )
        except (AxisError, InputError) as exc:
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
