"""The real 5 m/s run cut into the short runs a lab records overground, both paths.

A run or a sprint across a lab's capture volume lasts 1-2 s: one or two swings of each leg, so
the classes may see a lone swing and no stride (``docs/motion.md``, "Lone running swings").
``analysis.evaluate.cropped`` cuts ``run0500cms`` (2.3 s, every triad of
``data/realdata/leg_trials.csv`` and ``other_triads.csv``) into windows of 0.8 s (one swing
of each leg) and 1.2 s at four starts, each run as a file of its own. Bounds: the annotation's
running on at least 80 % of the scored samples (a bout of strides reaches half a stride past
its outer swing peaks, so a cut that ends or starts with a third of a stride leaves it
unknown: 94 of the 96 cases reach 90 %, the other two 83 %), the running datum (never
confident) within
twice its stated uncertainty, and the sign of the other real-data tests. Before lone running
swings, such windows read "walking", "unknown" or "squat", and their datums came from the
most-extended posture or the geometry; on a sprint, whose knee stays ~28 deg flexed at its
most extended (issue 18's held-out sprint), the most-extended rule's +-10.5 deg does not cover
that. Skips with a reason without ``../shared``.
"""

from __future__ import annotations

import functools

import pandas as pd
import pytest

from analysis.evaluate import (
    ANNOTATION_CSV,
    both_leg_trial_tables,
    cropped,
    evaluate_leg_trial,
)
from tests.test_realdata_motion import REPO, SHARED
from tests.test_realdata_motion import pytestmark as pytestmark  # the same real-data skip

TRIAL = "run0500cms"
RUNS = both_leg_trial_tables(REPO)
RUNS = RUNS[RUNS.trial == TRIAL].reset_index(drop=True)
WINDOWS = pd.read_csv(REPO / ANNOTATION_CSV)
WINDOWS = WINDOWS[WINDOWS.trial == TRIAL]
#: (length s, start s) of each cut
CUTS = [(length, start) for length in (0.8, 1.2) for start in (0.0, 0.3, 0.6, 0.9)]

CASES = [
    pytest.param(
        i, length, start, path,
        id=f"{r.leg}-{r.thigh.replace(' ', ',')}-{length:.1f}s-from-{start:.1f}-{path}",
    )
    for i, r in enumerate(RUNS.itertuples())
    for length, start in CUTS
    for path in ("markers", "imu")
]  # fmt: skip


@functools.cache
def _result(i: int, length: float, start: float, path: str) -> dict:
    row = RUNS.iloc[i]
    cut = cropped(start, start + length)
    return evaluate_leg_trial(SHARED, row, path, WINDOWS, markers_transform=cut)


def test_every_triad_of_the_run_is_cut():
    assert len(RUNS) == 6 and set(RUNS.leg) == {"r", "l"}
    assert set(WINDOWS.label) == {"running"}


@pytest.mark.parametrize("i,length,start,path", CASES)
def test_a_short_run_is_running(i, length, start, path):
    r = _result(i, length, start, path)
    assert r["label_agreement"] >= 0.8, r


@pytest.mark.parametrize("i,length,start,path", CASES)
def test_a_short_run_has_the_running_datum_within_twice_its_uncertainty(i, length, start, path):
    r = _result(i, length, start, path)
    assert r["datum_rule"] == "gait-extension:running", r
    assert abs(r["datum_error_deg"]) <= 2.0 * r["datum_uncertainty_deg"], r
    assert not r["datum_confident"], r


@pytest.mark.parametrize("i,length,start,path", CASES)
def test_a_short_run_has_the_sign_right_or_not_stated_confident(i, length, start, path):
    r = _result(i, length, start, path)
    if path == "markers":
        assert r["sign_right"], r
    else:
        assert r["sign_right"] or not r["sign_confident"], r
