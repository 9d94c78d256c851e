"""The evidence non-gait tasks carry, on the synthetic motions: the task sign rules
(analysis.core.sign.rules), the straight-leg veto of the decision (analysis.core.sign.decide) and the
motion-aware datum evidence (analysis.core.datum.evidence).

Each motion of tests/synthetic.py goes through the estimation on both paths (the paper's datum)
and the motion classifier; the truth decides which of the estimate's two signs is right (its
correlation with the truth knee angle), and each evidence is asked about the right candidate
and about the wrong one (the angle and the straight-leg angle negated: the other PCA sign).
The datum evidence is asked with the right sign and compared with the truth.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from analysis.core.datum import evidence as DE
from analysis.core.kinematics import vertical as V
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix, wrap_deg
from analysis.core.motion.classify import MotionInputs, classify_motion
from analysis.core.sign import decide as S
from analysis.core.sign import rules as R
from tests.synthetic import PATHS, estimate_path, make_motion

PLACEMENTS = ("lateral", "anterior-both")


def _task_sign_evidence(theta, tl):
    """The three task rules on one candidate angle."""
    return [
        R.thigh_inclination_sign_evidence(theta, tl),
        R.seated_knee_sign_evidence(theta, tl),
        R.landing_sign_evidence(theta, tl),
    ]


def _datum_evidence(theta, tl, vert, tilt, axis_a, axis_b, u_a, u_b):
    """The motion-aware datum evidence in auto_datum's order (analysis.core.datum.resolve._evidence)."""
    return [
        DE.quiet_upright_evidence(vert, axis_a, axis_b, u_a, u_b, tl),
        DE.walking_datum(theta, tl),
        DE.running_datum(theta, tl),
        DE.sit_to_stand_datum(theta, tl),
        DE.standing_datum(tilt, axis_a, axis_b, u_a, u_b, tl),
        DE.jump_datum(tl),
    ]


def _first_applicable(ev):
    return next((e for e in ev if e.applicable), None)


@cache
def _case(kind, path, placement="lateral"):
    h = make_motion(kind, placement, seed=3)
    est, inputs, rate = estimate_path(h, path)
    r = est.result
    theta = wrap_deg(r.flexion_deg)
    ok = np.isfinite(theta)
    right = (
        1 if np.corrcoef(np.unwrap(theta[ok], period=360.0), h["theta_deg"][ok])[0, 1] > 0 else -1
    )
    tl = classify_motion(inputs, rate)
    if path == "markers":
        vert = V.vertical_from_orientations(
            est.thigh.d_lab_s, est.shank.d_lab_s, (0.0, 0.0, 1.0), rate, "lab"
        )
        tilt = vert
    else:
        a, b = est.thigh, est.shank
        vert = V.vertical_from_accelerometers(
            a.acc_m_s2, b.acc_m_s2, a.gyro_rad_s, b.gyro_rad_s, rate
        )
        d_a, d_b = quat_wxyz_to_matrix(a.quat_wxyz), quat_wxyz_to_matrix(b.quat_wxyz)
        tilt = V.vertical_from_orientations(d_a, d_b, (0.0, 0.0, 1.0), rate, "orientation")
    return dict(h=h, est=est, inputs=inputs, rate=rate, tl=tl, s=right, theta=theta,
                vert=vert, tilt=tilt)  # fmt: skip


def _votes(c, fn):
    """(evidence for the right candidate, evidence for the wrong one)."""
    s, th = c["s"], c["theta"]
    return fn(s * th, c), fn(-s * th, c)


def _assert_right_and_wrong(e_right, e_wrong):
    assert e_right.decisive and e_right.vote == 1, e_right
    assert e_wrong.decisive and e_wrong.vote == -1, e_wrong
    assert e_right.margin == pytest.approx(e_wrong.margin, rel=1e-9)


@pytest.mark.parametrize("placement", PLACEMENTS)
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize(
    "kind", ["sts-slow", "sts-normal", "sts-fast", "squat-90", "squat-120", "tug"]
)
def test_thigh_inclination_votes_right_in_sit_to_stand_and_squats(kind, path, placement):
    c = _case(kind, path, placement)
    er, ew = _votes(c, lambda th, c: R.thigh_inclination_sign_evidence(th, c["tl"]))
    _assert_right_and_wrong(er, ew)
    assert er.margin > 0.9, er  # r: the knee and the thigh move together over ~90 deg


@pytest.mark.parametrize("placement", PLACEMENTS)
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["sts-slow", "sts-normal", "sts-fast", "tug"])
def test_seated_knee_votes_right(kind, path, placement):
    c = _case(kind, path, placement)
    er, ew = _votes(c, lambda th, c: R.seated_knee_sign_evidence(th, c["tl"]))
    _assert_right_and_wrong(er, ew)
    # seated ~92 deg, standing ~3 (the scripts); the TUG's reference is its walking (~20)
    assert 60.0 < er.margin < 100.0, er


@pytest.mark.parametrize("placement", PLACEMENTS)
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["cmj", "drop-jump"])
def test_landing_votes_right(kind, path, placement):
    c = _case(kind, path, placement)
    er, ew = _votes(c, lambda th, c: R.landing_sign_evidence(th, c["tl"]))
    _assert_right_and_wrong(er, ew)
    assert er.margin > 20.0, er  # 25 deg at touch-down to 65-70 at the bottom


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["walk", "run-3.5", "turn-in-place", "cycling"])
def test_task_rules_abstain_where_their_task_is_absent(kind, path):
    c = _case(kind, path)
    for e in _task_sign_evidence(c["s"] * c["theta"], c["tl"]):
        assert e.vote == 0 and not e.decisive, e


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["sts-fast", "sts-normal", "squat-120", "tug", "sprint-9"])
def test_straight_leg_veto_never_keeps_a_knee_far_beyond_straight(kind, path):
    """Lateral sensors, deep flexion: the wrong sign puts the knee far beyond straight. The
    straight-leg bound votes for the right candidate (+1) and against the wrong one (-1); the
    decision reads it as a veto only on the marker functional knee centre (S.VETO_SOURCES):
    a precedence winner with the vetoed sign is overruled, flagged."""
    c = _case(kind, path)
    theta0 = c["est"].result.straight_leg_deg
    geom = c["est"].geometry
    s, th = c["s"], c["theta"]
    bias = S.MAX_SENSOR_BIAS_DEG + S.GEOMETRY_ERROR_DEG
    er = R.straight_leg_bound_evidence(s * th, s * theta0, max_bias_deg=bias)
    ew = R.straight_leg_bound_evidence(-s * th, -s * theta0, max_bias_deg=bias)
    assert er.vote == 1 and ew.vote == -1 and er.decisive and ew.decisive, (er, ew)
    wrong_winner = R.SignEvidence("swing-flexion", -1, True, 30.0, "deg", "a wrong rule")
    sign, rule, confident, warns = S.combine_sign_evidence([wrong_winner, er], S._veto([er], geom))
    if path == "markers":
        assert (sign, rule, confident) == (1, "straight-leg", False)
        assert "overrules it" in warns[0]
    else:  # accelerometer joint position: a vote, never a veto
        assert (sign, rule, confident) == (-1, "swing-flexion", False)


def test_straight_leg_veto_on_the_reported_failure():
    """Issue 18's real fast sit-to-stand: the wrong sign's P2 beyond straight was -102 deg,
    its P98 within the bound: excluded with a 12-deg margin; the right sign is left."""
    rng = np.random.default_rng(0)
    flexion = np.concatenate([rng.uniform(0, 5, 400), rng.uniform(60, 108, 600)])
    bias = 5.0  # the geometric straight leg 5 deg toward flexion (lateral sensors)
    wrong = -(flexion - bias)  # d = theta - theta0 with theta0 = 0 in the wrong sign
    assert np.percentile(wrong, 2) == pytest.approx(-102.0, abs=1.0)
    e = R.straight_leg_bound_evidence(wrong, 0.0)
    assert e.vote == -1 and e.decisive and e.margin == pytest.approx(12.0, abs=1.0), e
    e = R.straight_leg_bound_evidence(-wrong, 0.0)
    assert e.vote == 1 and e.decisive, e
    assert R.straight_leg_bound_evidence(flexion * 0.5 - 20, 0.0).vote == 0  # both possible


@pytest.mark.parametrize("placement", PLACEMENTS)
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize(
    "kind, rule",
    [
        ("sts-fast", "quiet-upright"),
        ("squat-90", "quiet-upright"),
        ("cmj", "quiet-upright"),
        ("walk", "quiet-upright"),
        ("walk", "gait-extension:walking"),
        ("walk-backward", "gait-extension:walking"),
        ("tug", "gait-extension:walking"),
        ("tug", "sit-to-stand:standing"),
        ("sts-slow", "sit-to-stand:standing"),
        ("run-2.5", "gait-extension:running"),
        ("run-3.5", "gait-extension:running"),
        ("run-5.0", "gait-extension:running"),
        ("sprint-9", "gait-extension:running"),
        ("sts-normal", "standing"),
    ],
)
def test_datum_evidence_within_its_uncertainty_of_the_truth(kind, rule, path, placement):
    c = _case(kind, path, placement)
    s = c["s"]
    r, g = c["est"].result, c["est"].geometry
    ev = _datum_evidence(
        s * c["theta"], c["tl"], c["vert"], c["tilt"], s * r.axis_A, s * r.axis_B, g.u_a, g.u_b
    )
    e = next(x for x in ev if x.rule == rule)
    assert e.applicable, e
    out = wrap_deg(s * c["theta"] - e.value_deg)
    offset = float(np.nanmean(wrap_deg(out - c["h"]["theta_deg"])))
    print(
        f"\n{kind} {path} {placement} {rule}: offset {offset:+.1f} deg (+-{e.uncertainty_deg:.1f})"
    )
    assert abs(offset) <= 2.0 * e.uncertainty_deg, (offset, e)


@pytest.mark.parametrize("path", PATHS)
def test_relaxed_standing_says_what_made_its_samples_upright(path):
    """The relaxed standing evidence takes its upright samples from the motion classes, not from
    the joint geometry's test: its detail says so, and does not claim a geometry is missing."""
    c = _case("sts-normal", path)
    s, r, g = c["s"], c["est"].result, c["est"].geometry
    assert g.u_a is not None and g.u_b is not None
    e = DE.standing_datum(c["tilt"], s * r.axis_A, s * r.axis_B, g.u_a, g.u_b, c["tl"])
    assert e.applicable, e
    assert "upright by the motion classes' standing" in e.detail
    assert "no joint geometry" not in e.detail


def test_the_running_prior_is_the_calibrated_constant():
    """No cadence dependence (the real 5 m/s run contradicts the earlier rising table), and a
    one-sigma above the confident bound: a running datum is always flagged."""
    c = np.linspace(100.0, 300.0, 41)
    np.testing.assert_array_equal(DE.running_min_flexion_deg(c), DE.RUN_EXTENSION_DEG)
    assert DE.RUN_EXTENSION_SD_DEG > 5.0


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["cmj", "drop-jump"])
def test_a_jump_alone_abstains_for_the_datum_and_is_flagged(kind, path):
    c = _case(kind, path)
    tl, inp, rate = c["tl"], c["inputs"], c["rate"]
    win = [w for w in tl.windows if w[2] == "jump"]
    a, b = int(win[0][0] * rate), int(win[0][1] * rate)

    def cut(x):
        return None if x is None else (x[a:b] if np.ndim(x) and np.shape(x)[0] == inp.n else x)

    sl = MotionInputs(**{k: cut(getattr(inp, k)) for k in MotionInputs.__dataclass_fields__})
    tl2 = classify_motion(sl, rate)
    assert tl2.seconds("jump") > 0.8 * (b - a) / rate, tl2.windows
    s, r, g = c["s"], c["est"].result, c["est"].geometry
    vert, tilt = (replace(v, up_a=v.up_a[a:b], up_b=v.up_b[a:b], quiet=v.quiet[a:b])
                  for v in (c["vert"], c["tilt"]))  # fmt: skip
    ev = _datum_evidence(
        s * c["theta"][a:b], tl2, vert, tilt, s * r.axis_A, s * r.axis_B, g.u_a, g.u_b
    )
    assert _first_applicable(ev) is None, [e for e in ev if e.applicable]
    jump = ev[-1]
    assert jump.rule == "jump" and jump.n >= 1 and "flagged" in jump.detail
    # the whole recording has quiet standing: that decides, the jump evidence still abstains
    full = _datum_evidence(
        s * c["theta"], tl, c["vert"], c["tilt"], s * r.axis_A, s * r.axis_B, g.u_a, g.u_b
    )
    assert _first_applicable(full).rule == "quiet-upright" and not full[-1].applicable


def test_rule_names_are_known_to_the_combination_tables():
    c = _case("tug", "markers")
    ev = _task_sign_evidence(c["theta"], c["tl"])
    names = {e.rule for e in ev}
    assert names <= set(S.DECISIVE_MARGIN) and names <= set(S.KEPT_BECAUSE)
    assert names <= set(S.PRECEDENCE) and {e.unit for e in ev} <= {"r", "deg"}


def test_the_walking_datum_reads_the_strides_of_a_stepped_turn():
    """A timed up-and-go's walks are split by the turn into short walking windows with one
    whole stride each; the turn's steps are strides too, so the walking datum reads them (the
    cohort's trials fell back to the flagged most-extended rule without them)."""
    from analysis.core.motion.classify import CODE, MotionTimeline

    rate, stride_s = 100.0, 1.1
    t = np.arange(int(12.0 * rate)) / rate
    stance_min_deg = 7.0  # the angle's stance extension in this datum
    theta = stance_min_deg + 27.5 * (1.0 - np.cos(2.0 * np.pi * t / stride_s))
    peaks = np.arange(0.55, 12.0, stride_s)  # mid swing: the angle's maxima
    codes = np.full(t.size, CODE["walking"], np.int8)
    codes[(t >= 2.5) & (t < 9.5)] = CODE["turn"]
    walk_only = MotionTimeline(rate, codes.copy(), (), {"swing_peak_s": tuple(peaks)})
    codes_all_walk = np.full(t.size, CODE["walking"], np.int8)
    every = MotionTimeline(rate, codes_all_walk, (), {"swing_peak_s": tuple(peaks)})

    ev = DE.walking_datum(theta, walk_only)
    ref = DE.walking_datum(theta, every)
    assert ev.applicable and ev.n >= 8, ev.detail  # 2 walking + 6 turn strides
    assert ev.n == ref.n  # every whole stride of the recording, walking or turning
    assert ev.value_deg == pytest.approx(stance_min_deg - DE.WALK_EXTENSION_DEG, abs=0.05)
