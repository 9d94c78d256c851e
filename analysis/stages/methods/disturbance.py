"""Stage 10, the room's magnetic disturbance scaled up (the paper's conclusion, section 5).

The cohort generator's ``magfield.disturbance_scale`` (or the dipole moments when the generator
has no such key) is scaled, a few trials are generated again, and each orientation source's IMU
error against the generator truth is measured (:func:`disturbance_curve`,
:func:`disturbance_table`).
"""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.estimate import flexion_from_imus
from analysis.core.kinematics.metrics import rmse
from analysis.core.options import MethodOptions
from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import AxisError, InputError
from analysis.ingest.store import IngestedTrial
from analysis.stages.common import read_truth, truth_on
from analysis.stages.methods.trials import on_frames, raw_imu

__all__ = ["scaled_params", "disturbance_curve", "disturbance_table"]


def scaled_params(cohort_params: dict, scale: float) -> dict:
    """A copy of the cohort parameters with the room disturbance scaled by ``scale``: the
    generator's ``magfield.disturbance_scale`` when the parameters have it, else every dipole
    moment (the same field either way: the disturbance is linear in the moments)."""
    p = copy.deepcopy(cohort_params)
    mag = p["magfield"]
    if "disturbance_scale" in mag:
        mag["disturbance_scale"] = float(scale) * float(mag["disturbance_scale"])
    else:
        for d in mag["dipoles"]:
            d["moment_am2"] = [float(scale) * float(m) for m in d["moment_am2"]]
    return p


def disturbance_curve(
    cohort_params: dict,
    subject_params: dict[str, dict],
    trials: list[int],
    scales: list[float],
    root: str | Path,
    orientations: tuple[str, ...] = ORIENTATIONS,
    jobs: int = 1,
) -> pd.DataFrame:
    """Measured-IMU zero-mean RMSE (PCA axis, generator truth) as the room's magnetic
    disturbance is scaled (``scales``; 1 = the cohort's room), per orientation source.

    For each scale the cohort generator writes the given subjects' ``trials`` (no static
    trials) into a temporary folder, the ingest synchronises them
    (:func:`analysis.ingest.trial.ingest_trial`; its exclusions are ignored here: a diverging
    onboard orientation is the effect being measured), and each orientation source runs on the
    raw recording inside the trial bounds. One worker process per scale up to ``jobs`` (the
    result does not depend on it). Returns one row per scale x subject x trial x orientation.
    """
    from concurrent.futures import ProcessPoolExecutor

    tasks = [(cohort_params, subject_params, trials, s, str(root), orientations) for s in scales]
    if jobs <= 1:
        parts = [_disturbance_at(t) for t in tasks]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            parts = list(ex.map(_disturbance_at, tasks))
    return pd.DataFrame([r for part in parts for r in part])


def _disturbance_at(args) -> list[dict]:
    """One scale of :func:`disturbance_curve` (picklable task)."""
    from analysis.cohort.generate import GenerateRun, generate_cohort
    from analysis.ingest.trial import ingest_trial
    from analysis.io.manifest import read_manifest
    from analysis.stages.ingest import ingest_options

    cohort_params, subject_params, trials, scale, root, orientations = args
    p = scaled_params(cohort_params, scale)
    rows = []
    with tempfile.TemporaryDirectory(prefix="methods_dist_") as d:
        data, man_path = Path(d) / "data", Path(d) / "data" / "manifest.csv"
        generate_cohort(
            p,
            out=data,
            manifest=man_path,
            subjects=list(subject_params),
            trials=trials,
            run=GenerateRun(jobs=1, progress=False, root=root, static=False),
        )
        man = read_manifest(man_path)
        for subject, sp in subject_params.items():
            for trial in trials:
                tr = ingest_trial(man, subject, trial, ingest_options(sp))
                rows += _disturbed_rows(man, tr, sp, scale, orientations)
    return rows


def _disturbed_rows(man, tr: IngestedTrial, params: dict, scale: float, orientations) -> list:
    """Rows of :func:`disturbance_curve` for one generated trial."""
    base = {"scale": float(scale), "subject": tr.subject, "trial": int(tr.trial)}
    t_t, t_deg = read_truth(man, None, tr.subject, tr.trial, "generator", params["side"])
    truth = truth_on(tr.time_s, t_t, t_deg)
    raw = raw_imu(man, tr, params) if np.isfinite(tr.start_s) else None
    out = []
    for orientation in orientations:
        row = {**base, "orientation": orientation, "ingest_reason": tr.reason}
        if raw is None:
            out.append({**row, "rmse0_deg": np.nan, "error": tr.reason or "no sync/bounds"})
            continue
        try:
            est = flexion_from_imus(
                raw["thigh"],
                raw["shank"],
                MethodOptions(frame=params["frame"], orientation=orientation),
                span_s=(tr.start_s, tr.end_s),
                where=f"{tr.subject} trial {tr.trial}",
            )
        except (AxisError, InputError) as exc:
            out.append({**row, "rmse0_deg": np.nan, "error": str(exc)})
            continue
        flex = on_frames(tr.time_s, est.time_s, est.result.flexion_deg)
        out.append({**row, "rmse0_deg": rmse(truth, flex).zero_mean, "error": ""})
    return out


def disturbance_table(curve: pd.DataFrame) -> pd.DataFrame:
    """The disturbance curve as a table: per scale the number of trials and each orientation
    source's median zero-mean RMSE (deg, generator truth), with its change from the
    undisturbed room (scale 0) when that scale was run."""
    if curve.empty:
        return pd.DataFrame(columns=["scale", "n_trials", *ORIENTATIONS])
    med = curve.pivot_table(
        index="scale", columns="orientation", values="rmse0_deg", aggfunc="median"
    )
    med = med.reindex(columns=[o for o in ORIENTATIONS if o in med.columns])
    out = med.reset_index()
    out.columns.name = None
    n = curve.groupby("scale")[["subject", "trial"]].apply(lambda g: len(g.drop_duplicates()))
    out.insert(1, "n_trials", n.reindex(out.scale).to_numpy())
    if 0.0 in med.index:
        for o in med.columns:
            out[f"{o} change from 0"] = (med[o] - med.loc[0.0, o]).to_numpy()
    return out
