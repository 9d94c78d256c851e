"""Truth-free flexion sign rules (analysis.core.sign.decide) on physically coordinated synthetic legs,
and on trials of a synthetic cohort generated with another seed than the default.

The generator (tests/synthetic.py, make_leg) is independent of the method: a sagittal hip angle ``phi`` (thigh rotation
about the subject's rightward axis, + = hip flexion), a knee flexion ``theta`` (+ = flexion, a
negative rotation of the shank about the rightward axis) and a heading ``psi`` drive bone
frames ``R_T = Rz(psi) Ry(-phi)``, ``R_S = R_T Ry(theta)`` (body x forward, y left, z up);
the hip follows a given path. Everything is evaluated on a 1 kHz grid (angular velocity from
central differences of the analytic angles, accelerations from second differences of the
positions, gravity added to give specific force) and decimated to the output rate. IMUs are
mounted with random rotations at placements ranging from lateral to anterior; the anterior
offsets bias the geometric straight-leg reference toward flexion by
``atan(d_T/h_T) + atan(d_S/h_S)`` (35 deg for 8 cm at 20 cm and 3.5 cm at 15 cm).

Activities: level gait (hip-knee coordination of normal gait: knee peak ~60 deg in mid-swing
while the hip flexes), running, a TUG (sit 90 deg -> stand -> walk -> turn -> walk -> turn ->
sit), squats and a sitting-dominated trial (seated knee extensions).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.flexion import knee_flexion
from analysis.core.kinematics.geometry import (
    SegmentGeometry,
    geometry_from_accelerometers,
    geometry_from_poses,
)
from analysis.core.kinematics.rotations import matrix_to_quat_wxyz
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.sign.decide import (
    GEOMETRY_ERROR_DEG,
    MAX_SENSOR_BIAS_DEG,
    SignDecision,
    SignEvidence,
    combine_sign_evidence,
    decide_flexion_sign,
    decide_sign,
    sign_agreement,
    straight_leg_bound_evidence,
    swing_flexion_evidence,
    swing_sign_evidence,
)
from tests.synthetic import PLACEMENTS, gait_angles, make_leg

G_M_S2 = 9.81


def _run(h, path, *, noise=False, bias_rad_s=0.0, geometry=None):
    d_a, d_b, g_a, g_b = h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"]
    acc_a, acc_b = h["acc_a"], h["acc_b"]
    if noise:  # MEMS-grade: gyro 0.02 rad/s, accelerometer 0.1 m/s^2, orientation 1 deg
        rng = np.random.default_rng(5)
        n = g_a.shape[0]
        g_a, g_b = (g + rng.normal(0, 0.02, (n, 3)) for g in (g_a, g_b))
        acc_a, acc_b = (a + rng.normal(0, 0.1, (n, 3)) for a in (acc_a, acc_b))
        d_a, d_b = (
            d @ Rotation.from_rotvec(np.deg2rad(rng.normal(0, 1, (n, 3)))).as_matrix()
            for d in (d_a, d_b)
        )
    g_a, g_b = g_a + bias_rad_s, g_b - bias_rad_s  # constant gyroscope bias, every axis
    if geometry is not None:
        geom = geometry
    elif path == "markers":
        geom = geometry_from_poses(d_a, h["p_a"], d_b, h["p_b"])
    else:
        geom = geometry_from_accelerometers(
            PairedSegments(
                d_a, d_b, g_a, g_b, rate_hz=h["rate_hz"], acc_thigh_m_s2=acc_a, acc_shank_m_s2=acc_b
            )
        )
    return knee_flexion(
        PairedSegments.from_quaternions(
            matrix_to_quat_wxyz(d_a),
            matrix_to_quat_wxyz(d_b),
            g_a,
            g_b,
            geometry=geom,
            rate_hz=h["rate_hz"],
        )
    )


def _corr(res, h):
    return np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1]


GAITS = ["gait", "running", "tug", "treadmill"]


@pytest.mark.parametrize("placement", list(PLACEMENTS))
@pytest.mark.parametrize("kind", GAITS)
@pytest.mark.parametrize("path", ["markers", "imu"])
def test_gait_rules_right_and_confident(path, kind, placement):
    h = make_leg(kind, placement, seed=10 * GAITS.index(kind) + list(PLACEMENTS).index(placement))
    res = _run(h, path)
    assert _corr(res, h) > 0.99, (path, kind, placement, res.sign_rule, res.sign_evidence)
    assert res.sign_confident, (path, kind, placement, res.warnings)
    assert res.sign_rule == "swing-flexion:gyroscope"
    ev = {e.rule: e for e in res.sign_evidence}
    # the two gait rules are both decisive and agree; no decisive rule disagrees
    assert ev["swing-flexion"].decisive and ev["gait-swing"].decisive
    assert ev["swing-flexion"].vote == ev["gait-swing"].vote
    assert all(e.vote == ev["swing-flexion"].vote for e in ev.values() if e.decisive)
    # swing-flexion: the knee angle at the swing peaks exceeds the stride median by 20-50 deg
    assert 15 < ev["swing-flexion"].margin < 60
    assert res.sign_factor * res.sign_evidence[0].vote == 1
    assert ("progression" in ev) == (path == "markers")


@pytest.mark.parametrize("placement", list(PLACEMENTS))
@pytest.mark.parametrize("kind", ["squat", "sitting"])
@pytest.mark.parametrize("path", ["markers", "imu"])
def test_non_gait_right_or_abstains(path, kind, placement):
    """Squats (0-100 deg) and seated knee extensions (90 -> 20 deg): no gait rule applies, and
    the straight-leg bound (placement bias up to 60 deg + geometry error 25 deg) leaves both
    signs possible, so the result is flagged, never a confident guess; the sign itself is
    still right here (the fallback median sees the excursion on the flexion side)."""
    h = make_leg(kind, placement, seed=50 + list(PLACEMENTS).index(placement))
    res = _run(h, path)
    ev = {e.rule: e for e in res.sign_evidence}
    assert not ev["swing-flexion"].decisive and not ev["gait-swing"].decisive
    assert not res.sign_confident
    assert any("uncertain" in w for w in res.warnings)
    assert _corr(res, h) > 0.99, (path, kind, placement, res.sign_rule)


def test_backward_walking_is_flagged_and_the_knee_rule_wins():
    """Time reversal = the same poses walked backwards: the gait-swing and progression rules
    (forward walking) reverse, the swing-flexion rule (foot clearance) does not. The conflict
    is reported, the result is not confident, and the sign kept is the swing-flexion one, for
    the reason stated in the warning."""
    h = make_leg("tug", "lateral", seed=4)
    back = dict(h)
    for k in ("d_g_a", "d_g_b", "p_a", "p_b", "acc_a", "acc_b", "theta_deg"):
        back[k] = h[k][::-1]
    back["gyro_a"], back["gyro_b"] = -h["gyro_a"][::-1], -h["gyro_b"][::-1]
    for path in ("markers", "imu"):
        res = _run(back, path)
        ev = {e.rule: e for e in res.sign_evidence}
        assert ev["swing-flexion"].decisive and ev["gait-swing"].decisive
        assert ev["gait-swing"].vote != ev["swing-flexion"].vote
        if path == "markers":
            assert ev["progression"].decisive and ev["progression"].vote == ev["gait-swing"].vote
        assert not res.sign_confident
        assert res.sign_rule == "swing-flexion:gyroscope"
        assert any("conflict" in w and "kept because" in w for w in res.warnings)
        assert _corr(res, back) > 0.99


def test_wrong_straight_leg_never_outvotes_gait():
    """The issue's failure: an accelerometer joint position that puts the straight leg on the
    wrong side. A running trial (knee to ~110 deg) with the shank's geometry vector rotated by
    -120 deg about the knee axis (the straight leg moved 120 deg toward flexion) makes the
    straight-leg bound decisive for the WRONG sign; the gait rules decide, the conflict is
    flagged, and the output is right."""
    h = make_leg("running", "lateral", seed=6)
    good = _run(h, "imu")
    ax_a, ax_b = good.axis_A, good.axis_B
    geom0 = geometry_from_accelerometers(
        PairedSegments(
            h["d_g_a"],
            h["d_g_b"],
            h["gyro_a"],
            h["gyro_b"],
            rate_hz=h["rate_hz"],
            acc_thigh_m_s2=h["acc_a"],
            acc_shank_m_s2=h["acc_b"],
        )
    )
    spin = Rotation.from_rotvec(np.deg2rad(-120.0) * ax_b).as_matrix()
    bad = SegmentGeometry(geom0.u_a, spin @ geom0.u_b, geom0.source, 0.0, geom0.n_used)
    res = _run(h, "imu", geometry=bad)
    ev = {e.rule: e for e in res.sign_evidence}
    assert ev["straight-leg"].decisive, ev["straight-leg"]
    assert ev["straight-leg"].vote != ev["swing-flexion"].vote
    assert res.sign_rule == "swing-flexion:gyroscope" and not res.sign_confident
    assert any("straight-leg" in w and "conflict" in w for w in res.warnings)
    assert _corr(res, h) > 0.99
    np.testing.assert_allclose(np.abs(res.axis_A @ ax_a), 1.0, atol=1e-9)


@pytest.mark.parametrize("rate_hz", [60.0, 200.0])
def test_sample_rate_noise_and_gyro_bias(rate_hz):
    # 60-200 Hz, MEMS noise, 2 deg/s gyroscope bias on every axis, left leg
    for kind in ("gait", "tug"):
        h = make_leg(kind, "anterior-both", side="L", seed=11, rate_hz=rate_hz)
        for path in ("markers", "imu"):
            res = _run(h, path, noise=True, bias_rad_s=np.deg2rad(2.0))
            assert _corr(res, h) > 0.98, (kind, path, res.sign_rule)
            assert res.sign_confident, (kind, path, res.warnings)


def test_old_median_rule_fails_for_gait_with_anterior_sensors():
    """The flaw of the straight-leg median: anterior sensors bias theta0 by ~35 deg toward
    flexion, more than the median flexion of level gait, so the median picks the wrong sign;
    the bias-bounded straight-leg rule abstains and the gait rules decide correctly."""
    h = make_leg("gait", "anterior-both", seed=3)
    res = _run(h, "imu")
    assert _corr(res, h) > 0.99
    theta0 = res.straight_leg_deg
    assert decide_flexion_sign(res.flexion_deg, theta0).sign == -1  # the median says "flip"
    ev = {e.rule: e for e in res.sign_evidence}
    assert not ev["straight-leg"].decisive and ev["straight-leg"].vote == 0
    assert res.sign_rule == "swing-flexion:gyroscope" and res.sign_confident
    # the bias really is what the geometry predicts (offset of theta0 from the true straight leg)
    offset = np.mean(res.flexion_deg - h["theta_deg"])
    bias = (theta0 - offset + 180) % 360 - 180
    assert abs(bias - np.degrees(np.arctan(0.08 / 0.20) + np.arctan(0.035 / 0.15))) < 4


def test_gait_rules_on_analytic_signals():
    rate = 100.0
    t = np.arange(4000) / rate
    hip, knee = gait_angles((0.9 * t) % 1.0)
    # shank rate about the right axis: d(hip - knee)/dt; a flexion-positive axis points left
    rate_right = np.gradient(np.deg2rad(hip - knee), 1 / rate)
    left = np.array([0.0, 1.0, 0.0])
    gyro = -rate_right[:, None] * left  # rotation about right = -rotation about left
    sw = swing_sign_evidence(gyro, left, rate)
    assert sw.decisive and sw.vote == 1 and sw.margin > 0.3
    assert swing_sign_evidence(gyro, -left, rate).vote == -1
    assert not swing_sign_evidence(0.2 * gyro, left, rate).decisive  # below the peak gate
    assert swing_sign_evidence(gyro, left, rate, gait=False).vote == 0  # not gait: no vote
    sf = swing_flexion_evidence(knee, gyro, left, rate)
    assert sf.decisive and sf.vote == 1 and 25 < sf.margin < 60
    # the axis sign does not change which samples are swing peaks, only the angle's sign
    sf2 = swing_flexion_evidence(-knee, gyro, -left, rate)
    assert sf2.vote == -1 and sf2.margin == pytest.approx(sf.margin)
    # a symmetric oscillation (seated leg swings, 1 rad/s... 3 rad/s): no excursion at the
    # peaks, no asymmetry
    osc = 50 + 35 * np.sin(2 * np.pi * 0.5 * t)
    g2 = -np.gradient(np.deg2rad(-osc), 1 / rate)[:, None] * left
    assert not swing_flexion_evidence(osc, g2, left, rate).decisive
    assert abs(swing_sign_evidence(g2, left, rate).margin) < 0.05
    # bias bound (placement 60 + geometry error 25 + hyperextension 5 = 90 deg): flexion 0..150
    # with lateral sensors (theta0 biased by 10 deg): decisive; 0..100 with that bias, or
    # 0..150 with a 70 deg bias: both signs possible, no vote
    sq = 75 - 75 * np.cos(np.linspace(0, 20 * np.pi, 3000))
    assert straight_leg_bound_evidence(sq, 10.0).vote == 1
    assert straight_leg_bound_evidence(-sq, -10.0).vote == -1
    assert straight_leg_bound_evidence(sq * 100 / 150, 10.0).vote == 0
    assert straight_leg_bound_evidence(sq, 70.0).vote == 0
    assert MAX_SENSOR_BIAS_DEG + GEOMETRY_ERROR_DEG == 85.0


def _ev(rule, vote, decisive=True, margin=1.0):
    return SignEvidence(rule, vote, decisive, margin, "x", f"{rule} numbers")


def test_combination_precedence_conflict_and_agreement():
    s, rule, conf, warns = combine_sign_evidence(
        [_ev("swing-flexion", 1), _ev("gait-swing", 1), _ev("straight-leg", -1)]
    )
    assert (s, rule, conf) == (1, "swing-flexion", False)
    assert len(warns) == 1 and "straight-leg" in warns[0] and "kept because" in warns[0]
    s, rule, conf, warns = combine_sign_evidence(
        [_ev("swing-flexion", 0, False), _ev("gait-swing", -1), _ev("straight-leg", -1)]
    )
    assert (s, rule, conf, warns) == (-1, "gait-swing", True, [])
    assert combine_sign_evidence([_ev("gait-swing", 1, False)])[1:3] == ("", False)
    assert sign_agreement(0.97) == "agree" and sign_agreement(-0.9) == "disagree"
    assert sign_agreement(0.1) == sign_agreement(float("nan")) == "undetermined"


# ------------------------------------------------------------------ a cohort with another seed
SEED_TRIALS = {"Y8": [7, 12], "Y4": [9]}


@pytest.fixture(scope="module")
def other_seed_cohort(tmp_path_factory):
    """Three trials of the synthetic cohort with seed 7 (not the default), ingested: the fast
    version of bench/sign_seeds.py (which runs four whole cohorts)."""
    from analysis.cohort import generate as gen
    from analysis.ingest.trial import ingest_subject
    from analysis.layout import PARAMS_DIR, ROOT
    from analysis.params import load_subject_params
    from analysis.stages.ingest import ingest_options

    tmp = tmp_path_factory.mktemp("seed7")
    man = tmp / "manifest.csv"
    params = gen.load_params(PARAMS_DIR / "cohort.yaml")
    params["seed"] = 7
    subjects = list(SEED_TRIALS)
    trials = sorted({t for ts in SEED_TRIALS.values() for t in ts})
    gen.generate_cohort(
        params,
        tmp / "data",
        man,
        subjects,
        trials,
        run=gen.GenerateRun(jobs=1, progress=False, root=ROOT, static=False),
    )
    sp = {}
    for s in subjects:
        p = load_subject_params(PARAMS_DIR / "subjects" / f"{s}.yaml")
        p["trials"] = SEED_TRIALS[s]
        ingest_subject(man, s, ingest_options(p), out_dir=tmp / "ingest")
        sp[s] = p
    return tmp, man, sp


def test_other_seed_cohort_right_or_abstains(other_seed_cohort):
    from analysis.ingest.store import read_ingested
    from analysis.io.manifest import read_manifest
    from analysis.layout import ingest_path
    from analysis.stages.common import read_truth, truth_on
    from analysis.stages.pca import estimate_imu, estimate_simimu

    tmp, man_path, sp = other_seed_cohort
    man = read_manifest(man_path)
    n = good = 0
    for s, trials in SEED_TRIALS.items():
        for t in trials:
            tr = read_ingested(ingest_path(tmp, s, t))
            if not tr.included:
                continue
            tt, td = read_truth(man, tmp, s, t, "generator", sp[s]["side"])
            truth = truth_on(tr.time_s, tt, td)
            for est in (estimate_simimu(tr, sp[s]), estimate_imu(tr, sp[s])):
                ok = np.isfinite(truth) & np.isfinite(est.flexion_deg)
                corr = np.corrcoef(truth[ok], est.flexion_deg[ok])[0, 1]
                r = est.result
                # never a confident wrong sign; a flagged one is an abstention
                assert corr > 0 or not r.sign_confident, (s, t, est.estimator, r.sign_rule)
                n += 1
                good += bool(corr > 0.9 and r.sign_confident)
    # on this TUG cohort the gait rules were right and confident on every trial of four whole
    # cohorts (bench/sign_seeds.py, docs/sign-rule.md)
    assert n >= 4 and good == n, (n, good)


# --------------------------------------------------------------------------------------------
# the decision (decide_sign): precedence, sources, never-confident fallbacks
# --------------------------------------------------------------------------------------------
GEOM = SegmentGeometry(np.ones(3), -np.ones(3), "marker-functional-centre", 0.0, 10)
MEDIAN = SignDecision(-1, "median", 12.0, -12.0, -3.0, True)
NO_MEDIAN = SignDecision(1, "none", np.nan, np.nan, np.nan, False)


def _evd(rule, vote, decisive, margin):
    return SignEvidence(rule, vote, decisive, margin, "u", f"{rule}: numbers")


def test_decide_sign_decisive_rule_and_its_source():
    ev = [_evd("swing-flexion", -1, True, 25.0), _evd("straight-leg", -1, True, 8.0)]
    s, rule, conf, warns, deciding = decide_sign(ev, MEDIAN, GEOM)
    assert (s, rule, conf, warns) == (-1, "swing-flexion:gyroscope", True, [])
    assert deciding is ev[0]
    s, rule, conf, *_ = decide_sign(ev[1:], MEDIAN, GEOM)
    assert rule == "straight-leg:marker-functional-centre" and conf


def test_decide_sign_fallbacks_are_never_confident():
    # a sub-threshold gait-swing vote of at least half its threshold (0.2): used, flagged
    weak = [_evd("swing-flexion", 0, False, 0.0), _evd("gait-swing", -1, False, 0.15)]
    s, rule, conf, warns, deciding = decide_sign(weak, MEDIAN, GEOM)
    assert (s, rule, conf, deciding) == (-1, "gait-swing-weak:gyroscope", False, None)
    assert "uncertain" in warns[0] and "gait-swing: numbers" in warns[0]
    # a vote far below its threshold is noise: the straight-leg median decides, flagged
    tiny = [_evd("gait-swing", 1, False, 0.02)]
    s, rule, conf, warns, _ = decide_sign(tiny, MEDIAN, GEOM)
    assert (s, rule, conf) == (-1, "straight-leg-median:marker-functional-centre", False)
    assert "biased" in warns[0]
    # nothing at all: the PCA sign, flagged
    s, rule, conf, warns, _ = decide_sign([], NO_MEDIAN, None)
    assert (s, rule, conf) == (1, "none", False) and "not determined" in warns[0]


def test_straight_leg_alone_is_confident_on_markers_only():
    """The straight-leg verdict alone: confident on the functional knee centre of two rigid
    triads, flagged (not confident, same vote) on the accelerometer joint position."""
    evidence = [
        SignEvidence("swing-flexion", 0, False, 0.0, "deg", "not gait"),
        SignEvidence("gait-swing", 0, False, 0.0, "ratio", "no swing peak"),
        SignEvidence("straight-leg", -1, True, 12.0, "deg", "P2 -102 deg"),
    ]
    fallback = SignDecision(-1, "median", 20.0, -20.0, -30.0, True)
    for source, confident in (
        ("marker-functional-centre", True),
        ("accelerometer-joint-position", False),
    ):
        geom = SegmentGeometry(np.ones(3), np.ones(3), source, 0.1, 100)
        sign, rule, conf, warnings, deciding = decide_sign(list(evidence), fallback, geom)
        assert sign == -1 and rule == f"straight-leg:{source}" and deciding is evidence[2]
        assert conf is confident
        assert confident or any("only the straight-leg rule decided" in w for w in warnings)
    # another rule voting the same way (even below its threshold) corroborates it
    evidence[1] = SignEvidence("gait-swing", -1, False, 0.1, "ratio", "weak")
    geom = SegmentGeometry(np.ones(3), np.ones(3), "accelerometer-joint-position", 0.1, 100)
    assert decide_sign(list(evidence), fallback, geom)[2] is True
