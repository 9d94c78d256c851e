"""Tests of the command line ``python -m analysis angle`` (analysis.cli).

Marker files are written with the project's own writers (analysis.io.trc / analysis.io.c3d)
from a synthetic planar leg: a thigh swinging about the hip and a shank flexing about the
knee (known flexion waveform), each with a 3-marker triad.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis.io.c3d import write_c3d
from analysis.io.trc import write_trc
from analysis.layout import ROOT
from tests.synthetic import gait_angles

REPO = ROOT
RATE_HZ = 100.0
LABELS = ["T1", "T2", "T3", "S1", "S2", "S3", "KNEE"]


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


def _gait(t):
    """Knee flexion (deg, 4-71: a stride minimum of 4 deg) and thigh pitch (rad) of level
    walking at 1 stride/s, the waveforms of tests/synthetic.py (gait_angles): a fast forward
    swing and a slow stance, so that the motion classes find the strides."""
    hip_deg, knee_deg = gait_angles(np.asarray(t, float) % 1.0)
    return knee_deg, np.deg2rad(hip_deg)


def synthetic_leg(n=400, still=False):
    """Markers (N, 7, 3) mm and the flexion truth (deg), lab Z up, knee axis = lab y."""
    t = np.arange(n) / RATE_HZ
    flex, hip_ang = _gait(t)  # deg, rad (thigh pitch)
    if still:
        flex, hip_ang = np.zeros(n), np.zeros(n)
    # pitch about +y tilts -z toward -x; with thigh forward (hip flexion) the thigh turns by
    # -hip_ang about y, the shank by flexion in the opposite sense (backwards)
    r_t = _ry(-hip_ang)
    r_s = _ry(-hip_ang + np.deg2rad(flex))
    hip = np.stack([1000 * t, 0 * t, 900 + 0 * t], -1)
    knee = hip + r_t @ np.array([0, 0, -420.0])
    tri_t = np.array([[40, -80, -180], [60, -75, -230], [30, -85, -250]], float)
    tri_s = np.array([[30, -60, -120], [55, -55, -160], [25, -62, -190]], float)
    mt = hip[:, None] + np.einsum("kij,mj->kmi", r_t, tri_t)
    ms = knee[:, None] + np.einsum("kij,mj->kmi", r_s, tri_s)
    pts = np.concatenate([mt, ms, knee[:, None]], axis=1)
    return pts, flex


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "analysis", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )


def _assert_bad(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ")
    for s in needles:
        assert s in lines[0], (s, lines[0])


@pytest.fixture(scope="module")
def trc_file(tmp_path_factory):
    pts, flex = synthetic_leg()
    p = tmp_path_factory.mktemp("cli") / "leg.trc"
    write_trc(p, LABELS, pts, RATE_HZ)
    return p, flex


TRIADS = ("--thigh", "T1,T2,T3", "--shank", "S1,S2,S3")


@pytest.mark.parametrize("frame", ["B", "A"])
def test_angle_trc_outputs(trc_file, tmp_path, frame):
    path, flex = trc_file
    out = tmp_path / "flex.csv"
    proc = run_cli("angle", "--markers", path, *TRIADS, "--frame", frame, "--out", out)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out)
    assert list(df.columns) == ["time_s", "flexion_deg"]
    assert len(df) == len(flex)
    np.testing.assert_allclose(df.time_s, np.arange(len(flex)) / RATE_HZ, atol=1e-9)
    d = df.flexion_deg.to_numpy() - flex
    assert np.abs(d - d.mean()).max() < 0.05  # exact planar hinge, positive flexion
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["frame"] == frame
    assert meta["sample_rate_hz"] == pytest.approx(RATE_HZ, rel=1e-9)
    # the sign itself is checked above (d is constant, flexion positive); which rule decided:
    assert meta["sign_rule"] in (
        "swing-flexion:gyroscope",
        "straight-leg:marker-functional-centre",
        "progression:marker-functional-centre",
    )
    assert meta["sign_confident"] is True
    assert meta["sign_evidence"] and all(
        {"rule", "vote", "decisive"} <= set(e) for e in meta["sign_evidence"]
    )
    assert len(meta["axis_A"]) == 3 and len(meta["axis_B"]) == 3
    assert meta["quality"] > 0.999
    assert meta["inputs"]["labels"] == {"thigh": ["T1", "T2", "T3"], "shank": ["S1", "S2", "S3"]}
    import hashlib

    assert meta["inputs"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    from analysis import __version__

    assert meta["package_version"] == __version__


def test_angle_c3d_with_gaps_keeps_rows(tmp_path):
    pts, flex = synthetic_leg()
    pts[50:80, 4] = np.nan  # shank marker gap of 0.3 s: longer than the 0.1 s gap fill
    pts[120:125, 1] = np.nan  # thigh marker gap of 0.05 s: filled before the low-pass
    p = tmp_path / "leg.c3d"
    write_c3d(p, LABELS, pts, RATE_HZ)
    out = tmp_path / "o.csv"
    proc = run_cli("angle", "--markers", p, *TRIADS, "--out", out)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out)
    assert len(df) == len(flex)
    assert df.flexion_deg[50:80].isna().all()
    assert df.flexion_deg[120:125].notna().all()
    ok = df.flexion_deg.notna().to_numpy()
    assert ok.sum() == len(flex) - 30
    d = df.flexion_deg.to_numpy()[ok] - flex[ok]
    assert np.abs(d - d.mean()).max() < 0.05
    # empty cells, not "nan"
    assert out.read_text().splitlines()[51] == "0.500000,"
    # --lowpass-hz 0: the markers as stored, the short gap stays a gap
    proc = run_cli("angle", "--markers", p, *TRIADS, "--lowpass-hz", "0", "--out", out)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out)
    assert df.flexion_deg[120:125].isna().all() and df.flexion_deg.notna().sum() == len(flex) - 35
    assert json.loads(out.with_suffix(".json").read_text())["inputs"]["lowpass_hz"] == 0.0


def test_missing_file(tmp_path):
    f = tmp_path / "nope.trc"
    _assert_bad(run_cli("angle", "--markers", f, *TRIADS, "--out", tmp_path / "o.csv"), str(f))


def test_unknown_extension(tmp_path):
    f = tmp_path / "leg.xyz"
    f.write_text("hello\n")
    _assert_bad(run_cli("angle", "--markers", f, *TRIADS, "--out", tmp_path / "o.csv"), str(f))


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_corrupt_c3d(tmp_path, damage):
    pts, _ = synthetic_leg(n=100)
    f = tmp_path / "leg.c3d"
    write_c3d(f, LABELS, pts, RATE_HZ)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2] if damage == "truncate" else b"\x00\x13" * 700)
    _assert_bad(run_cli("angle", "--markers", f, *TRIADS, "--out", tmp_path / "o.csv"), str(f))
    assert not (tmp_path / "o.csv").exists()


def test_unknown_label_lists_available(trc_file, tmp_path):
    path, _ = trc_file
    proc = run_cli(
        "angle",
        "--markers",
        path,
        "--thigh",
        "T1,T2,XX9",
        "--shank",
        "S1,S2,S3",
        "--out",
        tmp_path / "o.csv",
    )
    _assert_bad(proc, "XX9", "available", "T1", "KNEE")


def test_a_missing_triad_lists_the_files_markers(trc_file, tmp_path):
    """Without --thigh (or --shank) the one-line error says what to give and lists the
    markers the file has; a file that cannot be read lists nothing (its error comes when the
    triads are given)."""
    path, _ = trc_file
    proc = run_cli("angle", "--markers", path, "--shank", "S1,S2,S3", "--out", tmp_path / "o.csv")
    _assert_bad(proc, "--thigh: required: three thigh markers", "leg.trc has T1, T2, T3, S1")
    proc = run_cli("angle", "--markers", path, "--thigh", "T1,T2,T3", "--out", tmp_path / "o.csv")
    _assert_bad(proc, "--shank: required: three shank markers", "KNEE")
    bad = tmp_path / "bad.trc"
    bad.write_text("not a trc\n")
    proc = run_cli("angle", "--markers", bad, "--out", tmp_path / "o.csv")
    _assert_bad(proc, "--thigh: required")
    assert "has" not in proc.stderr


def test_bad_triad_spec(trc_file, tmp_path):
    path, _ = trc_file
    proc = run_cli(
        "angle",
        "--markers",
        path,
        "--thigh",
        "T1,T2",
        "--shank",
        "S1,S2,S3",
        "--out",
        tmp_path / "o.csv",
    )
    _assert_bad(proc, "--thigh")


def test_a_marker_twice_in_one_triad_is_refused(trc_file, tmp_path):
    # (a marker in both triads is allowed: tests/test_realdata_cli.py, a shared knee marker)
    path, _ = trc_file
    proc = run_cli(
        "angle", "--markers", path, "--thigh", "T1,T2,T1", "--shank", "S1,S2,S3",
        "--out", tmp_path / "o.csv",
    )  # fmt: skip
    _assert_bad(proc, "--thigh", "'T1' twice in one triad")


def test_too_few_usable_frames(tmp_path):
    pts, _ = synthetic_leg()
    pts[15:, 0] = np.nan
    f = tmp_path / "gappy.trc"
    write_trc(f, LABELS, pts, RATE_HZ)
    _assert_bad(
        run_cli("angle", "--markers", f, *TRIADS, "--out", tmp_path / "o.csv"),
        str(f),
        "too few usable frames",
    )


def test_axis_undefined_when_still(tmp_path):
    pts, _ = synthetic_leg(still=True)
    pts = pts + np.random.default_rng(0).normal(0, 0.01, pts.shape)  # 10 micrometre jitter
    f = tmp_path / "still.trc"
    write_trc(f, LABELS, pts, RATE_HZ)
    _assert_bad(
        run_cli("angle", "--markers", f, *TRIADS, "--out", tmp_path / "o.csv"),
        str(f),
        "axis undefined",
    )


def test_in_process_main_returns_2(tmp_path, capsys):
    from analysis.cli import main

    assert main(["angle", "--markers", str(tmp_path / "x.c3d"), *TRIADS, "--out", "o.csv"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "x.c3d" in err


def _imu_records(n=600, offset_b=3):
    """Opal-like records from the synthetic leg: triad orientation, discrete gyro and
    accelerometer (second difference of the triad centre + gravity, lab Z up)."""
    from analysis.core.sensors.simimu import simulated_imu

    pts, flex = synthetic_leg(n=n)
    recs = {}
    for name, sl in (("Right Thigh", slice(0, 3)), ("Right Shank", slice(3, 6))):
        s = simulated_imu(*(pts[:, i] for i in range(sl.start, sl.stop)), RATE_HZ)
        p_m = s.origin / 1000.0
        dt = 1.0 / RATE_HZ
        acc = np.gradient(np.gradient(p_m, dt, axis=0), dt, axis=0) + [0, 0, 9.81]
        recs[name] = {
            "sensor_id": str(1000 + len(recs)),
            "time_us": (10**15 + np.arange(n) * 10_000).astype(np.uint64),
            "quat_wxyz": s.quat_wxyz,
            "gyro_rad_s": s.gyro_rad_s,
            "acc_m_s2": np.einsum("kji,kj->ki", s.d_lab_s, acc),
            "mag_ut": np.zeros((n, 3)),
            "rate_hz": RATE_HZ,
        }
    # the shank record starts a few samples later: pairing must use time_us
    b = recs["Right Shank"]
    for k in ("time_us", "quat_wxyz", "gyro_rad_s", "acc_m_s2", "mag_ut"):
        b[k] = b[k][offset_b:]
    return recs, flex


def _series(recs: dict) -> dict:
    """The Opal-like records as :class:`ImuSeries` on seconds since the first thigh sample."""
    from analysis.core.sensors.imu import ImuSeries

    t0 = int(recs["Right Thigh"]["time_us"][0])
    return {
        name: ImuSeries(
            (r["time_us"].astype(np.int64) - t0) / 1e6,
            r["quat_wxyz"],
            r["gyro_rad_s"],
            r["acc_m_s2"],
            r["mag_ut"],
        )
        for name, r in recs.items()
    }


def test_imu_path_pairs_on_time_and_decides_sign_from_accelerometers():
    from analysis.angle import angle_from_sensors

    recs, flex = _imu_records()
    time_s, res, info = angle_from_sensors(_series(recs), "Right Thigh", "Right Shank")
    assert len(time_s) == len(flex) - 3 and time_s[0] == 0.0
    d = res.flexion_deg - flex[3:]
    assert np.abs(d - d.mean()).max() < 0.05
    # sign right (checked above); the leg walks (tests/synthetic.py gait waveforms): the swing
    # of gait decides, confidently, and the straight-leg bound reads the accelerometer joint
    # position (a 4-71 deg gait stays within its bias bound: no vote)
    assert res.sign_rule == "swing-flexion:gyroscope" and res.sign_confident
    bound = next(e for e in res.sign_evidence if e.rule == "straight-leg")
    assert bound.vote == 0 and info["geometry"]["source"] == "accelerometer-joint-position"
    assert res.motion is not None and res.motion.seconds("walking") > 2.0
    assert info["n_frames"] == len(flex) - 3


def test_imu_path_unknown_label():
    from analysis.angle import angle_from_sensors
    from analysis.errors import InputError

    recs, _ = _imu_records(n=100)
    with pytest.raises(InputError, match="available: Right Thigh, Right Shank"):
        angle_from_sensors(_series(recs), "Left Thigh", "Right Shank", source="x.h5")


def test_imu_cli_missing_file(tmp_path):
    f = tmp_path / "none.h5"
    proc = run_cli("angle", "--imu", f, "--thigh", "A", "--shank", "B", "--out", tmp_path / "o.csv")
    _assert_bad(proc, str(f))


def test_imu_cli_end_to_end_with_opal_file(tmp_path):
    from analysis.io.opal import write_opal

    recs, flex = _imu_records()
    f = write_opal(tmp_path / "trial_opal.h5", recs)
    out = tmp_path / "imu.csv"
    proc = run_cli(
        "angle", "--imu", f, "--thigh", "Right Thigh", "--shank", "Right Shank", "--out", out
    )
    assert proc.returncode == 0, proc.stderr
    df = pd.read_csv(out)
    assert list(df.columns) == ["time_s", "flexion_deg"] and len(df) == len(flex) - 3
    d = df.flexion_deg.to_numpy() - flex[3:]
    assert np.abs(d - d.mean()).max() < 0.05
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["inputs"]["kind"] == "imu"
    assert meta["sign_rule"] == "swing-flexion:gyroscope" and meta["sign_confident"]
    assert meta["inputs"]["geometry"]["source"] == "accelerometer-joint-position"
    assert any(w["label"] == "walking" for w in meta["motion"]["windows"])
    assert meta["sample_rate_hz"] == pytest.approx(RATE_HZ, rel=1e-9)
    bad = run_cli(
        "angle", "--imu", f, "--thigh", "Left Thigh", "--shank", "Right Shank", "--out", out
    )
    _assert_bad(bad, "Left Thigh", "available")
    recs["Right Shank"]["quat_wxyz"] = None
    g = write_opal(tmp_path / "noquat_opal.h5", recs)
    bad = run_cli(
        "angle", "--imu", g, "--thigh", "Right Thigh", "--shank", "Right Shank", "--out", out
    )
    _assert_bad(bad, "Right Shank", "orientation")


def test_imu_cli_missing_sensor_name_lists_the_sensors(tmp_path):
    from analysis.io.opal import write_opal

    recs, _ = _imu_records()
    f = write_opal(tmp_path / "trial_opal.h5", recs)
    proc = run_cli("angle", "--imu", f, "--thigh", "Right Thigh", "--out", tmp_path / "o.csv")
    _assert_bad(proc, "--shank: required: the shank sensor's name", "Right Shank (")


def test_imu_cli_sensor_by_id_in_a_file_with_an_unlabelled_damaged_sensor(tmp_path):
    """Real recordings carry sensors the user does not ask for (unlabelled, or partly
    written): they do not refuse the file; a sensor can be named by its ID."""
    import h5py

    from analysis.io.opal import write_opal

    recs, flex = _imu_records()
    f = write_opal(tmp_path / "trial_opal.h5", recs)
    ids = {lab: r["sensor_id"] for lab, r in recs.items()}
    with h5py.File(f, "r+") as h:
        h.create_group("Sensors/9999/Configuration")
        h["Sensors/9999/Time"] = np.arange(3, dtype=np.uint64)
    out = tmp_path / "imu.csv"
    proc = run_cli(
        "angle", "--imu", f, "--thigh", ids["Right Thigh"], "--shank", "right shank", "--out", out
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    d = pd.read_csv(out).flexion_deg.to_numpy() - flex[3:]
    assert np.abs(d - d.mean()).max() < 0.05
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["inputs"]["sensors"]["thigh"] == {
        "id": ids["Right Thigh"], "label": "Right Thigh", "format": "apdm-h5", "file": str(f)
    }  # fmt: skip
    bad = run_cli("angle", "--imu", f, "--thigh", "9998", "--shank", "Right Shank", "--out", out)
    _assert_bad(bad, "9998", "available: Right Thigh (", "9999")
    bad = run_cli("angle", "--imu", f, "--thigh", "9999", "--shank", "Right Shank", "--out", out)
    _assert_bad(bad, "/Sensors/9999/Accelerometer: missing dataset")
    bad = run_cli(
        "angle", "--imu", f, "--thigh", ids["Right Thigh"], "--shank", "Right Thigh", "--out", out
    )  # fmt: skip
    _assert_bad(bad, "--thigh/--shank", "name one sensor")


# ------------------------------------------------------------------ method options (D)
def _raw_opal_records():
    """Opal records of the noise-free synthetic hinge with raw accelerometer and magnetometer
    (tests/core/sensors/test_orientation.py) and its exact orientations as the 'onboard' ones."""
    from tests.synthetic import raw_hinge

    _, imu, _ = raw_hinge(seed=5, duration_s=20.0)
    recs = {}
    for name, s in (("Right Thigh", imu["thigh"]), ("Right Shank", imu["shank"])):
        n = s.time_s.size
        recs[name] = {
            "sensor_id": str(2000 + len(recs)),
            "time_us": (10**15 + np.arange(n) * 10_000).astype(np.uint64),
            "quat_wxyz": s.quat_wxyz,
            "gyro_rad_s": s.gyro_rad_s,
            "acc_m_s2": s.acc_m_s2,
            "mag_ut": s.mag_ut,
            "rate_hz": 100.0,
        }
    return recs


def test_imu_cli_orientation_and_axis_options(tmp_path):
    from analysis.io.opal import write_opal

    f = write_opal(tmp_path / "raw_opal.h5", _raw_opal_records())
    base = ["angle", "--imu", f, "--thigh", "Right Thigh", "--shank", "Right Shank"]
    flex = {}
    for orientation, axis in (
        ("onboard", "pca"),
        ("vqf-offline", "olsson"),
        ("vqf6d-heading", "seel"),
    ):
        out = tmp_path / f"{orientation}_{axis}.csv"
        proc = run_cli(*base, "--orientation", orientation, "--axis", axis, "--out", out)
        assert proc.returncode == 0, proc.stderr
        meta = json.loads(out.with_suffix(".json").read_text())
        opts = meta["method_options"]
        assert opts["orientation"] == orientation and opts["axis"] == axis
        assert opts["axis_quality"]["name"] and np.isfinite(opts["axis_quality"]["value"])
        flex[orientation] = pd.read_csv(out).flexion_deg.to_numpy()
    # the raw-signal options reproduce the exact-orientation angle (after the filters settle)
    for o in ("vqf-offline", "vqf6d-heading"):
        d = (flex[o] - flex["onboard"])[500:]
        assert np.sqrt(np.mean((d - d.mean()) ** 2)) < 0.5, o


def test_method_option_errors_are_one_line(tmp_path, trc_file):
    from analysis.io.opal import write_opal

    recs = _raw_opal_records()
    f = write_opal(tmp_path / "raw_opal.h5", recs)
    base = ["angle", "--imu", f, "--thigh", "Right Thigh", "--shank", "Right Shank", "--out"]
    _assert_bad(
        run_cli(*base, tmp_path / "o.csv", "--orientation", "kalman"), "--orientation", "kalman"
    )
    _assert_bad(run_cli(*base, tmp_path / "o.csv", "--axis", "svd"), "--axis", "svd")
    _assert_bad(
        run_cli("angle", "--markers", trc_file, *TRIADS, "--orientation", "vqf-offline", "--out", tmp_path / "o.csv"),
        "--orientation", "only with --imu",
    )  # fmt: skip
    for r in recs.values():
        r["mag_ut"] = np.zeros_like(r["mag_ut"])
    g = write_opal(tmp_path / "nomag_opal.h5", recs)
    bad = run_cli("angle", "--imu", g, "--thigh", "Right Thigh", "--shank", "Right Shank",
                  "--orientation", "vqf-offline", "--out", tmp_path / "o.csv")  # fmt: skip
    _assert_bad(bad, "magnetometer", "vqf6d-heading")


# ------------------------------------------------------------------ absolute-angle datum (C2)
def _leg_points(flex_deg, hip_rad):
    """Markers (N, 7, 3) of the planar leg of :func:`synthetic_leg` for given flexion (deg)
    and thigh pitch (rad) series: straight and vertical at flex = hip = 0."""
    n = len(flex_deg)
    t = np.arange(n) / RATE_HZ
    r_t = _ry(-np.asarray(hip_rad, float))
    r_s = _ry(-np.asarray(hip_rad, float) + np.deg2rad(flex_deg))
    hip = np.stack([1000 * t, 0 * t, 900 + 0 * t], -1)
    knee = hip + r_t @ np.array([0, 0, -420.0])
    tri_t = np.array([[40, -80, -180], [60, -75, -230], [30, -85, -250]], float)
    tri_s = np.array([[30, -60, -120], [55, -55, -160], [25, -62, -190]], float)
    mt = hip[:, None] + np.einsum("kij,mj->kmi", r_t, tri_t)
    ms = knee[:, None] + np.einsum("kij,mj->kmi", r_s, tri_s)
    return np.concatenate([mt, ms, knee[:, None]], axis=1)


def _standing_then_walking(n_still=150, n=600):
    """1.5 s of quiet upright stance (straight leg, tiny sway), then the gait-like motion."""
    t = np.arange(n) / RATE_HZ
    still = np.arange(n) < n_still
    tm = t - t[n_still]
    ramp = np.clip(tm / 0.3, 0.0, 1.0)
    knee, pitch = _gait(tm)
    flex = np.where(still, 0.0, ramp * knee)
    hip = np.where(still, 0.002 * np.sin(2 * np.pi * 0.5 * t), ramp * pitch)
    return _leg_points(flex, hip), flex


def _datum_meta(out):
    return json.loads(out.with_suffix(".json").read_text())["datum"]


def _main(capsys, *args):
    """``python -m analysis`` in-process (same code as the subprocess runs above, without the
    interpreter start-up): returns (exit status, stderr)."""
    from analysis.cli import main

    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().err


def _assert_bad_main(result, *needles):
    rc, err = result
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for s in needles:
        assert s in lines[0], (s, lines[0])


def test_datum_auto_is_the_default_and_recorded(trc_file, tmp_path, capsys):
    path, flex = trc_file
    out_auto, out_paper = tmp_path / "auto.csv", tmp_path / "paper.csv"
    assert _main(capsys, "angle", "--markers", path, *TRIADS, "--out", out_auto)[0] == 0
    rc, err = _main(
        capsys, "angle", "--markers", path, *TRIADS, "--datum", "paper", "--out", out_paper
    )
    assert rc == 0, err
    d = _datum_meta(out_auto)
    assert d["method"] == "auto" and d["rule"] == "gait-extension:walking"
    assert d["uncertainty_deg"] > 0 and d["value_deg"] == d["all_datums_deg"]["auto"]
    assert {e["rule"].split(":")[0] for e in d["evidence"]} >= {"quiet-upright", "gait-extension"}
    assert _datum_meta(out_paper)["method"] == "paper" and _datum_meta(out_paper)["value_deg"] == 0
    auto = pd.read_csv(out_auto).flexion_deg.to_numpy()
    paper = pd.read_csv(out_paper).flexion_deg.to_numpy()
    # the datum is one constant, the output stays in (-180, 180]
    np.testing.assert_allclose((paper - auto - d["value_deg"] + 180) % 360 - 180, 0, atol=1e-5)
    assert np.all((auto > -180) & (auto <= 180))
    # this leg's stride minimum is 4 deg of flexion; the walking prior puts it at 2.5 deg
    assert np.mean(auto - flex) == pytest.approx(-1.5, abs=0.1)


def test_datum_static_interval_and_static_file_zero_the_standing_leg(tmp_path, capsys):
    pts, flex = _standing_then_walking()
    f = tmp_path / "trial.trc"
    write_trc(f, LABELS, pts, RATE_HZ)
    still = tmp_path / "static.trc"
    write_trc(still, LABELS, _leg_points(np.zeros(200), np.zeros(200)), RATE_HZ)
    outs = {}
    for name, extra in (
        ("auto", []),
        ("interval", ["--datum", "static", "--static-interval", "0.2,1.3"]),
        ("file", ["--datum", "static", "--static", still]),
    ):
        outs[name] = tmp_path / f"{name}.csv"
        rc, err = _main(capsys, "angle", "--markers", f, *TRIADS, *extra, "--out", outs[name])
        assert rc == 0, err
        x = pd.read_csv(outs[name]).flexion_deg.to_numpy()
        assert np.abs(x[:140]).max() < 0.05, name  # the straight standing leg is 0
        assert np.abs(x - flex).max() < 0.3, name  # (the 30 Hz low-pass rounds the start)
    assert _datum_meta(outs["auto"])["rule"] == "quiet-upright"
    assert _datum_meta(outs["interval"])["rule"] == "static-interval"
    d = _datum_meta(outs["file"])
    assert d["rule"] == "static-file" and d["source"] == str(still)
    import hashlib

    assert d["static_sha256"] == hashlib.sha256(still.read_bytes()).hexdigest()


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--datum", "zero"], ["--datum", "unknown datum 'zero'", "auto, static, paper"]),
        (["--static-interval", "0,1"], ["--static-interval", "only with --datum static"]),
        (["--static", "STATIC"], ["--static", "only with --datum static"]),
        (["--datum", "static"], ["--datum static", "--static FILE or --static-interval"]),
        (
            ["--datum", "static", "--static", "STATIC", "--static-interval", "0,1"],
            ["give one of them"],
        ),
        (["--datum", "static", "--static-interval", "1,x"], ["--static-interval", "T0 < T1"]),
        (["--datum", "static", "--static-interval", "2,1"], ["--static-interval", "T0 < T1"]),
        (["--datum", "static", "--static-interval", "5,9"], ["static interval", "outside"]),
        (["--datum", "static", "--static-interval", "2,4"], ["not a quiet upright stance"]),
        (["--datum", "static", "--static", "MOVING"], ["moving.trc", "not a quiet upright"]),
        (["--datum", "static", "--static", "NOLABELS"], ["nolabels.trc:T1", "not found"]),
        (["--datum", "static", "--static", "MISSING"], ["missing.trc", "file not found"]),
    ],
)
def test_datum_option_errors_are_one_line(tmp_path, capsys, extra, needles):
    pts, _ = _standing_then_walking()
    f = tmp_path / "trial.trc"
    write_trc(f, LABELS, pts, RATE_HZ)
    files = {"STATIC": tmp_path / "static.trc", "MOVING": tmp_path / "moving.trc"}
    write_trc(files["STATIC"], LABELS, _leg_points(np.zeros(200), np.zeros(200)), RATE_HZ)
    write_trc(files["MOVING"], LABELS, pts[200:], RATE_HZ)
    files["NOLABELS"] = tmp_path / "nolabels.trc"
    write_trc(files["NOLABELS"], [f"X{i}" for i in range(7)], pts[:200], RATE_HZ)
    files["MISSING"] = tmp_path / "missing.trc"
    extra = [str(files.get(a, a)) for a in extra]
    out = tmp_path / "o.csv"
    _assert_bad_main(
        _main(capsys, "angle", "--markers", f, *TRIADS, *extra, "--out", out), *needles
    )
    assert not (tmp_path / "o.csv").exists()


def _imu_records_from(pts):
    """Opal-like records of a marker leg (as :func:`_imu_records`, shared clock)."""
    from analysis.core.sensors.simimu import simulated_imu

    n = pts.shape[0]
    recs = {}
    for name, sl in (("Right Thigh", slice(0, 3)), ("Right Shank", slice(3, 6))):
        s = simulated_imu(*(pts[:, i] for i in range(sl.start, sl.stop)), RATE_HZ)
        dt = 1.0 / RATE_HZ
        acc = np.gradient(np.gradient(s.origin / 1000.0, dt, axis=0), dt, axis=0) + [0, 0, 9.81]
        recs[name] = {
            "sensor_id": str(1000 + len(recs)),
            "time_us": (10**15 + np.arange(n) * 10_000).astype(np.uint64),
            "quat_wxyz": s.quat_wxyz,
            "gyro_rad_s": s.gyro_rad_s,
            "acc_m_s2": np.einsum("kji,kj->ki", s.d_lab_s, acc),
            "mag_ut": np.zeros((n, 3)),
            "rate_hz": RATE_HZ,
        }
    return recs


def test_imu_datum_static_file_and_auto_from_the_accelerometers(tmp_path, capsys):
    from analysis.io.opal import write_opal

    pts, flex = _standing_then_walking()
    f = write_opal(tmp_path / "trial_opal.h5", _imu_records_from(pts))
    still = write_opal(
        tmp_path / "static_opal.h5", _imu_records_from(_leg_points(np.zeros(200), np.zeros(200)))
    )
    base = ["angle", "--imu", f, "--thigh", "Right Thigh", "--shank", "Right Shank"]
    for name, extra, rule in (
        ("auto", [], "quiet-upright"),
        ("file", ["--datum", "static", "--static", still], "static-file"),
        ("interval", ["--datum", "static", "--static-interval", "0.2,1.3"], "static-interval"),
    ):
        out = tmp_path / f"{name}.csv"
        rc, err = _main(capsys, *base, *extra, "--out", out)
        assert rc == 0, err
        assert _datum_meta(out)["rule"] == rule
        x = pd.read_csv(out).flexion_deg.to_numpy()[20:-20]
        # the standing leg is 0 whichever sign the sign rule chose (tested elsewhere): a datum
        # from the standing vertical flips with the axes
        sign = np.sign(np.corrcoef(x, flex[20:-20])[0, 1])
        assert np.abs(sign * x - flex[20:-20]).max() < 0.5, name
    recs = _imu_records_from(pts[:200])
    recs["Left Thigh"] = recs.pop("Right Thigh")
    g = write_opal(tmp_path / "other_opal.h5", recs)
    bad = _main(capsys, *base, "--datum", "static", "--static", g, "--out", tmp_path / "o.csv")
    _assert_bad_main(bad, "other_opal.h5:Right Thigh", "available")
