"""The real sit-to-stand and squat trials cut to single cycles, both paths.

Many labs record one repetition per file: one rise from a chair, one sit, one squat, a few
seconds each. ``analysis.evaluate.single_cycles`` cuts every sit-to-stand and squat trial of
``data/realdata/leg_trials.csv`` and ``other_triads.csv`` into those cycles (from the
annotation), and each is run as a file of its own. The bounds are the other real-data tests' on the sign and the datum; the
motion classes are not bounded here (a cycle holds a few tenths of a second of each class,
and the 0.15-s scoring margin at each change leaves little to score). Before the
most-extended fallback needed an upright class, four single rises with weak legs, which the
classes find seated and "unknown" only, took a knee that never straightened (24-39 deg) as
straight, while stating +-10.5 deg (docs/motion.md, "Single cycles"). One known failure
(``KNOWN``, strict xfail): an other triad's first squat on the IMU path, whose sign is wrong
(stated not confident), so its datum error is the flipped waveform's. Skips with a reason
without ``../shared``.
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
    single_cycles,
)
from tests.test_realdata_motion import REPO, SHARED
from tests.test_realdata_motion import pytestmark as pytestmark  # the same real-data skip

TRIALS = both_leg_trial_tables(REPO)
WINDOWS = pd.read_csv(REPO / ANNOTATION_CSV)


def _windows(row) -> pd.DataFrame:
    return WINDOWS[(WINDOWS.folder == row.folder) & (WINDOWS.trial == row.trial)]


CASES = [
    pytest.param(
        i, a, b, path, id=f"{r.trial}-{r.leg}-{r.thigh.replace(' ', ',')}-{name}-{a:.2f}-{path}"
    )
    for i, r in enumerate(TRIALS.itertuples())
    for name, a, b in single_cycles(_windows(r))
    for path in ("markers", "imu")
]


#: (trial, leg, thigh triad, cycle start s, path, bound) -> why it fails
KNOWN = {
    ("squatsAsym1", "l", "L_thigh2 L_thigh3 L_thigh4", 0.0, "imu", "datum"): (
        "the accelerometer joint centre tilts the thigh's long axis by 30 deg, so the classes "
        "find no squat (0.6 s standing, the rest unknown) and the sign falls back to the "
        "straight-leg median, wrong and not confident: the datum error (59 deg at +-5.1) is "
        "that of the flipped waveform; the standing datum itself is right (0 at 3 deg of IK)"
    ),
}


def _known(request, i, a, path, bound):
    row = TRIALS.iloc[i]
    why = KNOWN.get((row.trial, row.leg, row.thigh, a, path, bound))
    if why:
        request.applymarker(pytest.mark.xfail(reason=why, strict=True))


@functools.cache
def _result(i: int, a: float, b: float, path: str) -> dict:
    row = TRIALS.iloc[i]
    return evaluate_leg_trial(SHARED, row, path, _windows(row), markers_transform=cropped(a, b))


def test_every_sit_to_stand_and_squat_trial_has_single_cycles():
    trials = {TRIALS.iloc[p.values[0]].trial for p in CASES}
    assert trials == {"STSAsym1", "STSweakLegs1", "squatsAsym1"}
    assert len(CASES) == 2 * 168


@pytest.mark.parametrize("i,a,b,path", CASES)
def test_sign_right_or_not_stated_confident(i, a, b, path):
    r = _result(i, a, b, path)
    if path == "markers":
        assert r["sign_right"], r
    else:  # the virtual IMUs' accelerometer joint centre can be far off on a short cycle
        assert r["sign_right"] or not r["sign_confident"], r


@pytest.mark.parametrize("i,a,b,path", CASES)
def test_datum_error_within_twice_its_stated_uncertainty(i, a, b, path, request):
    _known(request, i, a, path, "datum")
    r = _result(i, a, b, path)
    err, unc = abs(r["datum_error_deg"]), r["datum_uncertainty_deg"]
    assert not err > 2.0 * unc, r
    assert not (r["datum_confident"] and err > 5.0), r
