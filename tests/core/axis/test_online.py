"""Streaming hinge axis (analysis.core.axis.online): equals batch with lam = 1, tracks a slowly
moving axis with lam < 1, flags what cannot converge."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.cohort.hinge import hinge_trial
from analysis.core.axis.online import (
    OnlineAxis,
    convergence_time_s,
    dominant_eigenvector,
    forgetting_factor,
)
from analysis.core.axis.pca import estimate_axis, flexion_from_axes, relative_angular_velocity
from analysis.core.kinematics.rotations import quat_wxyz_to_matrix


@pytest.fixture(scope="module")
def gait():
    return hinge_trial(seed=2, duration_s=40.0, rate_hz=100.0, gyro_noise_rad_s=0.02)


def _feed(o: OnlineAxis, h, chunk: int):
    parts = []
    for i in range(0, h.t_s.size, chunk):
        s = slice(i, i + chunk)
        parts.append(
            o.update(
                h.q_thigh_wxyz[s],
                h.q_shank_wxyz[s],
                h.gyro_thigh_rad_s[s],
                h.gyro_shank_rad_s[s],
                h.t_s[s],
            )  # fmt: skip
        )
    return {
        k: np.concatenate([getattr(p, k) for p in parts])
        for k in ("axis_A", "axis_B", "flexion_deg", "converged")
    }


def test_forgetting_one_equals_the_batch_estimate(gait):
    h = gait
    d_a, d_b = quat_wxyz_to_matrix(h.q_thigh_wxyz), quat_wxyz_to_matrix(h.q_shank_wxyz)
    w = [
        relative_angular_velocity(d_a, d_b, h.gyro_thigh_rad_s, h.gyro_shank_rad_s, f) for f in "AB"
    ]
    batch_a, batch_b = (estimate_axis(x).axis for x in w)
    r = _feed(OnlineAxis(1.0, sign_reference_B=batch_b, refresh_samples=1), h, chunk=h.t_s.size)
    np.testing.assert_allclose(r["axis_B"][-1], batch_b, atol=1e-9)
    np.testing.assert_allclose(np.abs(r["axis_A"][-1] @ batch_a), 1.0, atol=1e-12)
    # refreshed after every sample, the axis is the batch axis of the samples so far
    k = 1234
    head = estimate_axis(w[1][: k + 1]).axis
    np.testing.assert_allclose(np.abs(r["axis_B"][k] @ head), 1.0, atol=1e-12)
    # refreshed every 16th sample (the default), it is the batch axis of the samples up to the
    # last refresh (sample 16 j - 1), held until the next one
    held = _feed(OnlineAxis(1.0, sign_reference_B=batch_b), h, chunk=997)
    last = (k + 1) // 16 * 16 - 1
    assert last < k
    head = estimate_axis(w[1][: last + 1]).axis
    np.testing.assert_allclose(np.abs(held["axis_B"][last : k + 1] @ head), 1.0, atol=1e-12)
    assert np.array_equal(held["axis_B"][last + 1], held["axis_B"][last])
    # after the last sample (not a refresh sample), the current axes are the batch axes
    o = OnlineAxis(1.0, sign_reference_B=batch_b, refresh_samples=7)
    _feed(o, h, chunk=1000)
    assert h.t_s.size % 7 != 0
    a_now, b_now = o.current_axes()
    np.testing.assert_allclose(b_now, batch_b, atol=1e-9)
    np.testing.assert_allclose(abs(a_now @ batch_a), 1.0, atol=1e-12)
    # the last angle is eqs. 2-3 with the final axes (up to whole turns)
    theta, _, _ = flexion_from_axes(d_a, d_b, r["axis_A"][-1], r["axis_B"][-1])
    diff = (r["flexion_deg"][-1] - theta[-1] + 180.0) % 360.0 - 180.0
    assert abs(diff) < 1e-9


def test_chunks_of_any_size_give_the_same_numbers(gait):
    whole = _feed(OnlineAxis(0.995), gait, chunk=gait.t_s.size)
    for chunk in (1, 97, 1000):
        part = _feed(OnlineAxis(0.995), gait, chunk=chunk)
        np.testing.assert_allclose(part["axis_B"], whole["axis_B"], atol=1e-12)
        np.testing.assert_allclose(part["flexion_deg"], whole["flexion_deg"], atol=1e-9)


def test_tracks_a_slowly_rotating_axis():
    """The shank sensor slowly turns on the shank (20 deg over the record): its frame-B axis
    moves; the forgetting estimator follows it, the lam = 1 one lags behind."""
    h = hinge_trial(seed=4, duration_s=80.0, rate_hz=100.0, gyro_noise_rad_s=0.01)
    t = h.t_s
    rate = np.deg2rad(20.0) / t[-1]  # rad/s of mounting rotation
    tilt_axis = np.array([0.0, 0.6, 0.8])
    slip = Rotation.from_rotvec(np.outer(rate * t, tilt_axis))
    q_b = (Rotation.from_quat(h.q_shank_wxyz, scalar_first=True) * slip).as_quat(scalar_first=True)
    g_b = slip.inv().apply(h.gyro_shank_rad_s) + rate * tilt_axis  # body rate of the new frame
    true_b = slip.inv().apply(h.axis_shank_imu)
    moving = type(h)(**{**h.__dict__, "q_shank_wxyz": q_b, "gyro_shank_rad_s": g_b})
    err = {}
    for name, lam in (("fixed", 1.0), ("tau5", forgetting_factor(5.0, 100.0))):
        r = _feed(OnlineAxis(lam, sign_reference_B=true_b[0]), moving, chunk=500)
        cos = np.abs(np.einsum("ki,ki->k", r["axis_B"], true_b))
        err[name] = np.degrees(np.arccos(np.clip(cos[t > 20.0], 0.0, 1.0)))
    assert err["tau5"].max() < 1.5
    assert np.median(err["fixed"]) > 3.0 * np.median(err["tau5"])


def test_too_short_or_still_is_flagged_not_guessed(gait):
    h = gait
    o = OnlineAxis(1.0)
    r = o.update(
        h.q_thigh_wxyz[:10], h.q_shank_wxyz[:10], h.gyro_thigh_rad_s[:10], h.gyro_shank_rad_s[:10]
    )
    assert not r.converged.any() and np.isnan(r.flexion_deg).all() and r.converged_at_s is None
    still = OnlineAxis(1.0).update(
        h.q_thigh_wxyz[:200], h.q_thigh_wxyz[:200], np.zeros((200, 3)), np.zeros((200, 3))
    )
    assert not still.converged.any()
    # a long enough record converges, and says when
    r = OnlineAxis(1.0).update(
        h.q_thigh_wxyz, h.q_shank_wxyz, h.gyro_thigh_rad_s, h.gyro_shank_rad_s, h.t_s
    )
    assert r.converged_at_s is not None and r.converged[-1]
    assert convergence_time_s(h.t_s, r.axis_B, r.axis_B[-1], 2.0) < 5.0


def test_closed_form_eigenvector_matches_numpy():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((500, 3, 3))
    m = a @ np.swapaxes(a, 1, 2) + np.diag([5.0, 0.0, 0.0])
    m6 = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2], m[:, 0, 1], m[:, 0, 2], m[:, 1, 2]], axis=1)
    lam, v, tr = dominant_eigenvector(m6)
    ref_l, ref_v = np.linalg.eigh(m)
    np.testing.assert_allclose(lam, ref_l[:, -1], rtol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("ki,ki->k", v, ref_v[:, :, -1])), 1.0, atol=1e-8)
    np.testing.assert_allclose(tr, np.trace(m, axis1=1, axis2=2))
    with pytest.raises(ValueError):
        forgetting_factor(0.0, 100.0)
    with pytest.raises(ValueError):
        OnlineAxis(1.5)
