"""The bounds of tests/test_realdata_motion.py with other triads of the same clusters.

``data/realdata/other_triads.csv`` lists every leg-trial of ``../shared/realdata/
addbiomechanics-*`` again with three other triads per leg (expert 1: other cluster markers,
or the same in another order) and two reorderings per leg (the run): another sensor frame,
origin and position on the same segment, on both paths. A rule that held only for the one
triad per leg of the first table would fail here (the walks' lone swings, the sit-to-stand's
and the squats' long axes, the drop jumps' datum did, docs/motion.md "Other cluster
triads"). The exceptions are the first table's (``KNOWN_GAPS`` there: a class boundary the
annotation rule cannot tell), whichever triad. Skips with a reason without ``../shared``.
"""

from __future__ import annotations

import functools

import pandas as pd
import pytest

from analysis.evaluate import ANNOTATION_CSV, OTHER_TRIADS_CSV, evaluate_leg_trial, read_leg_trials
from tests.test_realdata_motion import KNOWN_GAPS, REPO, SHARED
from tests.test_realdata_motion import pytestmark as pytestmark  # the same real-data skip

OTHER = read_leg_trials(REPO / OTHER_TRIADS_CSV)
CASES = [
    pytest.param(
        i,
        path,
        id=f"{r.trial}-{r.leg}-{r.thigh.replace(' ', ',')}-{r.shank.replace(' ', ',')}-{path}",
    )
    for i, r in enumerate(OTHER.itertuples())
    for path in ("markers", "imu")
]


@functools.cache
def _result(i: int, path: str) -> dict:
    row = OTHER.iloc[i]
    windows = pd.read_csv(REPO / ANNOTATION_CSV)
    w = windows[(windows.folder == row.folder) & (windows.trial == row.trial)]
    return evaluate_leg_trial(SHARED, row, path, w)


def _gap(request, i, path, bound):
    row = OTHER.iloc[i]
    why = KNOWN_GAPS.get((row.trial, row.leg, path, bound))
    if why:
        reason = f"the first table's exception, whatever the triad (there: {why})"
        request.applymarker(pytest.mark.xfail(reason=reason, strict=True))


def test_the_other_triads_are_other_triads():
    """Each row differs from the first table's triads of its leg-trial, and no row repeats."""
    from analysis.evaluate import LEG_TRIALS_CSV

    first = read_leg_trials(REPO / LEG_TRIALS_CSV).set_index(["trial", "leg"])
    for r in OTHER.itertuples():
        f = first.loc[(r.trial, r.leg)]
        assert (r.thigh, r.shank) != (f.thigh, f.shank), r
    assert not OTHER.duplicated(["trial", "leg", "thigh", "shank"]).any()


@pytest.mark.parametrize("i,path", CASES)
def test_sign_right(i, path, request):
    _gap(request, i, path, "sign")
    assert _result(i, path)["sign_right"]


@pytest.mark.parametrize("i,path", CASES)
def test_absolute_angle_right_or_flagged_with_its_error_covered(i, path, request):
    _gap(request, i, path, "datum")
    r = _result(i, path)
    err, unc = abs(r["datum_error_deg"]), r["datum_uncertainty_deg"]
    assert r["abs_rmse_deg"] <= 5.0 or (not r["datum_confident"] and err <= unc), r
    assert not err > 2.0 * unc, r
    assert not (r["datum_confident"] and unc > 5.0), r


@pytest.mark.parametrize("i,path", CASES)
def test_motion_classes_agree_with_the_annotation(i, path, request):
    _gap(request, i, path, "labels")
    r = _result(i, path)
    assert r["label_agreement"] >= 0.90, (r["label_agreement"], r["label_confusion"])
