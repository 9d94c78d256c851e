"""Tests of analysis.core.axis.seel (Seel et al. 2014 gyroscope-only hinge-axis identification)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from analysis.core.axis.seel import (
    MAX_TIE_COST_RISE,
    SeelSettings,
    axis_to_sphere,
    seel_axis,
    seel_cost,
    sphere_to_axis,
)
from analysis.core.estimate import flexion_from_imus
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix
from analysis.core.options import MethodOptions
from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.io.imu import read_imu
from analysis.layout import ROOT
from tests.synthetic import make_leg, turning_hinge, wobbly_gait

RATE_HZ = 100.0


def _line_angle_deg(u, v):
    c = abs(np.dot(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def _vec_angle_deg(u, v):
    c = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def test_sphere_roundtrip():
    v = np.array([0.3, -0.5, 0.81])
    v = v / np.linalg.norm(v)
    phi, theta = axis_to_sphere(v)
    np.testing.assert_allclose(sphere_to_axis(phi, theta), v, atol=1e-12)
    # hand values: phi = 0, theta = pi/2 is +y
    np.testing.assert_allclose(sphere_to_axis(0.0, np.pi / 2), [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_recovers_axis_noise_free(seed):
    d = turning_hinge(seed)
    res = seel_axis(d["g1"], d["g2"], quat_thigh_wxyz=d["quat_a"], quat_shank_wxyz=d["quat_b"])
    assert _line_angle_deg(res.axis_A, d["true_a"]) < 0.5
    assert _line_angle_deg(res.axis_B, d["true_b"]) < 0.5
    # sign pairing: both returned vectors are the same physical direction (exact truth pair
    # is (true_a, true_b) or (-true_a, -true_b))
    s = np.sign(np.dot(res.axis_A, d["true_a"]))
    assert _vec_angle_deg(res.axis_B, s * d["true_b"]) < 0.5
    assert res.sign_method == "orientation"
    assert res.converged
    # the cost at the truth is (near) zero and the solution is at least as good
    assert res.cost <= seel_cost(d["g1"], d["g2"], d["true_a"], d["true_b"]) + 1e-6


def test_recovers_axis_with_noise():
    d = turning_hinge(4, noise_rad_s=0.02)
    res = seel_axis(d["g1"], d["g2"], quat_thigh_wxyz=d["quat_a"], quat_shank_wxyz=d["quat_b"])
    assert _line_angle_deg(res.axis_A, d["true_a"]) < 0.5
    assert _line_angle_deg(res.axis_B, d["true_b"]) < 0.5


def test_bad_start_single_vs_multistart():
    d = turning_hinge(5)
    ta, tb = d["true_a"], d["true_b"]
    # a start orthogonal to the truth in both frames
    oa = np.cross(ta, [1.0, 0.0, 0.0])
    oa /= np.linalg.norm(oa)
    ob = np.cross(tb, [0.0, 0.0, 1.0])
    ob /= np.linalg.norm(ob)
    bad = np.array([[oa, ob]])
    single = seel_axis(d["g1"], d["g2"], initial=bad, settings=SeelSettings(n_starts=0))
    assert single.starts_tried == 1
    multi = seel_axis(d["g1"], d["g2"], initial=bad, settings=SeelSettings(n_starts=12))
    assert multi.starts_tried == 13
    assert _line_angle_deg(multi.axis_A, ta) < 0.5
    assert _line_angle_deg(multi.axis_B, tb) < 0.5
    assert multi.cost <= single.cost + 1e-9
    # the best start is never worse than any start
    assert multi.cost <= multi.start_costs.min() * (1 + 1e-6) + 1e-9


def test_wrong_local_minimum_is_escaped():
    """Find (deterministically) a start that alone ends in a wrong minimum; multi-start fixes it."""
    d = turning_hinge(6)
    rng = np.random.default_rng(123)
    cand = rng.standard_normal((40, 2, 3))
    cand /= np.linalg.norm(cand, axis=-1, keepdims=True)
    wrong = None
    for c in cand:
        r = seel_axis(
            d["g1"], d["g2"], initial=c[None], settings=SeelSettings(n_starts=0, max_samples=600)
        )
        err = max(_line_angle_deg(r.axis_A, d["true_a"]), _line_angle_deg(r.axis_B, d["true_b"]))
        if err > 5:
            wrong, wrong_cost = c, r.cost
            break
    # this motion has a wrong local minimum (about 2 deg / 20 deg off, cost ~44 (rad/s)^2)
    assert wrong is not None
    assert wrong_cost > 1.0
    multi = seel_axis(d["g1"], d["g2"], initial=wrong[None], settings=SeelSettings(n_starts=12))
    assert _line_angle_deg(multi.axis_A, d["true_a"]) < 0.5
    assert _line_angle_deg(multi.axis_B, d["true_b"]) < 0.5
    assert multi.cost < 1e-2 * wrong_cost


@pytest.mark.parametrize("seed", [1, 7])
def test_gyro_only_sign_pairing(seed):
    d = turning_hinge(seed)
    res = seel_axis(d["g1"], d["g2"], rate_hz=RATE_HZ)
    assert res.sign_method == "gyro"
    s = np.sign(np.dot(res.axis_A, d["true_a"]))
    assert _vec_angle_deg(res.axis_A, s * d["true_a"]) < 0.5
    assert _vec_angle_deg(res.axis_B, s * d["true_b"]) < 0.5


def test_deterministic_and_nan_rows_ignored():
    d = turning_hinge(2)
    g1 = d["g1"].copy()
    g1[::50] = np.nan
    r1 = seel_axis(g1, d["g2"], settings=SeelSettings(rng_seed=3))
    r2 = seel_axis(g1, d["g2"], settings=SeelSettings(rng_seed=3))
    np.testing.assert_array_equal(r1.axis_A, r2.axis_A)
    assert _line_angle_deg(r1.axis_A, d["true_a"]) < 0.5


def test_bad_input():
    with pytest.raises(InputError):
        seel_axis(np.zeros((100, 2)), np.zeros((100, 2)))
    with pytest.raises(InputError):
        seel_axis(np.full((100, 3), np.nan), np.zeros((100, 3)))


def test_gyro_pairing_score_separates_signs_with_noise_and_bias():
    from analysis.core.axis.seel import _phase_coherence

    d = turning_hinge(3, noise_rad_s=0.02)
    bias = np.array([0.01, -0.02, 0.015])  # rad/s, constant gyro bias
    g1, g2 = d["g1"] + bias, d["g2"] - bias
    right = _phase_coherence(g1, g2, d["true_a"], d["true_b"], RATE_HZ)
    wrong = _phase_coherence(g1, g2, d["true_a"], -d["true_b"], RATE_HZ)
    assert right > 0.95 and wrong < 0.6
    res = seel_axis(g1, g2, rate_hz=RATE_HZ)
    s = np.sign(np.dot(res.axis_A, d["true_a"]))
    assert _vec_angle_deg(res.axis_B, s * d["true_b"]) < 1.0


# ------------------------------------------------------------------ one physical axis (tie)
Y = np.array([0.0, 1.0, 0.0])


def _misalignment_deg(res, quat_a, quat_b):
    """Median angle between the thigh axis and the shank axis carried into A by the
    orientations, deg (0 for one physical axis)."""
    d_ab = np.einsum("kji,kjl->kil", quat_wxyz_to_matrix(quat_a), quat_wxyz_to_matrix(quat_b))
    dots = np.einsum("i,kij,j->k", res.axis_A, d_ab, res.axis_B)
    return float(np.degrees(np.arccos(np.clip(np.median(dots), -1.0, 1.0))))


def test_sagittal_squat_is_degenerate_for_two_free_axes_and_resolved_by_one():
    """make_leg's squat is an exact, noise-free hinge moving in one plane, the hip angle 0.7 of
    the knee angle: the thigh rate is 0.7 and the shank rate 0.3 of the knee rate, both along
    the hinge axis. Then ``||g1 x j1|| = 0.7 |q'| sin(a1)`` and ``||g2 x j2|| = 0.3 |q'| sin(a2)``
    for axes tilted by a1, a2 from the truth *in any directions*: every pair with
    0.7 sin(a1) = 0.3 sin(a2) fits exactly, so Seel's two free axes are not identified.
    Estimated as one physical axis through the orientations they are."""
    d = make_leg("squat", seed=1)
    ta, tb = d["d_g_a"][0].T @ Y, d["d_g_b"][0].T @ Y  # the heading is 0 in a squat
    # a wrong pair on the zero-cost set: A tilted 10 deg one way, B 23.9 deg another way
    a1 = np.deg2rad(10.0)
    a2 = np.arcsin(0.7 / 0.3 * np.sin(a1))
    ua = np.cross(ta, [1.0, 0.0, 0.0])
    ub = np.cross(tb, [0.0, 0.0, 1.0])
    wa = np.cos(a1) * ta + np.sin(a1) * ua / np.linalg.norm(ua)
    wb = np.cos(a2) * tb + np.sin(a2) * ub / np.linalg.norm(ub)
    n = d["gyro_a"].shape[0]
    assert seel_cost(d["gyro_a"], d["gyro_b"], wa, wb) / n < 1e-10
    assert seel_cost(d["gyro_a"], d["gyro_b"], ta, tb) / n < 1e-10
    res = seel_axis(d["gyro_a"], d["gyro_b"], quat_thigh_wxyz=d["q_a"], quat_shank_wxyz=d["q_b"])
    assert _line_angle_deg(res.axis_A, ta) < 0.5
    assert _line_angle_deg(res.axis_B, tb) < 0.5
    s = np.sign(np.dot(res.axis_A, ta))
    assert _vec_angle_deg(res.axis_B, s * tb) < 0.5
    assert res.tied


def test_soft_tissue_wobble_in_level_walking():
    """Level walking with 2 deg RMS housing wobble (tests/synthetic.py wobbly_gait: Seel's
    residual relative to the out-of-axis rate as on the real knees). The axes must be one
    physical axis up to the wobble itself (a housing's instantaneous orientation is off its
    bone by the wobble angle, sqrt(3) x 2 deg RMS = 3.5 deg), and their median error over six
    recordings within twice that wobble angle."""
    errors = []
    for seed in range(6):
        d = wobbly_gait(seed)
        res = seel_axis(d["g1"], d["g2"], quat_thigh_wxyz=d["quat_a"], quat_shank_wxyz=d["quat_b"])
        assert _misalignment_deg(res, d["quat_a"], d["quat_b"]) < 5.0
        errors.append(
            max(_line_angle_deg(res.axis_A, d["true_a"]), _line_angle_deg(res.axis_B, d["true_b"]))
        )
    assert np.median(errors) < 2 * np.sqrt(3) * 2.0


def test_tie_off_is_seels_free_pair():
    """``tie_axes=False`` returns the untied optimum, which the tied result also reports."""
    d = wobbly_gait(1)
    kw = dict(quat_thigh_wxyz=d["quat_a"], quat_shank_wxyz=d["quat_b"])
    tied = seel_axis(d["g1"], d["g2"], **kw)
    free = seel_axis(d["g1"], d["g2"], settings=SeelSettings(tie_axes=False), **kw)
    assert not free.tied and tied.tied
    np.testing.assert_allclose(free.axis_A, tied.free_axis_A)
    np.testing.assert_allclose(free.axis_B, tied.free_axis_B)
    assert free.cost == pytest.approx(tied.free_cost)
    # the untied optimum has the lowest Seel cost; the tie costs little in the constraint here
    assert free.cost <= tied.cost <= 1.1 * free.cost
    # without orientations there is nothing to tie with
    assert not seel_axis(d["g1"], d["g2"], rate_hz=RATE_HZ).tied


# ------------------------------------------------------------------ real recordings
REAL = ROOT.parent / "shared" / "realdata" / "opensim-imu"
REAL_SHA = {  # from ../shared/realdata/README.md
    "xsens/MT_012005D6_031-000_00B4227B.txt": (
        "b725f48381ba0a8e62e79141519edd8702186a1d3c8c46238e13ecd63b446e6e"
    ),
    "xsens/MT_012005D6_031-000_00B421AF.txt": (
        "6e9e24b627a7a2739b28066146c890821cb8b6dc1541b10be05e031a92ea7040"
    ),
    "apdm/imuData01.csv": "c4707f1376fefd8e739e357de123538821704856e336ec9fba6b45cc5f0c2417",
}


def _real(name: str):
    if not REAL.is_dir():
        pytest.skip(f"real data folder {REAL} is absent")
    f = REAL / name
    assert hashlib.sha256(f.read_bytes()).hexdigest() == REAL_SHA[name], f"{f} differs"
    return f


def _xsens(name: str) -> ImuSeries:
    """One sensor of an MT Manager text export, through the project's Xsens reader
    (analysis.io.imu, compared with OpenSim's XsensDataReader in tests/io)."""
    rec = read_imu(_real(name))
    return rec[rec.names[0]]


def _apdm(sensor: str) -> ImuSeries:
    """One sensor of the APDM pendulum CSV, through the project's APDM CSV reader."""
    return read_imu(_real("apdm/imuData01.csv"), [sensor])[sensor]


def _three(thigh: ImuSeries, shank: ImuSeries) -> dict:
    """The PCA, Olsson and Seel results of one hinge through the estimation path."""
    return {
        a: flexion_from_imus(thigh, shank, MethodOptions(axis=a)).result
        for a in ("pca", "olsson", "seel")
    }


def _rms0(x, y) -> float:
    d = np.asarray(x) - np.asarray(y)
    d = d[np.isfinite(d)]
    return float(np.sqrt(np.mean((d - d.mean()) ** 2)))


@pytest.fixture(scope="module")
def pendulum():
    return [_three(_apdm(a), _apdm(b)) for a, b in (("Upper", "Middle"), ("Middle", "Lower"))]


@pytest.mark.realdata
def test_realdata_pendulum_floor(pendulum):
    """APDM pendulum (mechanical hinges, no soft tissue): Seel's axis is no farther from
    Olsson's (the other gyroscope-based estimator) than PCA's is, in either sensor frame; and
    the clean hinge constraint rejects the tie with the APDM filter's orientations (it would
    raise Seel's cost by more than MAX_TIE_COST_RISE), so these are Seel's free axes."""
    for r in pendulum:
        for frame in ("axis_A", "axis_B"):
            s_o = _line_angle_deg(getattr(r["seel"], frame), getattr(r["olsson"], frame))
            assert s_o <= _line_angle_deg(getattr(r["pca"], frame), getattr(r["olsson"], frame))
    for a, b in (("Upper", "Middle"), ("Middle", "Lower")):
        ta, tb = _apdm(a), _apdm(b)
        res = seel_axis(
            ta.gyro_rad_s, tb.gyro_rad_s, quat_thigh_wxyz=ta.quat_wxyz, quat_shank_wxyz=tb.quat_wxyz
        )
        assert not res.tied
        assert res.tie_cost > (1 + MAX_TIE_COST_RISE) * res.free_cost


@pytest.mark.realdata
def test_realdata_xsens_knee(pendulum):
    """OpenSim's Xsens thigh-shank pair (a real knee, onboard orientations). Scale: the
    PCA-Olsson disagreement on this knee; floor: the largest disagreement of the three
    estimators on the pendulum, per sensor frame. Seel's axis must lie within scale + floor of
    the nearer of PCA's and Olsson's axes in each frame, and the knee angle with Seel's axes
    no farther from the PCA angle than Olsson's is."""
    r = _three(
        _xsens("xsens/MT_012005D6_031-000_00B4227B.txt"),
        _xsens("xsens/MT_012005D6_031-000_00B421AF.txt"),
    )
    for frame in ("axis_A", "axis_B"):
        floor = max(
            _line_angle_deg(getattr(p[a], frame), getattr(p[b], frame))
            for p in pendulum
            for a, b in (("pca", "olsson"), ("pca", "seel"), ("olsson", "seel"))
        )
        scale = _line_angle_deg(getattr(r["pca"], frame), getattr(r["olsson"], frame))
        nearer = min(
            _line_angle_deg(getattr(r["seel"], frame), getattr(r[o], frame))
            for o in ("pca", "olsson")
        )
        assert nearer <= scale + floor, (frame, nearer, scale, floor)
    assert _rms0(r["seel"].flexion_deg, r["pca"].flexion_deg) <= _rms0(
        r["olsson"].flexion_deg, r["pca"].flexion_deg
    )
