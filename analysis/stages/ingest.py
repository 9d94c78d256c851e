"""Stage 01, ingest (sections 3.2-3.3): a subject's parameters file mapped onto the ingest's
options, the ingest run (:mod:`analysis.ingest.trial`), and the head-velocity series of the
trial-bounds figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.core.kinematics.filtering import filter_markers
from analysis.errors import InputError
from analysis.ingest import trial as ingest_trials
from analysis.ingest.detectors import DEFAULT_PARAMS
from analysis.io.manifest import manifest_file, read_manifest
from analysis.io.markers import read_markers

__all__ = ["ingest_options", "ingest_subject", "raw_head_velocity"]


# ------------------------------------------------------------------------------ ingest stage
def ingest_options(params: dict) -> dict:
    """Map a subject's parameters file onto :data:`analysis.ingest.detectors.DEFAULT_PARAMS` keys.

    ``lowpass_order`` is the paper's effective order of the zero-phase filter: a design of
    order ``lowpass_order / 2`` run forward and backward (sosfiltfilt).
    """
    if params["lowpass_order"] % 2:
        raise InputError(
            "lowpass_order",
            f"must be even (zero-phase = order/2 forward + backward), got {params['lowpass_order']}",
        )

    out = {
        "lowpass_hz": float(params["lowpass_hz"]),
        "filter_order_single_pass": int(params["lowpass_order"]) // 2,
        "gap_fill_max_frames": int(params["gap_fill_max_frames"]),
        "analysed_trials": [int(t) for t in params["trials"]],
    }
    # the subject's file overrides the subjects table of the data where the ingest allows it
    for key in (
        "side",
        "sync",
        "imu_thigh_label",
        "imu_shank_label",
        "thigh_triad",
        "shank_triad",
        "imu_orientation",
    ):
        if key in DEFAULT_PARAMS:
            out[key] = params[key]
    return out


def ingest_subject(manifest_path: str | Path, build_dir: str | Path, params: dict):
    """Ingest stage for one subject (sections 3.2–3.3): see :func:`analysis.ingest.trial.ingest_subject`."""

    return ingest_trials.ingest_subject(
        manifest_path, params["subject"], ingest_options(params), out_dir=Path(build_dir) / "ingest"
    )


def raw_head_velocity(
    manifest_path: str | Path, subject: str, trial: int, label: str = "HEAD"
) -> pd.DataFrame:
    """Vertical velocity (mm/s) of the head marker over the whole recording (for the bounds plot)."""

    man = read_manifest(manifest_path)  # resolves relative paths against the manifest's folder
    md = read_markers(manifest_file(man, "markers_c3d", subject, trial))
    z = filter_markers(md.marker(label)[:, None, :], md.rate_hz)[:, 0, 2]
    return pd.DataFrame({"time_s": md.time_s, "vz_mm_s": np.gradient(z, 1.0 / md.rate_hz)})
