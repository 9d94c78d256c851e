"""Marker files of any format: one reader that dispatches on the name (C3D, TRC, BIDS-Motion).

Returns :class:`MarkerData` (mm, lab frame as stored, NaN gaps) from
:func:`analysis.io.c3d.read_c3d`, :func:`analysis.io.trc.read_trc` or, for a BIDS-Motion
``*_motion.tsv``, :func:`analysis.io.bids.motion_markers` (its ``POS`` channels, one marker
per ``tracked_point``). This module is where code
outside :mod:`analysis.io` imports the shared reading pieces from: :class:`MarkerData` (with
label resolution, :meth:`MarkerData.resolve_label` / :meth:`MarkerData.resolve_labels`),
:class:`ReadWarning` (legal but unusual files, also listed in ``MarkerData.notes``). The
atomic writers and :func:`~analysis.files.check_input_file` live on the ground floor,
:mod:`analysis.files`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.files import check_input_file
from analysis.io._common import (
    MarkerData,
    ReadWarning,
)
from analysis.io.bids import motion_markers, read_motion
from analysis.io.c3d import read_c3d
from analysis.io.trc import read_trc

__all__ = [
    "MarkerData",
    "ReadWarning",
    "gap_statistics",
    "read_markers",
]


def read_markers(path: str | Path) -> MarkerData:
    """Read a marker file, choosing the reader by extension (``.c3d`` or ``.trc``) or, for a
    BIDS-Motion ``*_motion.tsv``, its ``POS`` channels (:func:`analysis.io.bids.motion_markers`).

    Positions come back in millimetres whatever the file's units (docs/architecture.md).
    InputError for a missing file, a directory or any other extension.
    """
    p = check_input_file(path)
    ext = p.suffix.lower()
    if p.name.endswith("_motion.tsv"):
        return motion_markers(read_motion(p))
    if ext == ".c3d":
        return read_c3d(p)
    if ext == ".trc":
        return read_trc(p)
    raise InputError(
        p,
        f"unsupported marker file type {ext or '(no extension)'!r}; expected .c3d, .trc or a BIDS-Motion _motion.tsv",
    )


def gap_statistics(marker_data: MarkerData) -> pd.DataFrame:
    """Per-marker gap summary (input to the gap filling of paper section 3.2).

    A frame is missing when any coordinate is NaN. Returns a DataFrame indexed by
    nothing special, one row per label in file order, columns ``label``, ``n_frames``,
    ``n_missing`` (missing frames), ``n_gaps`` (runs of consecutive missing frames),
    ``longest_gap_frames`` (0 when none) and ``longest_gap_s``.
    """
    missing = np.isnan(marker_data.points_mm).any(axis=2)  # (N, M)
    n, m = missing.shape
    pad = np.zeros((1, m), dtype=bool)
    edges = np.diff(np.concatenate([pad, missing, pad]).astype(np.int8), axis=0)  # (N+1, M)
    starts_t, starts_m = np.nonzero(edges == 1)
    ends_t, ends_m = np.nonzero(edges == -1)
    # np.nonzero is row-major (time first); sort by marker then time to pair runs
    o_s = np.lexsort((starts_t, starts_m))
    o_e = np.lexsort((ends_t, ends_m))
    run_m = starts_m[o_s]
    run_len = ends_t[o_e] - starts_t[o_s]
    n_gaps = np.bincount(run_m, minlength=m)
    longest = np.zeros(m, dtype=np.int64)
    if run_len.size:
        np.maximum.at(longest, run_m, run_len)
    return pd.DataFrame(
        {
            "label": list(marker_data.labels),
            "n_frames": np.full(m, n, dtype=np.int64),
            "n_missing": missing.sum(axis=0).astype(np.int64),
            "n_gaps": n_gaps.astype(np.int64),
            "longest_gap_frames": longest,
            "longest_gap_s": longest / marker_data.rate_hz,
        }
    )
