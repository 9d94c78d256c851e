"""What every stage shares: notebook set-up, the two truths, triad IMUs, result files.

Each stage notebook starts with one call, :func:`setup_subject` (per-subject stages 01-05) or
:func:`setup_pooled` (pooled stages), instead of a pasted set-up cell. Result tables are
written with :func:`~analysis.files.write_result` to the paths of :mod:`analysis.layout` and read
back with :func:`~analysis.files.read_results` (ground floor, :mod:`analysis.files`; named here
too because the notebooks import their stage API from this module).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.sensors.simimu import SimulatedIMU, simulated_imu
from analysis.errors import InputError
from analysis.files import read_results, write_result
from analysis.ingest.store import IngestedTrial
from analysis.io.manifest import manifest_file
from analysis.io.mot import read_mot
from analysis.layout import opensim_ik_path
from analysis.params import subject_schema, validate_subject_params
from analysis.report.figures import configure

__all__ = [
    "TRUTH_SOURCES",
    "ESTIMATORS",
    "setup_pooled",
    "setup_subject",
    "triad_points",
    "triad_imu",
    "read_truth",
    "truth_on",
    # the stages' result tables (analysis.files), named here for the notebooks
    "write_result",
    "read_results",
]

#: the two truths every stage reports (paper: OpenSim IK; synthetic data: also the generator)
TRUTH_SOURCES = ("opensim", "generator")
#: the two IMU paths of the paper (section 3.3): marker-triad simulated IMUs and measured IMUs
ESTIMATORS = ("simIMU", "IMU")


def setup_pooled(width: int = 160) -> None:
    """Set-up of a pooled stage notebook: figure style (:func:`analysis.report.figures.configure`)
    and pandas display options."""
    configure()
    pd.set_option("display.width", width, "display.max_columns", 30)


def setup_subject(namespace: Mapping) -> dict:
    """Set-up of a per-subject stage notebook; returns its validated subject parameters.

    ``namespace`` is the notebook's ``globals()`` after the papermill parameters cell: every key
    of :func:`analysis.params.subject_schema` is taken from it and checked (unknown values, wrong
    types: one-line :class:`~analysis.errors.InputError`).
    """
    setup_pooled()
    keys = list(subject_schema())
    missing = [k for k in keys if k not in namespace]
    if missing:
        raise InputError("notebook parameters", f"missing {', '.join(missing)}")
    return validate_subject_params({k: namespace[k] for k in keys}, "notebook parameters")


# ------------------------------------------------------------------------------ simIMU
def triad_points(tr: IngestedTrial, labels: list[str]) -> list[np.ndarray]:
    """The three (N, 3) trajectories (mm) of a triad's markers in an ingested trial."""
    missing = [lab for lab in labels if lab not in tr.labels]
    if missing:
        raise InputError(
            f"{tr.subject} trial {tr.trial}:{missing[0]}",
            f"triad marker not in the trial (available: {', '.join(tr.labels)})",
        )
    return [tr.markers_mm[:, tr.labels.index(lab), :] for lab in labels]


def triad_imu(tr: IngestedTrial, labels: list[str]) -> SimulatedIMU:
    """Simulated IMU (section 3.3) from three triad markers of an ingested trial."""
    return simulated_imu(*triad_points(tr, labels), tr.marker_rate_hz)


# ------------------------------------------------------------------------------ truth
def read_truth(
    manifest: pd.DataFrame, build_dir: str | Path, subject: str, trial: int, source: str, side: str
) -> tuple[np.ndarray, np.ndarray]:
    """Truth knee flexion (deg) and its time (s, Vicon clock) for one trial.

    ``source="opensim"``: the OpenSim IK coordinate ``knee_angle_<side>`` of
    ``build/opensim/<S>/<S>_TUG<tt>_ik.mot`` (the paper's truth); ``"generator"``: the
    generator's exact bone kinematics (``truth_mot`` row of the manifest, column
    ``knee_flexion``) — available only for synthetic data.
    """

    if source == "opensim":
        path = opensim_ik_path(build_dir, subject, trial)
        column = f"knee_angle_{side.lower()}"
    elif source == "generator":
        path = manifest_file(manifest, "truth_mot", subject, trial)
        column = "knee_flexion"
        if path is None:
            raise InputError(
                f"manifest:{subject} trial {trial}",
                "no truth_mot row (generator truth exists only for synthetic data)",
            )
    else:
        raise InputError(
            "truth_source", f"must be one of {', '.join(TRUTH_SOURCES)}, got {source!r}"
        )
    df, header = read_mot(path)
    if column not in df.columns:
        raise InputError(
            f"{path}:{column}", f"column missing (have: {', '.join(map(str, df.columns))})"
        )
    deg = df[column].to_numpy(float)
    if header.in_degrees is False:
        deg = np.rad2deg(deg)
    return df["time"].to_numpy(float), deg


def truth_on(time_s: np.ndarray, truth_t: np.ndarray, truth_deg: np.ndarray) -> np.ndarray:
    """Truth interpolated onto ``time_s`` (NaN outside its range)."""
    return np.interp(time_s, truth_t, truth_deg, left=np.nan, right=np.nan)
