"""The motion classes, the sign and the datum on real non-gait recordings, both paths.

Data: ``../shared/realdata/addbiomechanics-expert1`` and ``-expert2`` (AddBiomechanics,
GPL-3.0 with a data-sharing clause; see that folder's README): real marker trials of
sit-to-stand, squats, drop jumps, short walks and running, with an expert's OpenSim IK as the
reference. ``analysis/evaluate.py`` runs each leg-trial on the marker path and, as virtual
IMUs, on the IMU path; ``bench/realdata_eval.py`` writes the same table into ``build/bench``.
Every test skips with a reason when ``../shared`` is absent.

Each bound is the issue's (docs/motion.md, "Checked on real recordings"). A leg-trial that
does not meet one yet is listed in ``KNOWN_GAPS`` with the reason, as a strict expected
failure: it fails the suite the day it starts to pass, so the list cannot go stale.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.evaluate import (
    ANNOTATION_CSV,
    LEG_TRIALS_CSV,
    annotation_table,
    evaluate_leg_trial,
    read_leg_trials,
)

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "realdata"
pytestmark = [
    pytest.mark.realdata,
    pytest.mark.skipif(
        not (SHARED / "addbiomechanics-expert1").is_dir(),
        reason=f"real data folder {SHARED / 'addbiomechanics-expert1'} is absent",
    ),
]
TRIALS = read_leg_trials(REPO / LEG_TRIALS_CSV)
CASES = [(r.trial, r.leg, path) for r in TRIALS.itertuples() for path in ("markers", "imu")]

#: (trial, leg, path, bound) -> why it does not hold yet. Empty since the passages stopped
#: extending into a seat on the thigh's motion (the right leg of STSAsym1 was 88 % on both
#: paths: its thigh turns on the seat with the trunk before seat-off; docs/motion.md)
KNOWN_GAPS: dict[tuple[str, str, str, str], str] = {}


@functools.cache
def _result(trial: str, leg: str, path: str) -> dict:
    row = next(r for r in TRIALS.itertuples() if r.trial == trial and r.leg == leg)
    windows = pd.read_csv(REPO / ANNOTATION_CSV)
    w = windows[(windows.folder == row.folder) & (windows.trial == row.trial)]
    return evaluate_leg_trial(SHARED, row, path, w)


def _gap(request, trial, leg, path, bound):
    why = KNOWN_GAPS.get((trial, leg, path, bound))
    if why:
        request.applymarker(pytest.mark.xfail(reason=why, strict=True))


def test_committed_annotation_is_the_rule_applied_to_the_ik():
    """data/realdata/annotation.csv is what analysis/opensim/annotation.py makes of the .mot
    files (``bench/realdata_eval.py --annotate`` rewrites it)."""
    committed = pd.read_csv(REPO / ANNOTATION_CSV)
    fresh = annotation_table(SHARED, TRIALS)
    pd.testing.assert_frame_equal(committed, fresh, check_dtype=False)


@pytest.mark.parametrize("trial,leg,path", CASES)
def test_sign_right(trial, leg, path, request):
    _gap(request, trial, leg, path, "sign")
    assert _result(trial, leg, path)["sign_right"]


@pytest.mark.parametrize("trial,leg,path", CASES)
def test_absolute_angle_right_or_flagged_with_its_error_covered(trial, leg, path, request):
    """Absolute RMSE <= 5 deg, or the datum is not confident and its stated one-sigma
    uncertainty covers its error; never off by more than twice the stated uncertainty."""
    _gap(request, trial, leg, path, "datum")
    r = _result(trial, leg, path)
    err, unc = abs(r["datum_error_deg"]), r["datum_uncertainty_deg"]
    assert r["abs_rmse_deg"] <= 5.0 or (not r["datum_confident"] and err <= unc), r
    assert not err > 2.0 * unc, r  # NaN uncertainty (no datum) passes: nothing was claimed
    assert not (r["datum_confident"] and unc > 5.0), r


@pytest.mark.parametrize("trial,leg,path", CASES)
def test_motion_classes_agree_with_the_annotation(trial, leg, path, request):
    _gap(request, trial, leg, path, "labels")
    r = _result(trial, leg, path)
    assert r["label_agreement"] >= 0.90, (r["label_agreement"], r["label_confusion"])


def test_the_agreement_measure_sees_a_wrong_timeline():
    """label_agreement scores a timeline that is all 'unknown' as 0 and the reference as 1."""
    from analysis.core.motion.features import CODE
    from analysis.evaluate import label_agreement
    from analysis.opensim.annotation import ANNOTATION_LABELS

    ref = np.repeat([ANNOTATION_LABELS.index("sitting"), ANNOTATION_LABELS.index("rising")], 100)
    same = np.repeat([CODE["sitting"], CODE["sit-to-stand"]], 100)
    assert label_agreement(same, ref, 100.0)[0] == 1.0
    assert label_agreement(np.zeros(200, int), ref, 100.0)[0] == 0.0
