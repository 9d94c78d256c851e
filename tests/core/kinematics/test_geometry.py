"""Joint geometry from the data alone (analysis.core.kinematics.geometry): the accelerometer joint position
under strap vibration, and the straight-leg angle of given knee-centre -> sensor vectors."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core.axis.pca import pca_axes, segment_frame
from analysis.core.kinematics import geometry
from analysis.core.kinematics.geometry import (
    SegmentGeometry,
    geometry_from_accelerometers,
    geometry_from_poses,
    straight_leg_angle,
)
from analysis.core.kinematics.segments import PairedSegments
from tests.synthetic import make_leg


def _vibrate(h, rate_hz, seed=3):
    """Housing vibration on the soft tissue (not segment motion): 0.35 deg and 0.6 mm at
    12-20 Hz on each housing (the generator's strap wobble / heel-strike ringing sizes),
    added consistently to the gyroscope, its derivative and the accelerometer."""
    rng = np.random.default_rng(seed)
    t = np.arange(h["gyro_a"].shape[0]) / rate_hz
    out = dict(h)
    for seg in ("a", "b"):
        f = rng.uniform(12.0, 20.0)
        w = 2 * np.pi * f
        n_rot, n_tr = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        ang = np.deg2rad(0.35) * np.sin(w * t + rng.uniform(0, 6.3))
        disp = 0.6e-3 * np.sin(w * t + rng.uniform(0, 6.3))
        out[f"gyro_{seg}"] = h[f"gyro_{seg}"] + np.gradient(ang, t)[:, None] * n_rot
        out[f"acc_{seg}"] = h[f"acc_{seg}"] - (w**2 * disp)[:, None] * n_tr
    return out


def _theta0_error(h, geom):
    """Straight-leg angle of ``geom`` minus that of the exact marker geometry (deg)."""
    ref = geometry_from_poses(h["d_g_a"], h["p_a"], h["d_g_b"], h["p_b"])
    ax = pca_axes(h["d_g_a"], h["d_g_b"], h["gyro_a"], h["gyro_b"], "B")  # exact hinge: exact
    d1, _ = segment_frame(ax.axis_a)
    d2, _ = segment_frame(ax.axis_b)
    e = straight_leg_angle(geom, d1, d2) - straight_leg_angle(ref, d1, d2)
    return float((e + 180) % 360 - 180)


def _vibrating_tug():
    """A TUG leg at 128 Hz with housing vibration, and its PairedSegments (accelerometers)."""
    h = _vibrate(make_leg("tug", "anterior-both", seed=2, rate_hz=128.0), 128.0)
    seg = PairedSegments(
        h["d_g_a"],
        h["d_g_b"],
        h["gyro_a"],
        h["gyro_b"],
        rate_hz=128.0,
        acc_thigh_m_s2=h["acc_a"],
        acc_shank_m_s2=h["acc_b"],
    )
    return h, seg


@pytest.mark.parametrize("rate_hz", [64.0, 128.0, 200.0])
def test_accelerometer_joint_position_low_pass_against_vibration(rate_hz):
    h = make_leg("tug", "anterior-both", seed=2, rate_hz=rate_hz)
    clean = geometry_from_accelerometers(
        PairedSegments(
            h["d_g_a"],
            h["d_g_b"],
            h["gyro_a"],
            h["gyro_b"],
            rate_hz=rate_hz,
            acc_thigh_m_s2=h["acc_a"],
            acc_shank_m_s2=h["acc_b"],
        )
    )
    assert abs(_theta0_error(h, clean)) < 2.0
    v = _vibrate(h, rate_hz)
    seg = PairedSegments(
        v["d_g_a"],
        v["d_g_b"],
        v["gyro_a"],
        v["gyro_b"],
        rate_hz=rate_hz,
        acc_thigh_m_s2=v["acc_a"],
        acc_shank_m_s2=v["acc_b"],
    )
    raw = geometry_from_accelerometers(seg, lowpass_hz=None)
    filt = geometry_from_accelerometers(seg)
    err_raw, err_filt = abs(_theta0_error(h, raw)), abs(_theta0_error(h, filt))
    # unfiltered, differentiating the vibrating gyroscope ruins the joint position (tens of
    # degrees on the straight leg); low-passed, the error stays within a few degrees
    assert err_filt < 5.0 and err_raw > 3 * err_filt, (err_raw, err_filt)


def test_straight_leg_angle_of_known_vectors():
    # segment frames = sensor frames (axis z); thigh sensor 20 cm up and 8 cm anterior (x),
    # shank sensor 15 cm down: theta0 = atan(8/20) toward flexion from the collinear angle
    eye = np.eye(3)
    g = SegmentGeometry(np.array([0.08, 0.20, 0.0]), np.array([0.0, -0.15, 0.0]), "t", 0.0, 1)
    th0 = straight_leg_angle(g, eye, eye)
    assert th0 == pytest.approx(np.degrees(np.arctan2(0.20, 0.08)) + 180 - (-90) - 360)
    assert abs(abs(th0) - np.degrees(np.arctan(0.08 / 0.20))) < 1e-9
    # a vector along the axis has no straight-leg angle
    bad = SegmentGeometry(np.array([0.0, 0.0, 0.2]), np.array([0.0, -0.15, 0.0]), "t", 0.0, 1)
    assert np.isnan(straight_leg_angle(bad, eye, eye))


def test_a_long_recording_is_fitted_on_evenly_spread_samples(monkeypatch):
    """Above ACC_GEOMETRY_MAX_SAMPLES the fit takes fit_rows' samples (the filter and dw/dt
    still every sample): the same knee centre within a few millimetres and the same
    straight-leg angle within a degree as the fit on every sample; at or below it, every
    sample, bit for bit as before."""
    h, seg = _vibrating_tug()
    n = h["gyro_a"].shape[0]
    whole = geometry_from_accelerometers(seg)
    assert whole.n_used == n
    monkeypatch.setattr(geometry, "ACC_GEOMETRY_MAX_SAMPLES", n)
    same = geometry_from_accelerometers(seg)
    assert np.array_equal(same.u_a, whole.u_a) and np.array_equal(same.u_b, whole.u_b)
    monkeypatch.setattr(geometry, "ACC_GEOMETRY_MAX_SAMPLES", n // 4)
    part = geometry_from_accelerometers(seg)
    assert part.n_used == n // 4
    assert not np.array_equal(part.u_a, whole.u_a)  # the subsample was fitted
    assert np.linalg.norm(part.u_a - whole.u_a) < 0.005
    assert np.linalg.norm(part.u_b - whole.u_b) < 0.005
    assert abs(_theta0_error(h, part) - _theta0_error(h, whole)) < 1.0


def test_fit_rows_spans_the_recording():
    rows = geometry.fit_rows(1_000_003, 32_768)
    assert rows.shape == (32_768,) and rows[0] == 0 and rows[-1] == 1_000_002
    assert np.all(np.diff(rows) > 0)
    assert geometry.fit_rows(32_768, 32_768) is None


def test_a_given_gyroscope_low_pass_is_used_only_when_it_is_the_geometry_s():
    """The record's ``gyro_lowpassed`` (what flexion_from_imus makes once for the geometry and
    the motion classes): at the geometry's cut-off the same vectors bit for bit as filtering
    here, and it is really read (a pair labelled 6 Hz but holding other signals moves the
    result); at another cut-off it is ignored."""
    from dataclasses import replace

    from analysis.core.kinematics.filtering import LowpassedPair, lowpassed_pair

    h, seg = _vibrating_tug()
    own = geometry_from_accelerometers(seg)
    lp = lowpassed_pair(h["gyro_a"], h["gyro_b"], geometry.ACC_GEOMETRY_LOWPASS_HZ, 128.0)
    given = geometry_from_accelerometers(replace(seg, gyro_lowpassed=lp))
    assert np.array_equal(given.u_a, own.u_a) and np.array_equal(given.u_b, own.u_b)
    fake = LowpassedPair(lp.cutoff_hz, lp.rate_hz, lp.thigh * 0.5, lp.shank * 0.5)
    assert not np.array_equal(
        geometry_from_accelerometers(replace(seg, gyro_lowpassed=fake)).u_a, own.u_a
    )
    other = lowpassed_pair(h["gyro_a"], h["gyro_b"], 2.0, 128.0)
    ignored = geometry_from_accelerometers(replace(seg, gyro_lowpassed=other))
    assert np.array_equal(ignored.u_a, own.u_a) and np.array_equal(ignored.u_b, own.u_b)
    with pytest.raises(ValueError, match="gyro_lowpassed"):
        replace(seg, gyro_lowpassed=LowpassedPair(6.0, 128.0, lp.thigh[1:], lp.shank[1:]))
