"""Tests of the reviewed physics of the cohort (params/cohort*.yaml review) and of the
motions of the factorial design: level walking and repeated sit-to-stand, slippage of the
housings over a session, per-session sensor biases and a running filter, the distributed
steel of the room, the static trial's Opal recording.

Independent expectations: distances and counts of the motion protocol; a random walk's
increments; de Vries et al. (2009)'s heading-disturbance profile of a motion lab (29 deg at
5 cm above the floor, 3 deg above 1 m); a sensor's turn-on bias is one draw per power-up.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from analysis.cohort import generate as gen
from analysis.cohort import magfield, world
from analysis.cohort.recording import sensor_errors, simulate_recording
from analysis.layout import ROOT

PARAMS = gen.load_params(ROOT / "params" / "cohort.yaml")
WORLD = world.load_world_params(ROOT / "params" / "cohort_world.yaml")
WORLD["seed"] = PARAMS["seed"]


def _motion(subject: str, kind: str, params=WORLD):
    sp = world.draw_subject(subject, world.world_rng(params, subject), params)
    pl = world.draw_placement(sp, 6, world.world_rng(params, subject, 6, "placement"), params)
    return world.simulate_trial(
        sp, pl, 6, world.world_rng(params, subject, 6, "motion"), params, kind=kind
    )


def test_level_walk_covers_the_distance_without_sitting():
    m = _motion("Y3", "walk")
    x = m.bone_origin_m["pelvis"][:, 0]
    assert abs((x[-1] - x[0]) - WORLD["walk"]["distance_m"]) < 0.25
    assert np.ptp(m.bone_origin_m["pelvis"][:, 1]) < 0.08  # straight: sway only
    flex = m.knee_truth_deg[:, 0]
    assert flex.max() < 75.0  # never seated
    assert m.events["heel_strike_s"].size >= 5 and m.events["seat_off_s"].size == 0
    t0, t1 = m.windows["task"]
    assert 0.5 < t0 < 3.0 and t1 < m.t_s[-1]


def test_sit_to_stand_repetitions():
    m = _motion("Y5", "sts")
    n = WORLD["sts_test"]["repetitions"]
    assert m.events["seat_off_s"].size == n and m.events["seat_on_s"].size == n
    assert m.events["heel_strike_s"].size == 0
    flex = m.knee_truth_deg[:, 0]
    seat_off = m.events["seat_off_s"]
    # seated before each rise, standing between rise and sit (knee ~ standing posture)
    for t in seat_off:
        assert np.interp(t - 0.6, m.t_s, flex) > 70.0
    stand = np.interp(0.5 * (seat_off + m.events["seat_on_s"]), m.t_s, flex)
    assert np.all(stand < 25.0)
    vz = np.gradient(m.markers_m["HEAD"][:, 2], m.t_s)
    assert vz.max() > 0.3 and vz.min() < -0.3  # the head-velocity bounds exist
    assert np.ptp(m.bone_origin_m["pelvis"][:, 0]) < 0.4  # no walking


def test_housings_slip_over_the_session_instead_of_restrapping():
    sp = world.draw_subject("Y6", world.world_rng(WORLD, "Y6"), WORLD)
    circ = np.array(
        [
            world.draw_placement(
                sp, t, world.world_rng(WORLD, "Y6", t, "placement"), WORLD
            ).thigh_circ_deg
            for t in range(16)
        ]
    )
    assert circ[0] == pytest.approx(sp.traits["thigh_circ_deg"], abs=1e-12)  # static = base
    step = np.diff(circ)
    assert 0.3 < np.std(step) < 2.0  # random-walk increments of ~1 deg (params: 1.0)
    # restrap mode: independent jitter of the given SD around the base
    rp = copy.deepcopy(WORLD)
    rp["placement"]["trial_mode"] = "restrap"
    rp["placement"]["trial_circ_sd_deg"] = 4.0
    sp2 = world.draw_subject("Y6", world.world_rng(rp, "Y6"), rp)
    circ2 = [
        world.draw_placement(sp2, t, world.world_rng(rp, "Y6", t, "placement"), rp).thigh_circ_deg
        for t in range(1, 16)
    ]
    assert np.std(np.array(circ2) - sp2.traits["thigh_circ_deg"]) > 2.0


def test_turn_on_bias_is_drawn_once_per_session():
    rng = np.random.default_rng(0)
    a = sensor_errors(PARAMS, "Y4", 1, rng).gyro_bias_rad_s
    b = sensor_errors(PARAMS, "Y4", 1, rng).gyro_bias_rad_s
    c = sensor_errors(PARAMS, "Y5", 1, rng).gyro_bias_rad_s
    assert np.array_equal(a, b) and not np.allclose(a, c)
    per_trial = copy.deepcopy(PARAMS)
    per_trial["imu"]["bias_scope"] = "trial"
    d = sensor_errors(per_trial, "Y4", 1, rng).gyro_bias_rad_s
    e = sensor_errors(per_trial, "Y4", 1, rng).gyro_bias_rad_s
    assert not np.allclose(d, e)


def _heading_sd_deg(room, h):
    xs, ys = np.meshgrid(np.arange(-0.5, 4.01, 0.1), np.arange(-1.0, 1.01, 0.1))
    pts = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, h)])
    b = room(pts)
    e = room.earth_ut
    d = np.degrees(np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(e[1], e[0]))
    return float(np.std((d + 180.0) % 360.0 - 180.0))


def test_room_field_has_the_measured_height_profile():
    room = magfield.build_room(PARAMS["magfield"], np.zeros(2))
    assert 25.0 < _heading_sd_deg(room, 0.05) < 40.0  # de Vries et al. 2009: 29 deg
    assert 2.0 < _heading_sd_deg(room, 1.0) < 4.5  # ... and 3 deg above 1 m
    calm = copy.deepcopy(PARAMS["magfield"])
    calm["disturbance_scale"] = 0.0
    assert _heading_sd_deg(magfield.build_room(calm, np.zeros(2)), 0.05) < 1e-9
    # along a trajectory the steel's field is interpolated between every 8th sample
    path = np.column_stack([np.linspace(0.0, 3.0, 3001), np.full(3001, 0.1), np.full(3001, 0.45)])
    assert np.abs(room.along_path(path) - room(path)).max() < 1e-3  # uT, noise is ~0.4 uT


def test_static_trial_has_an_opal_recording(tmp_path):
    out, man = tmp_path / "synthetic", tmp_path / "data-manifest.csv"
    gen.generate_cohort(
        PARAMS, out, man, ["Y3"], [6], run=gen.GenerateRun(jobs=1, progress=False, root=ROOT)
    )
    from analysis.io.manifest import read_manifest
    from analysis.io.opal import read_opal

    m = read_manifest(man)
    row = m[m["kind"].astype(str) == "static_imu_h5"]
    assert len(row) == 1 and str(row.iloc[0]["path"]).endswith("Y3/Y3_static_opal.h5")
    assert str(row.iloc[0]["trial"]) in ("", "nan", "<NA>")
    op = read_opal(out / "Y3" / "Y3_static_opal.h5")
    assert set(op) == {"Right Thigh", "Right Shank"}
    acc = op["Right Shank"].acc_m_s2
    assert abs(np.median(np.linalg.norm(acc, axis=1)) - 9.81) < 0.1  # standing still


def test_running_filter_starts_the_trial_converged():
    """With the filter warmed up (120 s at rest before the recording), the trial's tilt error
    is smaller than with a filter started with the recording (1-4 s of lead-in only)."""
    from scipy.spatial.transform import Rotation

    def mean_tilt_deg(p):
        errs = []
        for subject in ("Y3", "Y12", "Y15"):
            rec = simulate_recording(p, WORLD, subject, 6)
            for seg in ("thigh", "shank"):
                est = Rotation.from_quat(rec.sensors[seg]["quat_wxyz"], scalar_first=True)
                tru = rec.truth[seg]["rot_enu"]
                c = np.sum(est.inv().apply([0, 0, 1]) * tru.inv().apply([0, 0, 1]), axis=1)
                errs.append(np.degrees(np.arccos(np.clip(c, -1, 1))).mean())
        return float(np.mean(errs))

    cold = copy.deepcopy(PARAMS)
    cold["imu"]["filter_warmup_s"] = 0.0
    warm_err, cold_err = mean_tilt_deg(PARAMS), mean_tilt_deg(cold)
    assert warm_err < 0.9 * cold_err and warm_err < 1.5
