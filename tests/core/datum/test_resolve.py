"""Tests of the absolute-angle datum (analysis.core.datum.resolve).

A synthetic leg with exact kinematics: lab Z up, X forward; segment frames x anterior,
y proximal (the long axis), z to the right (the knee axis); the thigh pitches about z (hip
flexion), the shank is the thigh turned back by the knee flexion about the same axis, and two
sensors sit on the segments with random mounting rotations and offsets from the bone line.
The knee axes given to the datum functions are the true ones, signed so that eq. 3 grows with
flexion, so every expectation below is independent of the PCA.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.core.axis.pca import flexion_from_axes
from analysis.core.datum import evidence as DE
from analysis.core.datum import resolve as D
from analysis.core.kinematics import vertical as V
from analysis.core.kinematics.geometry import SegmentGeometry
from analysis.core.kinematics.rotations import body_angular_velocity, wrap_deg
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.motion.classify import classify_motion, motion_inputs_from_orientations
from analysis.errors import InputError
from analysis.layout import ROOT
from tests.synthetic import bump

RATE = 100.0
#: segment (x anterior, y proximal, z right) -> lab (X forward, Y left, Z up) when upright
SEG0 = Rotation.from_matrix(np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]))
Z_SEG = np.array([0.0, 0.0, 1.0])


class Leg:
    """Exact leg kinematics for given hip and knee angles (deg), sensors mounted at random."""

    def __init__(self, hip_deg, knee_deg, seed=0, lab=None):
        rng = np.random.default_rng(seed)
        self.mount_a = Rotation.random(random_state=rng)
        self.mount_b = Rotation.random(random_state=rng)
        lab = Rotation.identity() if lab is None else lab
        thigh = lab * SEG0 * Rotation.from_rotvec(np.deg2rad(hip_deg)[:, None] * Z_SEG)
        shank = thigh * Rotation.from_rotvec(-np.deg2rad(knee_deg)[:, None] * Z_SEG)
        self.d_a = (thigh * self.mount_a).as_matrix()
        self.d_b = (shank * self.mount_b).as_matrix()
        self.gyro_a = body_angular_velocity(self.d_a, RATE)
        self.gyro_b = body_angular_velocity(self.d_b, RATE)
        # flexion positive: the shank turns about -z relative to the thigh
        self.axis_a = self.mount_a.inv().apply(-Z_SEG)
        self.axis_b = self.mount_b.inv().apply(-Z_SEG)
        # knee centre -> sensor, the thigh sensor 6 cm in front of the bone line
        self.u_a = self.mount_a.inv().apply([0.06, 0.20, 0.05])
        self.u_b = self.mount_b.inv().apply([0.03, -0.15, 0.04])
        self.theta, _, _ = flexion_from_axes(self.d_a, self.d_b, self.axis_a, self.axis_b)
        self.knee = np.asarray(knee_deg, float)
        self.lab = lab

    def geometry(self, source=""):
        """This leg's knee-centre -> sensor vectors as a geometry record."""
        return SegmentGeometry(self.u_a, self.u_b, source, np.nan, 0)

    def vertical(self):
        up = self.lab.apply([0.0, 0.0, 1.0])
        return V.vertical_from_orientations(self.d_a, self.d_b, up, RATE, "lab")

    def timeline(self, geometry=True):
        """The motion classes of this leg (analysis.core.motion.classify), as knee_flexion computes them."""
        up = self.lab.apply([0.0, 0.0, 1.0])
        ua, ub = (self.u_a, self.u_b) if geometry else (None, None)
        geo = SegmentGeometry(ua, ub, "", np.nan, 0) if geometry else None
        seg = PairedSegments(self.d_a, self.d_b, self.gyro_a, self.gyro_b, geometry=geo, up_g=up)
        inputs = motion_inputs_from_orientations(seg, self.axis_a, self.axis_b, self.theta)
        return classify_motion(inputs, RATE)

    def auto(self, geometry=True):
        v = self.vertical()
        ua, ub = (self.u_a, self.u_b) if geometry else (None, None)
        tl = self.timeline(geometry)
        geo = SegmentGeometry(ua, ub, "", np.nan, 0) if geometry else None
        return D.auto_datum(
            D.DatumInputs(self.theta, RATE, self.axis_a, self.axis_b, v, v, geo, tl)
        )


def gait(t, cadence_hz=0.9, low_deg=2.5, excursion_deg=58.0):
    """Knee: a stride minimum of exactly ``low_deg`` at each stride, a loading-response bump
    and a swing peak ``excursion_deg`` above it; hip: +-20 deg about 10 deg, its forward swing
    fast and its backward stance slow as in gait (the waveforms of tests/synthetic.py:
    gait_angles, so the motion classes find the strides)."""
    ph = (cadence_hz * t) % 1.0
    w = 0.2 * bump(ph, 0.15, 0.06) + bump(ph, 0.72, 0.09)
    knee = low_deg + excursion_deg * (w - w.min()) / (w.max() - w.min())
    return 10 + 20 * np.cos(2 * np.pi * (ph - 0.87)), knee


def test_vertical_angle_is_the_eq3_angle_of_the_current_pose():
    t = np.arange(400) / RATE
    hip, knee = gait(t)
    leg = Leg(hip, knee, seed=3)
    v = leg.vertical()
    th_v = DE.vertical_angle_deg(v.up_a, v.up_b, leg.axis_a, leg.axis_b)
    np.testing.assert_allclose(wrap_deg(th_v - leg.theta), 0.0, atol=1e-9)
    # eq. 3 minus the true flexion is one constant: the paper's datum
    c = wrap_deg(leg.theta - knee)
    assert np.ptp(c) < 1e-9


def _standing_then_gait(seed=1):
    t = np.arange(int(8 * RATE)) / RATE
    hip, knee = gait(t, low_deg=6.0)  # this person's gait never comes closer than 6 deg
    still = t < 2.0
    rng = np.random.default_rng(seed)
    sway = 0.2 * np.sin(2 * np.pi * 0.3 * t) + rng.normal(0, 0.02, t.size)
    ramp = np.clip((t - 2.0) / 0.5, 0, 1)
    return t, np.where(still, sway, hip * ramp), np.where(still, 0.0, 6.0 + (knee - 6.0) * ramp)


def test_auto_zeroes_quiet_upright_standing():
    t, hip, knee = _standing_then_gait()
    leg = Leg(hip, knee, seed=4)
    d = leg.auto()
    assert d.rule == "quiet-upright" and d.confident, (d.rule, d.warnings)
    out = wrap_deg(leg.theta - d.value_deg)
    np.testing.assert_allclose(out, knee, atol=1e-6)  # standing = 0, exactly
    assert d.uncertainty_deg == pytest.approx(DE.STANDING_SD_DEG, abs=0.1)
    gait_ev = next(e for e in d.evidence if e.rule == "gait-extension:walking")
    # gait alone would have put this person's 6-deg stride minimum at 2.5 deg
    assert gait_ev.applicable and gait_ev.value_deg - d.value_deg == pytest.approx(3.5, abs=0.1)


@pytest.mark.parametrize("sigma_deg, confident", [(5.0, True), (5.5, False)])
def test_a_strong_rule_is_confident_only_within_5_deg(monkeypatch, sigma_deg, confident):
    t, hip, knee = _standing_then_gait()
    leg = Leg(hip, knee, seed=4)
    evidence = D._evidence

    def wider(inputs):  # the same evidence, the quiet stance's one-sigma set to sigma_deg
        return [
            replace(e, uncertainty_deg=sigma_deg) if e.rule == "quiet-upright" else e
            for e in evidence(inputs)
        ]

    monkeypatch.setattr(D, "_evidence", wider)
    d = leg.auto()
    assert d.rule == "quiet-upright" and d.uncertainty_deg == sigma_deg
    assert d.confident is confident, d.warnings
    assert any("more than 5" in w for w in d.warnings) is not confident


def test_auto_from_walking_strides():
    t = np.arange(int(10 * RATE)) / RATE
    hip, knee = gait(t, low_deg=DE.WALK_EXTENSION_DEG)
    leg = Leg(hip, knee, seed=5)
    d = leg.auto()
    assert d.rule == "gait-extension:walking" and d.confident
    stand = next(e for e in d.evidence if e.rule == "quiet-upright")
    assert not stand.applicable
    assert next(e for e in d.evidence if e.rule == "gait-extension:walking").n >= 8
    # sampled stride minima lie within 0.05 deg of the waveform's 2.5 deg
    np.testing.assert_allclose(wrap_deg(leg.theta - d.value_deg), knee, atol=0.05)


def test_running_strides_use_the_running_prior_and_are_flagged():
    t = np.arange(int(8 * RATE)) / RATE
    # 1.4 strides/s = 168 steps/min: the running prior's minimum flexion
    low = float(DE.running_min_flexion_deg(168.0))
    assert low == DE.RUN_EXTENSION_DEG
    hip, knee = gait(t, cadence_hz=1.4, low_deg=low, excursion_deg=100.0)
    leg = Leg(1.5 * hip, knee, seed=6)
    d = leg.auto()
    assert d.rule == "gait-extension:running"
    assert not d.confident and any("uncertain" in w for w in d.warnings)
    assert d.uncertainty_deg >= DE.RUN_EXTENSION_SD_DEG
    # each stride's cadence is measured from swing-peak intervals sampled at 100 Hz (a 0.71 s
    # stride to +-0.01 s: +-1.4 steps/min, +-0.25 deg of the table): within 0.5 deg
    np.testing.assert_allclose(wrap_deg(leg.theta - d.value_deg), knee, atol=0.5)


@pytest.mark.parametrize("start_s", [0.0, 0.2])
def test_a_run_of_one_swing_is_running_and_reads_its_minimum(start_s):
    # a sprint across a lab's capture volume: one swing of this leg, no stride around it
    t = start_s + np.arange(int(1.0 * RATE)) / RATE
    hip, knee = gait(t, cadence_hz=1.4, low_deg=DE.RUN_EXTENSION_DEG, excursion_deg=100.0)
    leg = Leg(1.5 * hip, knee, seed=6)
    tl = leg.timeline()
    assert len(tl.events["swing_peak_s"]) == 1
    assert tl.mask("running").mean() > 0.9, tl.summary()
    d = leg.auto()
    assert d.rule == "gait-extension:running" and not d.confident
    (e,) = [e for e in d.evidence if e.rule == d.rule]
    assert e.n == 1 and "1 of them lone swings" in e.detail
    np.testing.assert_allclose(wrap_deg(leg.theta - d.value_deg), knee, atol=0.5)


def test_a_lone_walking_swing_is_not_running():
    # the same single swing at walking speed: the knee moves 58 deg, the shank ~5 rad/s
    t = np.arange(int(1.4 * RATE)) / RATE
    hip, knee = gait(t, cadence_hz=0.9)
    tl = Leg(hip, knee, seed=6).timeline()
    assert len(tl.events["swing_peak_s"]) == 1
    assert tl.mask("walking").any() and not tl.mask("running").any(), tl.summary()


def test_squats_are_not_gait_most_extended_posture_is_flagged():
    t = np.arange(int(12 * RATE)) / RATE
    knee = 45.0 - 45.0 * np.cos(2 * np.pi * 0.4 * t)  # 0-90 deg, no pause at the top
    leg = Leg(0.8 * knee, knee, seed=7)  # the shank barely turns in a squat
    d = leg.auto()
    gait_ev = next(e for e in d.evidence if e.rule == "gait-extension:walking")
    assert not gait_ev.applicable and "no walking stride" in gait_ev.detail
    assert d.rule == "most-extended" and not d.confident
    out = wrap_deg(leg.theta - d.value_deg)
    assert abs(np.percentile(out, 2.0)) < 0.5 and out.min() > -0.5  # the top of a squat = 0


def test_a_seated_recording_with_a_rise_that_never_straightens_is_not_most_extended():
    # seated, then a 1-s hold at the top of a partial rise (knee 40 deg, thigh 45 deg from
    # vertical), and back down: the classes find sitting and "unknown", nothing upright
    t = np.arange(int(4 * RATE)) / RATE
    s = np.clip((t - 1.0) / 2.0, 0, 1)
    w = np.clip(1.6 * np.sin(np.pi * s) ** 2, 0, 1)
    leg = Leg(90.0 - 45.0 * w, 90.0 - 50.0 * w, seed=11)
    tl = leg.timeline(True)
    assert tl.seconds("sitting") > 0 and tl.seconds(*DE.UPRIGHT_CLASSES) == 0
    d = leg.auto()
    most = next(e for e in d.evidence if e.rule == "most-extended")
    # the posture passes the upright test, but a straight knee is not what it shows
    assert not most.applicable and "never straightened" in most.detail
    assert d.rule == "geometry" and not d.confident
    err = float(wrap_deg(np.median(wrap_deg(leg.theta - d.value_deg) - leg.knee)))
    assert abs(err) <= d.uncertainty_deg  # taken as straight, it was 40 deg off at +-10.5


def _motions():
    """(name, Leg) of motions whose datum comes from each rule that reads the tilt vertical."""
    t, hip, knee = _standing_then_gait()
    yield "standing, then gait", Leg(hip, knee, seed=4)
    t = np.arange(int(12 * RATE)) / RATE
    k = np.where(t < 2.0, 0.0, 45.0 - 45.0 * np.cos(2 * np.pi * 0.4 * (t - 2.0)))
    yield "standing, then squats", Leg(0.8 * k, k, seed=7)
    t = np.arange(int(4 * RATE)) / RATE
    w = np.clip(1.6 * np.sin(np.pi * np.clip((t - 1.0) / 2.0, 0, 1)) ** 2, 0, 1)
    yield "a partial rise", Leg(90.0 - 45.0 * w, 90.0 - 50.0 * w, seed=11)


@pytest.mark.parametrize("name", [m for m, _ in _motions()])
def test_the_datum_reads_only_the_directions_of_its_tilt_vertical(name):
    # with accelerometers the IMU path skips the tilt vertical's quiet test
    # (vertical_from_orientations quiet_test=False): no rule may read that quiet
    leg = dict(_motions())[name]
    v, tl, geo = leg.vertical(), leg.timeline(), leg.geometry()
    up = leg.lab.apply([0.0, 0.0, 1.0])
    bare = V.vertical_from_orientations(leg.d_a, leg.d_b, up, RATE, "lab", quiet_test=False)
    np.testing.assert_array_equal(bare.up_a, v.up_a)
    assert v.quiet.any() and not bare.quiet.any()
    a = D.auto_datum(D.DatumInputs(leg.theta, RATE, leg.axis_a, leg.axis_b, v, v, geo, tl))
    b = D.auto_datum(D.DatumInputs(leg.theta, RATE, leg.axis_a, leg.axis_b, v, bare, geo, tl))
    assert [e.as_dict() for e in a.evidence] == [e.as_dict() for e in b.evidence]
    assert (a.rule, a.value_deg, a.uncertainty_deg) == (b.rule, b.value_deg, b.uncertainty_deg)


def test_no_evidence_keeps_the_paper_datum_with_a_warning():
    t = np.arange(int(6 * RATE)) / RATE
    knee = 60.0 + 10.0 * np.sin(2 * np.pi * 0.5 * t)  # seated knee swings, no geometry
    leg = Leg(90.0 + 0 * t, knee, seed=8)
    d = leg.auto(geometry=False)
    assert d.rule == "none" and d.value_deg == 0.0 and not d.confident
    assert "undetermined" in d.warnings[0]


def test_static_datum_needs_a_quiet_upright_stance():
    t = np.arange(int(3 * RATE)) / RATE
    standing = Leg(0.0 * t, 0.0 * t + 1.0, seed=9)
    d = D.static_datum(
        standing.vertical(), standing.axis_a, standing.axis_b, standing.geometry(), where="s.trc"
    )
    assert d.method == "static" and d.rule == "static-file"
    np.testing.assert_allclose(wrap_deg(standing.theta - d.value_deg), 0.0, atol=1e-6)
    # seated (thigh horizontal, knee 90 deg), perfectly still: quiet but not upright
    sitting = Leg(90.0 + 0 * t, 90.0 + 0 * t, seed=9)
    with pytest.raises(InputError, match=r"s\.trc: not a quiet upright stance.*0\.00 s upright"):
        D.static_datum(
            sitting.vertical(), sitting.axis_a, sitting.axis_b, sitting.geometry(), where="s.trc"
        )
    hip, knee = gait(t)
    walking = Leg(hip, knee, seed=9)
    with pytest.raises(InputError, match=r"0\.00 s quiet"):
        D.static_datum(
            walking.vertical(), walking.axis_a, walking.axis_b, walking.geometry(), where="s.trc"
        )


def test_resolve_datums_static_interval_and_unavailable_static():
    t, hip, knee = _standing_then_gait()
    leg = Leg(hip, knee, seed=10)
    v = leg.vertical()
    inputs = D.DatumInputs(leg.theta, RATE, leg.axis_a, leg.axis_b, v, v, leg.geometry("test"))

    sel = D.interval_mask(t, (0.2, 1.8), "x:static interval")
    chosen, all_ = D.resolve_datums("static", inputs, D.StandingReference(select=sel))
    assert chosen.rule == "static-interval" and set(all_) == {"paper", "auto", "static"}
    assert chosen.value_deg == pytest.approx(all_["auto"].value_deg, abs=1e-9)
    moving = D.interval_mask(t, (3.0, 5.0), "x:static interval")
    chosen, all_ = D.resolve_datums("auto", inputs, D.StandingReference(select=moving))
    assert chosen.method == "auto" and np.isnan(all_["static"].value_deg)
    assert "not a quiet upright stance" in all_["static"].warnings[0]
    with pytest.raises(InputError, match="not a quiet upright stance"):
        D.resolve_datums("static", inputs, D.StandingReference(select=moving))
    # an unknown datum and "static" without a standing recording: tests/core/test_options.py


@pytest.mark.parametrize(
    ("interval", "message"),
    [((5.0, 9.0), "outside the recording"), ((2.0, 1.0), "T0 < T1"), (("a", 1), "two times")],
)
def test_interval_mask_errors(interval, message):
    with pytest.raises(InputError, match=message):
        D.interval_mask(np.arange(400) / RATE, interval, "x.trc:static interval")


def test_legs_vertical_recognises_a_y_up_lab():
    t, hip, knee = _standing_then_gait()
    y_up = Rotation.from_rotvec([-np.pi / 2, 0.0, 0.0])  # lab Z -> lab Y
    leg = Leg(hip, knee, seed=11, lab=y_up)
    up, note = V.legs_vertical(leg.d_a, leg.d_b, leg.u_a, leg.u_b)
    np.testing.assert_allclose(up, [0.0, 1.0, 0.0])
    assert note.startswith("lab +Y")
    v = V.vertical_from_orientations(leg.d_a, leg.d_b, up, RATE, note)
    d = D.auto_datum(
        D.DatumInputs(leg.theta, RATE, leg.axis_a, leg.axis_b, v, v, leg.geometry(), leg.timeline())
    )
    assert d.rule == "quiet-upright"


def test_accelerometer_vertical_is_gravity_when_still():
    t, hip, knee = _standing_then_gait()
    leg = Leg(hip, knee, seed=12)
    g = np.array([0.0, 0.0, V.G_M_S2])
    acc_a = np.einsum("kji,j->ki", leg.d_a, g)  # still: specific force = +g, in the sensor frame
    acc_b = np.einsum("kji,j->ki", leg.d_b, g)
    moving = t > 2.0
    acc_a[moving] += 3.0 * np.sin(2 * np.pi * 2.0 * t[moving])[:, None]  # gait accelerations
    v = V.vertical_from_accelerometers(acc_a, acc_b, leg.gyro_a, leg.gyro_b, RATE)
    assert v.quiet[(t > 0.3) & (t < 1.7)].all() and not v.quiet[t > 2.6].any()
    ev = DE.standing_evidence(v, leg.axis_a, leg.axis_b, leg.u_a, leg.u_b)
    assert ev.applicable
    assert abs(wrap_deg(ev.value_deg - leg.theta[50])) < 1e-6


@dataclass(frozen=True)
class _Result:
    """The fields of a FlexionResult that apply_datum touches."""

    flexion_deg: np.ndarray
    straight_leg_deg: float
    warnings: tuple


def test_apply_datum_wraps_and_moves_the_straight_leg_reference():
    r = _Result(np.array([170.0, 175.0, np.nan]), 150.0, ("w",))
    d = D.DatumResult("auto", -30.0, 3.0, "quiet-upright", True, (), ("d",))
    out = D.apply_datum(r, d)
    np.testing.assert_allclose(out.flexion_deg[:2], [-160.0, -155.0])
    assert np.isnan(out.flexion_deg[2]) and out.straight_leg_deg == 180.0
    assert out.warnings == ("w", "d")


REAL = ROOT.parent / "shared" / "realdata" / "opensim-moco-walk"


@pytest.mark.realdata
@pytest.mark.parametrize("side", ["r", "l"])
def test_realdata_walk_auto_datum_against_inverse_kinematics(side):
    """Real over-ground walking (OpenSim example, see its README): the paper's datum is ~85
    deg off the IK knee angle on both legs; the auto datum (gait extension, no standing in
    this 2.4 s trial) brings the offset within three of its stated sigmas."""
    if not REAL.is_dir():
        pytest.skip(f"real data folder absent: {REAL}")
    import pandas as pd

    from analysis.core.estimate import flexion_from_triads
    from analysis.core.kinematics.metrics import rmse
    from analysis.core.options import MethodOptions
    from analysis.ingest.trial import ingest_markers
    from analysis.io.markers import read_markers

    md = read_markers(REAL / "markers_walk.trc")
    pts, _ = ingest_markers(md, {"lowpass_hz": 30.0, "gap_fill_max_frames": 10})
    S = side.upper()

    def tri(seg):
        return [pts[:, md.labels.index(f"{S}.{seg}{i}")] for i in (1, 2, 3)]

    est = flexion_from_triads(tri("TH"), tri("SH"), md.rate_hz, MethodOptions(datum="auto"))
    lines = (REAL / "coordinates.sto").read_text().splitlines()
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    ref = pd.read_csv(REAL / "coordinates.sto", sep="\t", skiprows=end + 1)
    t = md.start_time_s + np.arange(md.n_frames) / md.rate_hz
    col = f"/jointset/walker_knee_{side}/knee_angle_{side}/value"
    ref_deg = np.degrees(np.interp(t, ref["time"], ref[col], left=np.nan, right=np.nan))
    auto = rmse(ref_deg, est.result.flexion_deg)
    paper = rmse(ref_deg, wrap_deg(est.result.flexion_deg + est.datum.value_deg))
    print(
        f"\n{side}: auto {est.datum.rule} offset {-auto.mean_offset:+.2f} deg "
        f"(+-{est.datum.uncertainty_deg:.1f}), absolute RMSE {auto.absolute:.2f} deg; paper "
        f"datum offset {-paper.mean_offset:+.1f} deg"
    )
    assert abs(paper.mean_offset) > 60.0
    assert est.datum.rule == "gait-extension:walking"
    assert abs(auto.mean_offset) <= 3.0 * est.datum.uncertainty_deg
    assert auto.absolute < 10.0


def test_a_bent_standing_knee_is_flagged():
    t, hip, knee = _standing_then_gait()
    knee = np.where(t < 2.0, 15.0, knee)  # stands on the other leg, this knee bent 15 deg
    leg = Leg(hip, knee, seed=13)
    d = leg.auto()
    assert d.rule == "quiet-upright" and not d.confident
    assert any("beyond the standing posture" in w for w in d.warnings)


def test_the_geometry_fallback_states_its_source_s_real_spread():
    """The straight leg of an accelerometer joint centre is stated +-ACC_GEOMETRY_SD_DEG (it was
    0-124 deg off on real motions' virtual IMUs), a marker functional centre's +-GEOMETRY_SD_DEG;
    and the geometry's one-sigma is at least its distance from the most extended upright
    posture when that posture exists (two fallbacks that far apart cannot both be right)."""
    ax = np.array([0.0, 0.0, 1.0])
    u_a, u_b = np.array([0.0, 0.2, 0.0]), np.array([0.0, -0.15, 0.0])
    acc = DE.geometry_evidence(ax, ax, u_a, u_b, "accelerometer-joint-position")
    mark = DE.geometry_evidence(ax, ax, u_a, u_b, "marker-functional-centre")
    assert acc.uncertainty_deg == DE.ACC_GEOMETRY_SD_DEG > 90.0
    assert mark.uncertainty_deg == DE.GEOMETRY_SD_DEG == 30.0
    assert acc.value_deg == mark.value_deg
    far = DE.DatumEvidence("most-extended", False, mark.value_deg + 50.0, 10.5, 100, "")
    near = replace(far, value_deg=mark.value_deg + 10.0)
    assert D._widened(mark, far).uncertainty_deg == pytest.approx(50.0)
    assert "widened" in D._widened(mark, far).detail
    assert D._widened(mark, near) == mark
    assert D._widened(mark, replace(far, value_deg=np.nan)) == mark
