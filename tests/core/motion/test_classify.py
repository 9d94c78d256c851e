"""Motion classes from the signals (analysis.core.motion.classify) on synthetic motions, both paths.

Every motion of tests/synthetic.py (make_motion: scripted kinematics, independent of the
method, with truth windows) goes through the project's estimation on the marker path (triads ->
simulated IMUs) and on the IMU path (orientation, gyroscope, specific force); the classifier
gets what the estimation gives (its axes, its angle in whatever sign and datum it chose, its
joint geometry). Truth windows leave the transitions between activities open; a window is
"right" when most of its interior carries its label.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analysis.cohort.motions import SEAT_HIP_DEG, STAND_HIP_DEG
from analysis.core.kinematics.filtering import filter_markers
from analysis.core.kinematics.segments import PairedSegments
from analysis.core.motion import classify as M
from analysis.layout import ROOT
from tests.synthetic import MOTIONS, PATHS, WALK_STRIDE_HZ, estimate_path, make_motion

#: share of a truth window's interior (its ends shrunk by EDGE_S) that must carry its label
MIN_SHARE = 0.7
EDGE_S = 0.3


@cache
def _run(kind, path, placement="lateral", noise=False, rate_hz=100.0, side="R"):
    h = make_motion(
        kind, placement, side=side, rate_hz=rate_hz, seed=3,
        marker_noise_mm=0.1 if noise else 0.0, imu_noise=noise,
    )  # fmt: skip
    if noise:  # the project's marker low-pass, as the ingest applies it
        pts = filter_markers(np.stack(h["triads"]["thigh"] + h["triads"]["shank"], 1), rate_hz)
        h["triads"] = {"thigh": list(pts[:, :3].transpose(1, 0, 2)),
                       "shank": list(pts[:, 3:].transpose(1, 0, 2))}  # fmt: skip
    est, inputs, rate = estimate_path(h, path)
    assert inputs.n == h["time_s"].size
    return h, inputs, rate, M.classify_motion(inputs, rate)


def _shares(h, tl):
    """(label, start, end, share of the interior with that label) per truth window."""
    t = h["time_s"]
    out = []
    for a, b, lab in h["windows"]:
        m = (t >= a + EDGE_S) & (t < b - EDGE_S)
        out.append((lab, a, b, float(np.mean(tl.codes[m] == M.LABELS.index(lab)))))
    return out


def _sequence(tl, min_s=0.3, skip=("unknown",)):
    """The labels of the timeline's windows in time order, ``skip`` and short ones left out
    and repeats merged."""
    seq = []
    for a, b, lab, _ in tl.windows:
        if lab not in skip and b - a >= min_s and (not seq or seq[-1] != lab):
            seq.append(lab)
    return seq


@pytest.mark.parametrize("placement", ["lateral", "anterior-both"])
@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", MOTIONS)
def test_every_motion_is_labelled_right_on_both_paths(kind, path, placement):
    h, _, _, tl = _run(kind, path, placement)
    bad = [s for s in _shares(h, tl) if s[3] < MIN_SHARE]
    assert not bad, (tl.summary(), bad)
    # no class appears that the script does not contain (transitions may be unknown)
    truth = {lab for _, _, lab in h["windows"]}
    extra = {w[2] for w in tl.windows} - truth
    assert extra <= {"unknown", "standing"}, (tl.summary(), extra)


def test_tug_gets_its_activities_in_order():
    for path in PATHS:
        for placement in ("lateral", "anterior-both"):
            _, _, _, tl = _run("tug", path, placement)
            # the script stands 0.4 s between the rise and the first step (its truth leaves
            # that gap unlabelled), which the classes may call standing
            assert _sequence(tl, skip=("unknown", "standing")) == [
                "sitting", "sit-to-stand", "walking", "turn", "walking", "turn",
                "stand-to-sit", "sitting",
            ], (path, placement, tl.windows)  # fmt: skip
            turns = [float(w[3].split()[2]) for w in tl.windows if w[2] == "turn"]
            assert len(turns) == 2 and all(150 < abs(x) < 210 for x in turns), turns


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", ["tug", "cmj", "sts-fast", "run-3.5", "squat-90", "walk"])
def test_classes_do_not_depend_on_the_axis_sign(kind, path):
    """The classes come before the sign: flipping both knee axes and the angle (the PCA sign)
    and shifting the angle by any datum gives the same timeline."""
    _, inputs, rate, tl = _run(kind, path)
    flipped = replace(
        inputs, axis_a=-inputs.axis_a, axis_b=-inputs.axis_b, theta_deg=97.0 - inputs.theta_deg
    )
    tl2 = M.classify_motion(flipped, rate)
    np.testing.assert_array_equal(tl.codes, tl2.codes)
    assert tl.windows == tl2.windows and tl.events == tl2.events


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("kind", MOTIONS)
def test_noise_other_rates_and_the_left_leg(kind, path):
    """Vicon-grade marker noise (0.1 mm, then the project's 30 Hz marker low-pass) and MEMS
    noise on the IMUs; 60 Hz on a left leg and 200 Hz, with an anterior thigh sensor."""
    for args in ((path, "anterior-both", True), (path, "anterior-thigh", False, 60.0, "L"),
                 (path, "anterior-thigh", False, 200.0)):  # fmt: skip
        h, _, _, tl = _run(kind, *args)
        bad = [s for s in _shares(h, tl) if s[3] < MIN_SHARE]
        assert not bad, (args, tl.summary(), bad)


def test_walking_is_walking_and_running_is_running_by_cadence():
    for kind, label in (("walk", "walking"), ("walk-backward", "walking"), ("run-2.5", "running"),
                        ("sprint-9", "running")):  # fmt: skip
        h, _, _, tl = _run(kind, "imu")
        win = [w for w in tl.windows if w[2] == label]
        assert len(win) == 1, tl.windows
        cadence = float(win[0][3].split("cadence ")[1].split()[0])
        expected = h["params"].get("cadence", 120.0 * WALK_STRIDE_HZ)
        assert cadence == pytest.approx(expected, abs=3.0), win
        assert len(tl.events["swing_peak_s"]) >= 8


def test_jumps_carry_their_flights_and_landings():
    for kind in ("cmj", "drop-jump"):
        for path in PATHS:
            h, _, _, tl = _run(kind, path)
            flights = h["params"]["flights_s"]
            rebound = flights if kind == "cmj" else flights[1:]  # the box drop is not free fall
            assert len(tl.events["landing_s"]) == len(rebound), (kind, path, tl.events)
            for (t0, t1), a, b in zip(rebound, tl.events["takeoff_s"], tl.events["landing_s"],
                                      strict=True):  # fmt: skip
                assert abs(a - t0) < 0.08 and abs(b - t1) < 0.08, (kind, path, a, b, t0, t1)


def test_without_geometry_postures_come_from_gait_or_stay_unknown():
    _, inputs, rate, ref = _run("walk", "markers")
    tl = M.classify_motion(replace(inputs, u_a=None, u_b=None), rate)
    np.testing.assert_array_equal(tl.codes, ref.codes)  # quiet standing found from the gait
    assert "gait strides" in tl.notes[0] or "quiet standing" in tl.notes[0]
    _, inputs, rate, _ = _run("sts-normal", "markers")
    tl = M.classify_motion(replace(inputs, u_a=None, u_b=None), rate)
    assert set(_sequence(tl)) == set() and "postures unknown" in tl.notes[0]


@pytest.mark.parametrize("path", PATHS)
def test_a_seated_thigh_gives_its_long_axis_when_standing_and_gait_do_not(monkeypatch, path):
    # a real repeated sit-to-stand stands for 0.2-0.6 s at a time: no quiet standing of 1 s
    # and no stride re-estimates the long axes; the synthetic one stands 3 s, so that rule
    # is switched off here, and the thigh's joint geometry is tilted 25 deg about the knee
    # axis (an anterior sensor offset) so that the geometry alone is visibly biased
    h, inputs, rate, ref = _run("sts-normal", path)
    monkeypatch.setattr(M, "REFINE_MIN_STANDING_S", np.inf)
    tilt = Rotation.from_rotvec(np.deg2rad(25.0) * M.unit(inputs.axis_a))
    biased = replace(inputs, u_a=tilt.apply(inputs.u_a))
    tl = M.classify_motion(biased, rate)
    assert tl.notes[0].startswith("thigh long axis: horizontal over"), tl.notes[0]
    assert _sequence(tl) == _sequence(ref)
    t = h["time_s"]
    truth = {"sitting": SEAT_HIP_DEG, "quiet-standing": STAND_HIP_DEG}  # the script's thigh pitch
    for a, b, lab in h["windows"]:
        m = (t >= a + EDGE_S) & (t < b - EDGE_S)
        if lab in truth:  # within the seat's 2-deg tilt from horizontal, and a little noise
            assert abs(np.median(tl.thigh_inclination_deg[m]) - truth[lab]) < 3.0, (lab, a)
    # without the seated rule the geometry alone is off by about the tilt
    monkeypatch.setattr(M, "REFINE_MIN_SEATED_S", np.inf)
    geo = M.classify_motion(biased, rate)
    assert geo.notes[0].startswith("long axes: joint geometry"), geo.notes[0]
    seated = (t >= EDGE_S) & (t < 3.0 - EDGE_S)
    assert abs(np.median(geo.thigh_inclination_deg[seated]) - SEAT_HIP_DEG) > 15.0


def test_without_specific_force_no_jump_is_claimed():
    _, inputs, rate, ref = _run("cmj", "imu")
    tl = M.classify_motion(replace(inputs, acc_a_m_s2=None, acc_b_m_s2=None), rate)
    assert "jump" not in _sequence(tl) and any("jumps unknown" in n for n in tl.notes)
    assert tl.events["landing_s"] == () and ref.events["landing_s"]
    _, inputs, rate, ref = _run("tug", "imu")
    tl = M.classify_motion(replace(inputs, acc_a_m_s2=None, acc_b_m_s2=None), rate)
    assert _sequence(tl) == _sequence(ref)


def test_missing_samples_are_unknown():
    _, inputs, rate, ref = _run("tug", "markers")
    gyro = inputs.gyro_a_rad_s.copy()
    gyro[600:700] = np.nan  # one second of the first walk
    tl = M.classify_motion(replace(inputs, gyro_a_rad_s=gyro), rate)
    assert (tl.codes[600:700] == 0).all()
    assert (tl.codes[:250] == ref.codes[:250]).all()  # seated, far from the gap


def test_timeline_record():
    _, _, rate, tl = _run("tug", "imu")
    n = tl.codes.size
    assert tl.windows[0][0] == 0.0 and tl.windows[-1][1] == pytest.approx(n / rate)
    for w0, w1 in zip(tl.windows, tl.windows[1:], strict=False):
        assert w0[1] == w1[0] and w0[2] != w1[2]  # contiguous, merged
    total = sum(tl.seconds(lab) for lab in M.LABELS)
    assert total == pytest.approx(n / rate)
    assert tl.mask("walking", "turn").sum() == (tl.mask("walking") | tl.mask("turn")).sum()
    with pytest.raises(ValueError, match="unknown motion label"):
        tl.mask("jogging")
    d = json.loads(json.dumps(tl.as_dict()))
    assert [w["label"] for w in d["windows"]] == [w[2] for w in tl.windows]
    assert "\n" not in tl.summary() and tl.summary().startswith("motion: sitting")


def test_inputs_are_checked():
    _, inputs, _, _ = _run("walk", "imu")
    with pytest.raises(ValueError, match="gyro_b_rad_s"):
        replace(inputs, gyro_b_rad_s=inputs.gyro_b_rad_s[:-1])
    with pytest.raises(ValueError, match="both specific forces"):
        replace(inputs, acc_b_m_s2=None)
    with pytest.raises(ValueError, match="rate_hz"):
        M.classify_motion(inputs, 0.0)


def test_a_given_gyroscope_low_pass_gives_the_same_classes():
    """The inputs' ``gyro_lowpassed`` (the IMU path's one 6-Hz low-pass of both gyroscopes)
    gives the classes bit for bit as filtering here, and is read (a pair labelled 6 Hz holding
    slower rates changes them); one at another cut-off is ignored."""
    from analysis.core.kinematics.filtering import lowpassed_pair
    from analysis.core.motion.features import SWING_LOWPASS_HZ

    _, inputs, rate, own = _run("tug", "imu")
    g_a, g_b = inputs.gyro_a_rad_s, inputs.gyro_b_rad_s
    for cut in (SWING_LOWPASS_HZ, 2.0):
        tl = M.classify_motion(
            replace(inputs, gyro_lowpassed=lowpassed_pair(g_a, g_b, cut, rate)), rate
        )
        assert np.array_equal(tl.codes, own.codes) and tl.events == own.events, cut
    lp = lowpassed_pair(g_a, g_b, SWING_LOWPASS_HZ, rate)
    fake = replace(lp, thigh=0.3 * lp.thigh, shank=0.3 * lp.shank)  # read, not made again
    assert not np.array_equal(
        M.classify_motion(replace(inputs, gyro_lowpassed=fake), rate).codes, own.codes
    )
    with pytest.raises(ValueError, match="gyro_lowpassed"):
        replace(inputs, gyro_lowpassed=lowpassed_pair(g_a[1:], g_b[1:], 6.0, rate))


@pytest.mark.parametrize("path", PATHS)
def test_with_rest_the_shank_axis_is_the_mean_vertical_at_rest(path):
    """A geometry whose shank vector is 25 deg off (inside SHANK_REST_MAX_DEG, as the real
    virtual IMUs' accelerometer centres were) gives way to the mean vertical at rest when
    there is SHANK_REST_MIN_S of rest, and stands with less."""
    from analysis.core.motion.features import SHANK_REST_MAX_DEG, SHANK_REST_MIN_S

    _, inputs, rate, own = _run("sts-normal", path)
    tilt = Rotation.from_rotvec(np.deg2rad(25.0) * inputs.axis_b / np.linalg.norm(inputs.axis_b))
    bent = replace(inputs, u_b=tilt.apply(inputs.u_b))
    assert 25.0 < SHANK_REST_MAX_DEG
    rest = np.zeros(inputs.n, bool)
    rest[: int(2 * SHANK_REST_MIN_S * rate)] = True  # the seated start
    la, lb, note = M._geometry_axes(bent, rest, rate)
    _, rb = M.mean_vertical_axes(bent, rest)
    assert np.array_equal(lb, rb) and "mean vertical over" in note, note
    few = np.zeros(inputs.n, bool)
    few[: int(0.5 * SHANK_REST_MIN_S * rate)] = True
    _, lb_few, note_few = M._geometry_axes(bent, few, rate)
    assert not np.array_equal(lb_few, rb) and note_few == ""


def test_ten_minutes_in_well_under_a_second():
    _, inputs, rate, _ = _run("tug", "markers")
    reps = int(np.ceil(600.0 * rate / inputs.n))

    def tile(x):
        return None if x is None or x.ndim == 1 and x.shape == (3,) else np.concatenate([x] * reps)

    big = M.MotionInputs(
        *(tile(getattr(inputs, k)) for k in ("gyro_a_rad_s", "gyro_b_rad_s", "up_a", "up_b")),
        inputs.axis_a, inputs.axis_b, tile(inputs.theta_deg), tile(inputs.acc_a_m_s2),
        tile(inputs.acc_b_m_s2), inputs.u_a, inputs.u_b,
    )  # fmt: skip
    t0 = time.perf_counter()
    tl = M.classify_motion(big, rate)
    dt = time.perf_counter() - t0
    print(f"\n10-min recording ({big.n} samples at {rate:g} Hz) classified in {dt:.3f} s")
    assert dt < 2.0  # measured ~0.3 s on a shared 2-core machine; the margin is for its load
    # each tiled TUG: sit, rise, ..., sit down (its standing before the first step aside)
    assert len(_sequence(tl, skip=("unknown", "standing"))) == 7 * reps + 1


REAL = ROOT.parent / "shared" / "realdata"
REAL_WALKS = [
    ("opensim-moco-walk/markers_walk.trc", "R.TH", "R.SH"),
    ("opensim-moco-walk/markers_walk.trc", "L.TH", "L.SH"),
    ("vicon-c3d/walking2.c3d", "RTH", "RTB"),
    ("vicon-c3d/walking2.c3d", "LTH", "LTB"),
    ("vicon-c3d/walking5.c3d", "RTH", "RTB"),
    ("vicon-c3d/walking5.c3d", "LTH", "LTB"),
]


@pytest.mark.realdata
@pytest.mark.parametrize("name, thigh, shank", REAL_WALKS)
def test_real_marker_walks_are_walking(name, thigh, shank):
    """Real over-ground (OpenSim, Y-up lab) and treadmill (Vicon C3D, large gaps) walks: most
    frames with all six triad markers are walking, none is a posture, a jump or a turn."""
    path = REAL / name
    if not path.is_file():
        pytest.skip(f"real data folder absent: {path.parent}")
    from analysis.core.estimate import flexion_from_triads
    from analysis.core.kinematics.vertical import legs_vertical
    from analysis.core.options import MethodOptions
    from analysis.ingest.trial import ingest_markers
    from analysis.io.markers import read_markers

    md = read_markers(path)
    pts, _ = ingest_markers(md)

    def tri(prefix):
        return [pts[:, md.labels.index(f"{prefix}{i}")] for i in (1, 2, 3)]

    est = flexion_from_triads(tri(thigh), tri(shank), md.rate_hz, MethodOptions(datum="paper"))
    a, b, r = est.thigh, est.shank, est.result
    up, _ = legs_vertical(a.d_lab_s, b.d_lab_s, est.geometry.u_a, est.geometry.u_b)
    seg = PairedSegments(
        a.d_lab_s, b.d_lab_s, a.gyro_rad_s, b.gyro_rad_s, geometry=est.geometry, up_g=up
    )
    inputs = M.motion_inputs_from_orientations(seg, r.axis_A, r.axis_B, r.flexion_deg)
    tl = M.classify_motion(inputs, md.rate_hz)
    ok = np.isfinite(r.flexion_deg)
    share = float(np.mean(tl.codes[ok] == M.LABELS.index("walking")))
    print(f"\n{name} {thigh}: walking on {share:.0%} of {ok.sum()} complete frames; {tl.summary()}")
    assert share >= 0.7, tl.windows
    assert set(_sequence(tl, 0.0)) <= {"walking", "standing"}, tl.windows
