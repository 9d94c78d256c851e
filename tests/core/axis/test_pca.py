"""Tests of analysis.core.flexion (McGrath et al. 2018, section 2, eqs. 1-3) and metrics (eq. 4).

The synthetic hinge is built independently of the method: thigh bone orientation from z-y-x
Euler angles with analytic body angular velocity, shank = thigh rotated about a known axis by a
known knee-angle waveform, IMUs mounted with arbitrary rotations and offsets, accelerometers
from the analytic positions (finite differences at a high rate) plus gravity.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from analysis.core.axis.pca import (
    align_axis_sign,
    estimate_axis,
    flexion_angle_zxy,
    flexion_from_axes,
    pca_axes,
    relative_angular_velocity,
    relative_segment_orientation,
    segment_frame,
)
from analysis.core.flexion import knee_flexion
from analysis.core.kinematics.geometry import (
    SegmentGeometry,
    geometry_from_accelerometers,
    geometry_from_poses,
)
from analysis.core.kinematics.metrics import rmse
from analysis.core.kinematics.rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.sensors.simimu import simulated_imu
from analysis.core.sign.decide import decide_flexion_sign
from analysis.errors import AxisError
from tests.synthetic import make_hinge, make_leg, waveform


def _err_after_offset(est, truth):
    d = est - truth
    d = d[np.isfinite(d)]
    return np.max(np.abs(d - d.mean()))


def _geom(h):
    return geometry_from_poses(h["d_g_a"], h["p_a"], h["d_g_b"], h["p_b"])


# ------------------------------------------------------------------------------------ exactness
def test_exact_hinge_sub_centidegree_and_positive_sign():
    h = make_hinge("gait", seed=1)
    res = knee_flexion(
        PairedSegments.from_quaternions(
            h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
        )
    )
    assert res.flexion_deg.shape == h["t"].shape
    assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.01
    # walking: the progression rule decides (no rate_hz: the gait rules are left out); the
    # straight-leg bound (placement + geometry error 85 deg) cannot exclude either sign of a
    # 60 deg gait and abstains
    assert res.sign_rule == "progression:marker-functional-centre"
    assert res.sign_confident and res.sign_margin_deg > 5
    assert [e.rule for e in res.sign_evidence] == ["progression", "straight-leg"]
    assert all(e.vote == res.sign_evidence[0].vote for e in res.sign_evidence if e.decisive)
    # the estimated axes are the true ones (in the right-hand sense of positive flexion)
    np.testing.assert_allclose(res.axis_A, h["axis_a_true"], atol=1e-6)
    np.testing.assert_allclose(res.axis_B, h["axis_b_true"], atol=1e-6)
    assert res.quality > 0.999999
    assert res.n_used == h["t"].size
    # frame A formulation gives the same angle (section 2, "equivalent")
    res_a = knee_flexion(
        PairedSegments.from_quaternions(
            h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
        ),
        frame="A",
    )
    np.testing.assert_allclose(res_a.flexion_deg, res.flexion_deg, atol=1e-6)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000))
def test_invariance_to_random_mounting(seed):
    h = make_hinge("gait", seed=seed, duration_s=6.0)
    res = knee_flexion(
        PairedSegments.from_quaternions(
            h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
        )
    )
    assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.01
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.999


def test_independent_pcs_disagree_and_alignment_fixes_it():
    """Without align_axis_sign the angle is corrupted; this case exercises exactly that."""
    found = 0
    for seed in range(40):
        h = make_hinge("gait", seed=seed, duration_s=4.0)
        w_a = relative_angular_velocity(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], "A")
        w_b = relative_angular_velocity(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], "B")
        a_a, a_b = estimate_axis(w_a).axis, estimate_axis(w_b).axis
        d_a_b = np.einsum("kji,kjl->kil", h["d_g_a"], h["d_g_b"])
        if np.median(np.einsum("i,kij,j->k", a_a, d_a_b, a_b)) > 0:
            continue
        found += 1
        naive, _, _ = flexion_from_axes(h["d_g_a"], h["d_g_b"], a_a, a_b)
        fixed_a, agreement = align_axis_sign(a_a, a_b, d_a_b)
        assert agreement > 0.999
        np.testing.assert_allclose(fixed_a, -a_a)
        good, _, _ = flexion_from_axes(h["d_g_a"], h["d_g_b"], fixed_a, a_b)
        assert min(_err_after_offset(s * good, h["theta_deg"]) for s in (1, -1)) < 0.01
        # without the fix, S1 and S2 have opposite z: D_S1S2 = diag(1,-1,-1) Rz(theta), whose
        # z-x-y first angle is 180 deg - theta: the waveform is mirrored and the datum corrupted
        gap = ((naive + good) + 180) % 360 - 180
        np.testing.assert_allclose(np.abs(gap), 180, atol=1e-6)
        res = knee_flexion(
            PairedSegments.from_quaternions(
                h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
            )
        )
        assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.01
    assert found >= 3  # the situation is common, not hypothetical


def test_sign_ambiguity_flipping_both_axes_negates_and_rule_restores():
    h = make_hinge("gait", seed=3)
    a_a, a_b = h["axis_a_true"], h["axis_b_true"]
    th, _, _ = flexion_from_axes(h["d_g_a"], h["d_g_b"], a_a, a_b)
    th_f, _, _ = flexion_from_axes(h["d_g_a"], h["d_g_b"], -a_a, -a_b)
    np.testing.assert_allclose(th_f, -th, atol=1e-9)
    # knee_flexion output does not depend on the SVD sign: feed sign-flipped mounting (a 180 deg
    # turn of both IMUs about an axis normal to the knee axis flips each PCA sign convention)
    raw_signs = {"A": set(), "B": set()}
    for flip_a, flip_b in [(1, 1), (1, -1), (-1, 1), (-1, -1)]:
        fa = Rotation.from_rotvec(
            np.pi
            * np.cross(h["axis_a_true"], [0.3, 0.5, 0.8])
            / np.linalg.norm(np.cross(h["axis_a_true"], [0.3, 0.5, 0.8]))
        ).as_matrix()
        fb = Rotation.from_rotvec(
            np.pi
            * np.cross(h["axis_b_true"], [0.8, -0.2, 0.5])
            / np.linalg.norm(np.cross(h["axis_b_true"], [0.8, -0.2, 0.5]))
        ).as_matrix()
        m_a = h["m_a"] @ (fa if flip_a < 0 else np.eye(3))
        m_b = h["m_b"] @ (fb if flip_b < 0 else np.eye(3))
        g = make_hinge("gait", seed=3, mount_a=m_a, mount_b=m_b)
        for fr, true in (("A", g["axis_a_true"]), ("B", g["axis_b_true"])):
            w = relative_angular_velocity(g["d_g_a"], g["d_g_b"], g["gyro_a"], g["gyro_b"], fr)
            raw_signs[fr].add(int(np.sign(estimate_axis(w).axis @ true)))
        res = knee_flexion(
            PairedSegments.from_quaternions(
                g["q_a"], g["q_b"], g["gyro_a"], g["gyro_b"], geometry=_geom(g)
            )
        )
        assert _err_after_offset(res.flexion_deg, g["theta_deg"]) < 0.01
        np.testing.assert_allclose(res.axis_A, g["axis_a_true"], atol=1e-6)
        np.testing.assert_allclose(res.axis_B, g["axis_b_true"], atol=1e-6)
    # the raw PCA sign relative to the physical axis really did flip in both frames
    assert raw_signs == {"A": {1, -1}, "B": {1, -1}}


def test_bounded_error_under_noise():
    h = make_hinge("gait", seed=5, duration_s=20.0)
    rng = np.random.default_rng(42)
    n = h["t"].size
    gyro_a = h["gyro_a"] + rng.normal(0, 0.05, (n, 3))  # rad/s
    gyro_b = h["gyro_b"] + rng.normal(0, 0.05, (n, 3))
    # orientation noise: 0.5 deg RMS per axis, independent per sample
    pert = lambda: Rotation.from_rotvec(np.deg2rad(rng.normal(0, 0.5, (n, 3)))).as_matrix()  # noqa: E731
    q_a = matrix_to_quat_wxyz(h["d_g_a"] @ pert())
    q_b = matrix_to_quat_wxyz(h["d_g_b"] @ pert())
    res = knee_flexion(PairedSegments.from_quaternions(q_a, q_b, gyro_a, gyro_b, geometry=_geom(h)))
    r = rmse(h["theta_deg"], res.flexion_deg)
    assert r.zero_mean < 2.0
    assert res.quality > 0.95
    assert np.degrees(np.arccos(min(1.0, abs(res.axis_B @ h["axis_b_true"])))) < 2.0
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.99


def test_nan_frames_give_nan_not_dropped():
    h = make_hinge("gait", seed=7)
    q_a = h["q_a"].copy()
    q_a[100:110] = np.nan
    gyro_b = h["gyro_b"].copy()
    gyro_b[300] = np.nan
    res = knee_flexion(
        PairedSegments.from_quaternions(q_a, h["q_b"], h["gyro_a"], gyro_b, geometry=_geom(h))
    )
    assert res.flexion_deg.shape == (h["t"].size,)
    assert np.isnan(res.flexion_deg[100:110]).all()
    assert np.isfinite(res.flexion_deg[300])  # orientation known; only that gyro sample lost
    assert res.n_used == h["t"].size - 11
    assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.01


# ------------------------------------------------------------------------------------ eq. 2
def test_segment_frame_matches_eq2_and_degenerate_axis():
    a = np.array([0.2, 0.6, -0.3])
    a /= np.linalg.norm(a)
    d, helper = segment_frame(a)
    n = np.hypot(a[1], a[2])
    eq2 = np.array(
        [[n, 0, a[0]], [-a[0] * a[1] / n, a[2] / n, a[1]], [-a[0] * a[2] / n, -a[1] / n, a[2]]]
    )
    assert helper == "x"
    np.testing.assert_allclose(d, eq2, atol=1e-12)
    np.testing.assert_allclose(d.T @ d, np.eye(3), atol=1e-12)
    for ax in ([1.0, 0, 0], [-1.0, 0, 0], [1.0, 1e-9, 0]):
        d, helper = segment_frame(np.array(ax))
        assert helper == "y"
        assert np.all(np.isfinite(d))
        np.testing.assert_allclose(d.T @ d, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(d[:, 2], np.array(ax) / np.linalg.norm(ax), atol=1e-12)


def test_knee_axis_parallel_to_imu_x_is_handled():
    # mount both IMUs so that the knee axis is exactly the IMU x axis
    axis_t = np.array([0.05, 1.0, 0.08])
    axis_t /= np.linalg.norm(axis_t)
    m = Rotation.align_vectors([axis_t], [[1.0, 0, 0]])[0].as_matrix()  # maps IMU x -> axis
    mount_b = m @ Rotation.from_euler("x", 40, degrees=True).as_matrix()
    h = make_hinge("gait", seed=11, mount_a=m, mount_b=mount_b)
    np.testing.assert_allclose(np.abs(h["axis_a_true"]), [1, 0, 0], atol=1e-12)
    res = knee_flexion(
        PairedSegments.from_quaternions(
            h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
        )
    )
    assert res.helper_A == "y" and res.helper_B == "y"
    assert np.all(np.isfinite(res.flexion_deg))
    assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.01


# ------------------------------------------------------------------------------------ AxisError
def test_axis_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(AxisError, match="too few"):
        estimate_axis(np.tile([1.0, 0, 0], (5, 1)))
    w = np.full((100, 3), np.nan)
    w[:10] = [0.0, 1.0, 0.0]
    with pytest.raises(AxisError, match="too few"):
        estimate_axis(w)
    with pytest.raises(AxisError, match="no motion"):
        estimate_axis(rng.normal(0, 0.01, (1000, 3)))
    with pytest.raises(AxisError, match="noise"):
        estimate_axis(rng.normal(0, 1.0, (1000, 3)))
    est = estimate_axis(np.outer(np.sin(np.linspace(0, 20, 500)), [0.0, 0.6, 0.8]))
    np.testing.assert_allclose(np.abs(est.axis), [0, 0.6, 0.8], atol=1e-12)
    assert est.quality == pytest.approx(1.0)


def test_knee_flexion_axis_error_when_still():
    h = make_hinge("gait", seed=2, duration_s=3.0)
    n = h["t"].size
    q = np.tile(h["q_a"][:1], (n, 1))
    rng = np.random.default_rng(1)
    with pytest.raises(AxisError, match="no motion"):
        knee_flexion(
            PairedSegments.from_quaternions(
                q, q, rng.normal(0, 0.01, (n, 3)), rng.normal(0, 0.01, (n, 3))
            )
        )
    with pytest.raises(AxisError, match="too few"):
        knee_flexion(
            PairedSegments.from_quaternions(np.full((n, 4), np.nan), q, h["gyro_a"], h["gyro_b"])
        )


def test_centering_option_and_uncentred_default():
    # net one-directional rotation (a hinge driven one way): the centred PCA loses the axis
    w = np.outer(1.0 + 0.001 * np.sin(np.arange(200)), [0.0, 0.0, 1.0])
    w += np.random.default_rng(0).normal(0, 0.02, w.shape)
    est = estimate_axis(w)
    assert abs(est.axis[2]) > 0.999
    with pytest.raises(AxisError):
        estimate_axis(w, center=True)


# ------------------------------------------------------------------------------------ sign rule
@pytest.mark.parametrize("kind", ["gait", "sit_to_stand", "squat", "running"])
@pytest.mark.parametrize("source", ["markers", "accelerometers"])
def test_sign_rule_on_activities(kind, source):
    for seed in (0, 1, 2):
        h = make_hinge(kind, seed=100 + seed, duration_s=20.0, rate_hz=200.0)
        if source == "markers":
            geom = _geom(h)
        else:
            geom = geometry_from_accelerometers(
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
        res = knee_flexion(
            PairedSegments.from_quaternions(
                h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=geom, rate_hz=h["rate_hz"]
            )
        )
        assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.999, (kind, source, seed)
        # markers: the knee centre walks (progression); accelerometers: only gait has a rule
        # that applies (swing-flexion); the others abstain (flagged), never a confident guess.
        # This hinge's thigh turns by sinusoids of its own (0.9 Hz pitch against a 1 Hz knee
        # stride), not as a walking thigh: read on its gait windows alone the gait-swing rule
        # contradicts swing-flexion, which is kept and flagged (the coordinated leg of
        # tests/core/sign/test_decide.py asserts the confident gait case)
        if kind == "gait":
            assert res.sign_rule == "swing-flexion:gyroscope", (kind, source, seed)
            assert res.sign_confident or any("gait-swing" in w for w in res.warnings)
        elif source == "markers":
            assert res.sign_confident, (kind, source, seed, res.sign_rule)
        else:
            assert not res.sign_confident and res.warnings, (kind, source, seed, res.sign_rule)
        # the straight-leg reference sits where the geometry puts it: anterior sensor offsets
        # (1.5 cm at 22 cm above / 15 cm below the knee) shift it toward flexion by ~10 deg
        offset = np.mean(res.flexion_deg - h["theta_deg"])
        bias = ((res.straight_leg_deg - offset) + 180) % 360 - 180
        expected = np.degrees(np.arctan(0.015 / 0.22) + np.arctan(0.015 / 0.15))
        assert abs(bias - expected) < 5, (kind, source, seed, bias, expected)


def test_geometry_from_poses_recovers_knee_centre_vectors():
    h = make_hinge("gait", seed=4)
    geom = _geom(h)
    # true knee->sensor vectors in the IMU frames, projected perpendicular to the axis
    r_t = h["d_g_a"][0] @ h["m_a"].T
    knee0 = h["p_a"][0] - r_t @ np.array([0.015, -0.07, -0.20]) + r_t @ np.array([0, 0, -0.42])
    u_a_true = h["d_g_a"][0].T @ (h["p_a"][0] - knee0)
    ax = h["axis_a_true"]
    proj = lambda v: v - (v @ ax) * ax  # noqa: E731
    np.testing.assert_allclose(proj(geom.u_a), proj(u_a_true), atol=1e-6)
    assert geom.residual_rms < 1e-6


def test_geometry_from_accelerometers_close_to_truth():
    h = make_hinge("squat", seed=9, duration_s=20.0, rate_hz=400.0)
    geom = geometry_from_accelerometers(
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
    ref = _geom(h)
    ax = h["axis_a_true"]
    proj = lambda v: v - (v @ ax) * ax  # noqa: E731
    np.testing.assert_allclose(proj(geom.u_a), proj(ref.u_a), atol=0.01)  # m


def test_sign_uncertain_is_flagged():
    # knee oscillating symmetrically about the straight leg: nothing can decide
    th = 30 * np.sin(np.linspace(0, 40 * np.pi, 2000))
    dec = decide_flexion_sign(th, 0.0)
    assert dec.margin_deg < 5 and not dec.confident and dec.statistic == "median"
    h = make_hinge("gait", seed=6)
    res = knee_flexion(
        PairedSegments.from_quaternions(h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"])
    )
    assert res.sign_rule == "none" and not res.sign_confident
    assert any("sign not determined" in w for w in res.warnings)


def test_sign_decision_median_and_midrange_tie_breaker():
    t = np.arange(2000) / 100.0
    th = waveform("gait", t)  # flexion-positive, median ~ 30 deg
    dec = decide_flexion_sign(th + 40.0, 40.0)
    assert (dec.sign, dec.statistic, dec.confident) == (1, "median", True)
    assert dec.margin_deg == pytest.approx(np.median(th))
    assert decide_flexion_sign(-th, 0.0).sign == -1
    # theta0 biased toward flexion up to the median: the median cannot decide, the mid-range can
    th0 = float(np.median(th)) - 1.0
    dec = decide_flexion_sign(th, th0)
    assert dec.statistic == "midrange" and dec.sign == 1 and dec.confident
    assert dec.margin_deg > 10 and abs(dec.median_deg) == pytest.approx(1.0)
    dec = decide_flexion_sign(-th, -th0)
    assert dec.statistic == "midrange" and dec.sign == -1


# ------------------------------------------------------------------------------------ marker path
def test_marker_triads_through_simulated_imu():
    h = make_hinge("gait", seed=8, rate_hz=100.0)
    tri = np.array([[0.03, 0.0, 0.0], [-0.02, 0.03, 0.0], [-0.01, -0.03, 0.005]])
    pa = h["p_a"][:, None, :] + np.einsum("kij,mj->kmi", h["d_g_a"], tri)
    pb = h["p_b"][:, None, :] + np.einsum("kij,mj->kmi", h["d_g_b"], tri[::-1])
    sa = simulated_imu(pa[:, 0] * 1000, pa[:, 1] * 1000, pa[:, 2] * 1000, 100.0)
    sb = simulated_imu(pb[:, 0] * 1000, pb[:, 1] * 1000, pb[:, 2] * 1000, 100.0)
    geom = geometry_from_poses(sa.d_lab_s, sa.origin, sb.d_lab_s, sb.origin)
    res = knee_flexion(
        PairedSegments.from_quaternions(
            sa.quat_wxyz, sb.quat_wxyz, sa.gyro_rad_s, sb.gyro_rad_s, geometry=geom
        )
    )
    # the discrete angular velocity changes the PCA axis only at second order
    assert _err_after_offset(res.flexion_deg, h["theta_deg"]) < 0.05
    assert res.sign_confident


def test_rmse_eq4():
    ref = np.array([1.0, 2.0, 3.0, np.nan, 5.0])
    est = np.array([0.0, 1.0, 2.0, 4.0, np.nan])
    r = rmse(ref, est)
    assert r.n == 3 and r.absolute == pytest.approx(1.0) and r.zero_mean == pytest.approx(0.0)
    r = rmse([0.0, 0.0], [1.0, -1.0])
    assert (
        r.absolute == pytest.approx(1.0)
        and r.zero_mean == pytest.approx(1.0)
        and r.mean_offset == 0
    )
    assert rmse([np.nan], [1.0]).n == 0


def test_quaternion_helpers_roundtrip():
    rng = np.random.default_rng(3)
    q = Rotation.random(50, random_state=3).as_quat(scalar_first=True)
    q[5] = np.nan
    d = quat_wxyz_to_matrix(q)
    assert np.isnan(d[5]).all()
    q2 = matrix_to_quat_wxyz(d)
    ok = np.arange(50) != 5
    np.testing.assert_allclose(np.abs(np.sum(q2[ok] * q[ok], axis=1)), 1.0, atol=1e-12)
    assert rng is not None


def test_median_rule_flaw_progression_fixes_and_no_decisive_rule_is_flagged():
    # sensors 3 cm anterior on both segments: theta0 biased ~20 deg toward flexion, more than
    # the median flexion of level gait (~8 deg here): the straight-leg median alone picks the
    # wrong sign; the bias-bounded straight-leg rule abstains, the progression rule (the knee
    # axis points to the subject's left while walking forward) decides correctly
    h = make_hinge("gait", seed=12, r_a=(0.03, -0.05, -0.20), r_b=(0.03, -0.04, -0.15))
    geom = _geom(h)
    res = knee_flexion(
        PairedSegments.from_quaternions(h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=geom)
    )
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.999
    assert res.sign_rule == "progression:marker-functional-centre" and res.sign_confident
    assert decide_flexion_sign(res.flexion_deg, res.straight_leg_deg).sign == -1  # the flaw
    assert res.sign_median_deg < 0 < res.sign_midrange_deg
    # without the knee-centre path (IMU-like) and with this unphysiological thigh motion (no
    # gait swing signature) nothing is decisive: the median fallback is used and flagged
    bare = SegmentGeometry(geom.u_a, geom.u_b, geom.source, geom.residual_rms, geom.n_used)
    res = knee_flexion(
        PairedSegments.from_quaternions(h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=bare)
    )
    assert res.sign_rule == "straight-leg-median:marker-functional-centre"
    assert not res.sign_confident
    assert any("sign uncertain" in w and "no decisive rule" in w for w in res.warnings)
    # the same legs squatting (0-100 deg): the knee centre travels (this hinge walks while
    # squatting), progression decides; the straight-leg bound (placement 60 + geometry error
    # 25 deg) cannot exclude either sign of a 100 deg excursion biased by 20 deg, and abstains
    h = make_hinge("squat", seed=12, r_a=(0.03, -0.05, -0.20), r_b=(0.03, -0.04, -0.15))
    res = knee_flexion(
        PairedSegments.from_quaternions(
            h["q_a"], h["q_b"], h["gyro_a"], h["gyro_b"], geometry=_geom(h)
        )
    )
    assert res.sign_confident
    assert res.sign_rule == "progression:marker-functional-centre"
    assert not next(e for e in res.sign_evidence if e.rule == "straight-leg").decisive
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.999


@pytest.mark.parametrize("kind", ["gait", "sit_to_stand", "squat", "running"])
def test_sign_rule_accelerometers_with_sensor_noise(kind):
    """IMU-only sign rule at 128 Hz with gyro 0.02 rad/s, accelerometer 0.1 m/s^2 and 1 deg
    orientation noise (per axis, white)."""
    rng = np.random.default_rng(7)
    h = make_hinge(kind, seed=200, duration_s=30.0, rate_hz=128.0)
    n = h["t"].size
    ga = h["gyro_a"] + rng.normal(0, 0.02, (n, 3))
    gb = h["gyro_b"] + rng.normal(0, 0.02, (n, 3))
    aa = h["acc_a"] + rng.normal(0, 0.1, (n, 3))
    ab = h["acc_b"] + rng.normal(0, 0.1, (n, 3))
    da = h["d_g_a"] @ Rotation.from_rotvec(np.deg2rad(rng.normal(0, 1, (n, 3)))).as_matrix()
    db = h["d_g_b"] @ Rotation.from_rotvec(np.deg2rad(rng.normal(0, 1, (n, 3)))).as_matrix()
    geom = geometry_from_accelerometers(
        PairedSegments(da, db, ga, gb, rate_hz=128.0, acc_thigh_m_s2=aa, acc_shank_m_s2=ab)
    )
    res = knee_flexion(
        PairedSegments.from_quaternions(
            matrix_to_quat_wxyz(da), matrix_to_quat_wxyz(db), ga, gb, geometry=geom, rate_hz=128.0
        )
    )
    assert np.corrcoef(res.flexion_deg, h["theta_deg"])[0, 1] > 0.99
    # gait: the swing-flexion rule decides; the other activities of this hinge have no gait:
    # only the straight-leg bound (90 deg) can decide, here for running's 110 deg excursion;
    # squats and sit-to-stand stay within it. On the accelerometer joint position alone that
    # verdict is never confident (heading errors and non-gait motions corrupt it: the designed
    # study found it decisive and wrong): flagged, not guessed, with the right sign
    if kind == "gait":  # confident, or flagged by gait-swing (test_sign_rule_on_activities)
        assert res.sign_rule == "swing-flexion:gyroscope"
        assert res.sign_confident or any("gait-swing" in w for w in res.warnings)
    else:
        bound = next(e for e in res.sign_evidence if e.rule == "straight-leg")
        assert bound.decisive == (kind == "running")
        assert not res.sign_confident and any(
            "not confident" in w or "uncertain" in w for w in res.warnings
        )
        assert res.sign_rule.endswith(":accelerometer-joint-position")


# ------------------------------------------------------------------------------------ fast paths
def _reference_pipeline(q_a, q_b, w_a, w_b):
    """The slow textbook formulas (scipy matrices, full (N,3,3) einsum products, SVD PCA)."""
    ok = np.isfinite(q_a).all(1) & np.isfinite(q_b).all(1)
    d_a = np.full((len(q_a), 3, 3), np.nan)
    d_b = d_a.copy()
    d_a[ok] = Rotation.from_quat(q_a[ok], scalar_first=True).as_matrix()
    d_b[ok] = Rotation.from_quat(q_b[ok], scalar_first=True).as_matrix()
    d_b_a = np.einsum("kji,kjl->kil", d_b, d_a)
    wb = -np.einsum("kij,kj->ki", d_b_a, w_a) + w_b
    wa = np.einsum("kji,kj->ki", d_b_a, wb)  # D_A_B w_rel^B
    axes = []
    for w in (wa, wb):
        w = w[np.isfinite(w).all(1)]
        v = np.linalg.svd(w, full_matrices=False)[2][0]
        axes.append(v * np.sign(v[np.argmax(np.abs(v))]))
    a_a, a_b = axes
    d_a_b = np.transpose(d_b_a, (0, 2, 1))
    dots = np.einsum("i,kij,j->k", a_a, d_a_b, a_b)
    if np.nanmedian(dots) < 0:
        a_a = -a_a
    s1, _ = segment_frame(a_a)
    s2, _ = segment_frame(a_b)
    d = np.einsum("ji,kjl,lm->kim", s1, d_a_b, s2)
    return np.rad2deg(flexion_angle_zxy(d)), d, d_a, d_b, s1, s2


def test_fast_paths_match_reference_formulas():
    h = make_hinge("gait", seed=21, duration_s=5.0)
    rng = np.random.default_rng(0)
    q_a, q_b = h["q_a"].copy(), h["q_b"].copy()
    w_a = h["gyro_a"] + rng.normal(0, 0.05, h["gyro_a"].shape)
    w_b = h["gyro_b"] + rng.normal(0, 0.05, h["gyro_b"].shape)
    q_a[40:45] = np.nan
    w_b[100] = np.nan
    ref, d_ref, d_a, d_b, s1, s2 = _reference_pipeline(q_a, q_b, w_a, w_b)
    np.testing.assert_allclose(quat_wxyz_to_matrix(q_a), d_a, atol=1e-15)
    np.testing.assert_allclose(relative_segment_orientation(d_a, d_b, s1, s2), d_ref, atol=1e-14)
    res = knee_flexion(PairedSegments.from_quaternions(q_a, q_b, w_a, w_b))
    sign = np.sign(np.nansum(res.flexion_deg * ref))
    assert np.nanmax(np.abs(res.flexion_deg - sign * ref)) < 1e-9  # deg
    assert np.array_equal(np.isnan(res.flexion_deg), np.isnan(ref))
    # precomputed matrices give the same result
    res2 = knee_flexion(PairedSegments.from_quaternions(q_a, q_b, w_a, w_b, d_g_a=d_a, d_g_b=d_b))
    np.testing.assert_array_equal(res2.flexion_deg, res.flexion_deg)
    with pytest.raises(ValueError, match="d_g_a"):
        knee_flexion(PairedSegments.from_quaternions(q_a, q_b, w_a, w_b, d_g_a=d_a[:10], d_g_b=d_b))
    # the normal-equation knee centre equals the truncated SVD of the stacked 3N x 6 system
    from analysis.core.kinematics.geometry import _truncated_lstsq

    ok = np.isfinite(d_a).all(axis=(1, 2))
    m = np.concatenate([d_a[ok], -d_b[ok]], axis=2).reshape(-1, 6)
    rhs = (h["p_b"] - h["p_a"])[ok].reshape(-1)
    x = _truncated_lstsq(m, rhs, 0.05)
    geom = geometry_from_poses(d_a, h["p_a"], d_b, h["p_b"])
    np.testing.assert_allclose(-geom.u_a, x[:3], atol=1e-10)
    np.testing.assert_allclose(-geom.u_b, x[3:], atol=1e-10)
    assert geom.n_used == ok.sum() and geom.centre_path.shape == h["p_a"].shape
    # eigen-decomposition PCA equals the SVD PCA
    w = relative_angular_velocity(d_a, d_b, w_a, w_b, "B")
    fin = np.isfinite(w).all(1)
    est = estimate_axis(w)
    sv = np.linalg.svd(w[fin] / np.sqrt(fin.sum()), compute_uv=False)
    np.testing.assert_allclose(est.singular_values, sv, rtol=1e-9, atol=1e-12)
    assert est.quality == pytest.approx(sv[0] ** 2 / np.sum(sv**2), rel=1e-12)


def test_pca_axes_match_in_both_frames():
    h = make_leg("gait", "lateral", seed=1)
    ax_b = pca_axes(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], "B")
    ax_a = pca_axes(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], "A")
    assert ax_b.agreement > 0.999 and ax_a.agreement > 0.999
    # the same estimate in A and B, expressed through the orientations
    np.testing.assert_allclose(
        np.einsum("kij,j->ki", h["d_g_b"], ax_b.axis_b),
        np.einsum("kij,j->ki", h["d_g_a"], ax_b.axis_a),
        atol=1e-6,
    )
    assert abs(ax_a.axis_b @ ax_b.axis_b) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(
        ax_b.axis_b_g, np.einsum("kij,j->ki", h["d_g_b"], ax_b.axis_b), atol=1e-12
    )
