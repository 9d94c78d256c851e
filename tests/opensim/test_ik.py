"""Tests of analysis.opensim.ik: scaling, filtering, inverse kinematics, CLI (paper 3.3)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from analysis.errors import InputError  # noqa: E402

osim = pytest.importorskip("opensim")

from analysis.core.kinematics.filtering import filter_markers  # noqa: E402
from analysis.io.c3d import write_c3d  # noqa: E402
from analysis.io.mot import read_mot  # noqa: E402
from analysis.opensim.__main__ import main  # noqa: E402
from analysis.opensim.ik import ik_trial, lowpass_for_ik  # noqa: E402
from analysis.opensim.model import (  # noqa: E402
    REFERENCE_HEIGHT_M,
    build_generic_model,
    marker_positions,
    osim_to_lab,
)
from analysis.opensim.runtime import DEFAULT_PARAMS_PATH, load_params  # noqa: E402
from analysis.opensim.scale import scale_subject  # noqa: E402

RATE = 100.0


def _motion(n: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t = np.arange(n) / RATE
    w = 2 * np.pi / 1.2
    c = {
        "pelvis_tx": 0.9 * t,
        "pelvis_rotation": np.deg2rad(8 * np.sin(0.7 * t)),
        "pelvis_list": np.deg2rad(3 * np.sin(w * t)),
        "hip_flexion_r": np.deg2rad(25 * np.sin(w * t)),
        "hip_flexion_l": np.deg2rad(-25 * np.sin(w * t)),
        "hip_adduction_r": np.deg2rad(4 * np.sin(w * t + 0.3)),
        "hip_rotation_l": np.deg2rad(6 * np.sin(w * t)),
        "knee_angle_r": np.deg2rad(35 - 35 * np.cos(w * t)),
        "knee_angle_l": np.deg2rad(30 - 30 * np.cos(w * t + 2.0)),
        "ankle_angle_r": np.deg2rad(12 * np.sin(w * t)),
    }
    return t, c


def _write_trial(model, path, n, extra=True, drop=()):
    """Markers of the model itself at known coordinates -> lab-frame C3D (mm)."""
    _, c = _motion(n)
    labels, p_m = marker_positions(model, c)
    lab_mm = osim_to_lab(p_m * 1000.0)
    keep = [i for i, lab in enumerate(labels) if lab not in drop]
    labels = [labels[i] for i in keep]
    lab_mm = lab_mm[:, keep]
    if extra:  # IMU triad and head markers: in the data, not in the model
        rng = np.random.default_rng(7)
        more = ["RTH1", "RTH2", "RTH3", "HEAD"]
        lab_mm = np.concatenate([lab_mm, rng.normal(500, 10, size=(n, len(more), 3))], axis=1)
        labels = labels + more
    write_c3d(path, labels, lab_mm, RATE)
    return c


@pytest.fixture(scope="module")
def generic(tmp_path_factory):
    return build_generic_model(tmp_path_factory.mktemp("generic") / "generic.osim")


def test_ik_lowpass_is_the_one_filter_minus_3db_at_30hz():
    """The truth's low-pass is analysis.core.kinematics.filtering.filter_markers: zero phase, effective
    6th order, -3 dB at 30 Hz (Winter's double-pass correction; -6 dB uncorrected)."""
    fs = 1000.0
    t = np.arange(8000) / fs
    prm = load_params()
    w30 = np.tan(np.pi * 30.0 / fs)

    def gain(f, corrected=True):  # |H|^2 of a bilinear 3rd-order Butterworth, pre-warped
        wc = w30 / (np.sqrt(2) - 1) ** (1 / 6) if corrected else w30
        return 1.0 / (1.0 + (np.tan(np.pi * f / fs) / wc) ** 6)

    for f in (30.0, 45.0, 60.0, 5.0):
        x = np.sin(2 * np.pi * f * t)[:, None, None] * np.ones((1, 1, 3))
        y = lowpass_for_ik(x, fs, prm)
        np.testing.assert_array_equal(y, filter_markers(x, fs))
        mid = slice(2000, 6000)
        a = np.sqrt(2 * np.mean(y[mid, 0, 0] ** 2))
        assert a == pytest.approx(gain(f), rel=0.02, abs=1e-4)
        assert np.corrcoef(x[mid, 0, 0], y[mid, 0, 0])[0, 1] > 0.999  # zero phase
    assert 20 * np.log10(gain(30.0)) == pytest.approx(-3.01, abs=0.01)
    x = np.sin(2 * np.pi * 30.0 * t)[:, None, None] * np.ones((1, 1, 3))
    old = {**prm, "filter": {**prm["filter"], "correct_cutoff": False}}
    a_old = np.sqrt(2 * np.mean(lowpass_for_ik(x, fs, old)[2000:6000, 0, 0] ** 2))
    assert 20 * np.log10(a_old) == pytest.approx(-6.02, abs=0.1)
    # gaps stay gaps, with or without bridging; a ramp passes
    x = np.cumsum(np.ones((300, 2, 3)), axis=0)
    x[100:110, 1] = np.nan
    for bridge in (False, True):
        p = {**prm, "filter": {**prm["filter"], "bridge_gaps": bridge}}
        y = lowpass_for_ik(x, 100.0, p)
        assert np.isnan(y[100:110, 1]).all() and np.isfinite(y[:, 0]).all()
        np.testing.assert_allclose(y[150:250, 1], x[150:250, 1], atol=1e-6)
    # a 30 Hz low-pass of 50 Hz data (Nyquist 25 Hz) is the identity
    np.testing.assert_array_equal(lowpass_for_ik(x, 50.0, prm), x)


def test_ik_recovers_the_models_own_knee_angle(generic, tmp_path):
    c3d = tmp_path / "S_TUG06.c3d"
    c = _write_trial(generic, c3d, 360)
    res = ik_trial(generic, c3d, tmp_path / "S_TUG06_ik.mot", log_path=tmp_path / "os.log")
    assert res.time_s.size == 360
    for s in "rl":
        err = res.knee_deg(s) - np.rad2deg(c[f"knee_angle_{s}"])
        assert np.max(np.abs(err)) < 0.5, s
    assert np.ptp(res.knee_deg("r")) > 60  # the motion is really there
    summ = res.summary()
    assert summ["marker_rms_m"] < 1e-3 and summ["marker_max_m"] < 3e-3
    assert res.dropped_markers == ["HEAD", "RTH1", "RTH2", "RTH3"]
    assert len(res.markers_used) == 20
    mot, header = read_mot(res.mot_path)
    assert header.in_degrees is True and "knee_angle_r" in mot.columns
    err, _ = read_mot(res.errors_path)
    assert "marker_error_RMS" in err.columns and len(err) == 360
    # written atomically: no temporary files left next to the outputs
    assert not [f.name for f in tmp_path.iterdir() if ".tmp" in f.name]
    assert (tmp_path / "os.log").exists()


def test_cli_ik_window(generic, tmp_path, capsys):
    c3d = tmp_path / "S_TUG07.c3d"
    _write_trial(generic, c3d, 300, extra=False)
    out = tmp_path / "S_TUG07_ik.mot"
    rc = main(
        [
            "ik",
            "--model",
            str(generic),
            "--markers",
            str(c3d),
            "--out",
            str(out),
            "--start",
            "0.5",
            "--end",
            "2.0",
            "--log",
            str(tmp_path / "l.log"),
        ]
    )
    assert rc == 0
    data = read_mot(out)[0].to_numpy()
    assert data[0, 0] == pytest.approx(0.5) and data[-1, 0] == pytest.approx(2.0)
    assert data.shape[0] == 151
    assert "wrote" in capsys.readouterr().out
    # several trials in one process, outputs named after the marker files
    c3d2 = tmp_path / "S_TUG10.c3d"
    c3d2.write_bytes(c3d.read_bytes())
    rc = main(
        [
            "ik",
            "--model",
            str(generic),
            "--markers",
            str(c3d),
            str(c3d2),
            "--out-dir",
            str(tmp_path / "b"),
            "--end",
            "1.0",
            "--log",
            str(tmp_path / "l.log"),
        ]
    )
    assert rc == 0
    for stem in ("S_TUG07", "S_TUG10"):
        d, _ = read_mot(tmp_path / "b" / f"{stem}_ik.mot")
        assert len(d) == 101
    rc = main(["ik", "--model", str(generic), "--markers", str(c3d), str(c3d2), "--out", str(out)])
    assert rc == 2 and "--out-dir" in capsys.readouterr().err


def _segment_lengths(model_path):
    m = osim.Model(str(model_path))
    st = m.initSystem()
    pos = {
        b: m.getBodySet().get(b).getPositionInGround(st)
        for b in ("femur_r", "tibia_r", "calcn_r", "femur_l")
    }
    v = {k: np.array([p.get(0), p.get(1), p.get(2)]) for k, p in pos.items()}
    return {
        "thigh": np.linalg.norm(v["tibia_r"] - v["femur_r"]),
        "shank": np.linalg.norm(v["calcn_r"] - v["tibia_r"]),
        "hips": np.linalg.norm(v["femur_r"] - v["femur_l"]),
    }


def test_scaling_to_a_taller_subject(generic, tmp_path):
    factor = 1.1
    tall = build_generic_model(tmp_path / "tall.osim", height_m=REFERENCE_HEIGHT_M * factor)
    labels, p = marker_positions(tall, {"pelvis_tx": np.full(50, 0.3)})
    static = tmp_path / "T1_static.c3d"
    write_c3d(static, labels, osim_to_lab(p * 1000.0), RATE)
    r = scale_subject(
        static, "T1", tmp_path / "T1", generic_model=generic, log_path=tmp_path / "s.log"
    )
    assert r["model"].name == "T1_scaled.osim" and r["model"].is_file()
    for body in ("pelvis", "femur_r", "tibia_l", "calcn_r"):
        np.testing.assert_allclose(r["scale_factors"][body], factor, rtol=1e-4)
    g, s = _segment_lengths(generic), _segment_lengths(r["model"])
    for k in g:
        assert s[k] / g[k] == pytest.approx(factor, rel=1e-4), k
    # IK with the scaled model on the tall subject's motion recovers the knee angle
    c3d = tmp_path / "T1_TUG06.c3d"
    c = _write_trial(tall, c3d, 200)
    res = ik_trial(
        r["model"], c3d, tmp_path / "T1" / "T1_TUG06_ik.mot", log_path=tmp_path / "s.log"
    )
    assert np.max(np.abs(res.knee_deg("r") - np.rad2deg(c["knee_angle_r"]))) < 0.5


def _run(argv, capsys):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    return rc, err


def test_bad_inputs_exit_2_with_one_line(generic, tmp_path, capsys):
    out = str(tmp_path / "x_ik.mot")
    short = tmp_path / "S_TUG08.c3d"
    _write_trial(generic, short, 100, drop=("RKNM",))
    rc, err = _run(["ik", "--model", str(generic), "--markers", str(short), "--out", out], capsys)
    assert rc == 2 and err.count("\n") == 0 and str(short) in err and "RKNM" in err
    ok = tmp_path / "S_TUG09.c3d"
    _write_trial(generic, ok, 100)
    rc, err = _run(
        ["ik", "--model", str(generic), "--markers", str(ok), "--out", out, "--end", "5"], capsys
    )
    assert rc == 2 and "shorter than the IK window" in err and str(ok) in err
    # a params file asking for a marker the model lacks
    prm = yaml.safe_load(DEFAULT_PARAMS_PATH.read_text())
    prm["ik"]["marker_weights"]["RFOO"] = 1.0
    bad_prm = tmp_path / "bad.yaml"
    bad_prm.write_text(yaml.safe_dump(prm))
    rc, err = _run(
        [
            "ik",
            "--model",
            str(generic),
            "--markers",
            str(ok),
            "--out",
            out,
            "--params",
            str(bad_prm),
        ],
        capsys,
    )
    assert rc == 2 and "model lacks required markers: RFOO" in err
    rc, err = _run(
        ["ik", "--model", str(tmp_path / "none.osim"), "--markers", str(ok), "--out", out], capsys
    )
    assert rc == 2 and "none.osim" in err
    # static trial with a missing marker (absent) and with a marker mostly in gaps
    labels, p = marker_positions(generic, {"pelvis_tx": np.zeros(20)})
    lab = osim_to_lab(p * 1000.0)
    st1 = tmp_path / "S_static1.c3d"
    write_c3d(st1, labels[1:], lab[:, 1:], RATE)
    rc, err = _run(
        ["scale", "--static", str(st1), "--subject", "S", "--out", str(tmp_path / "S")], capsys
    )
    assert rc == 2 and "missing markers: RASI" in err and str(st1) in err
    st2 = tmp_path / "S_static2.c3d"
    lab2 = lab.copy()
    lab2[:15, labels.index("LTOE")] = np.nan
    write_c3d(st2, labels, lab2, RATE)
    with pytest.raises(InputError, match=r"LTOE \(75%\)"):
        scale_subject(st2, "S", tmp_path / "S2", generic_model=generic)


def test_params_file_is_checked(tmp_path):
    p = load_params()
    assert p["filter"]["cutoff_hz"] == 30.0 and p["ik"]["marker_weights"]["RKNE"] > 0
    bad = tmp_path / "p.yaml"
    bad.write_text("filter: {cutoff_hz: 30}\nik: {marker_weights: {RASI: -1}}\nscale: {}\n")
    with pytest.raises(InputError, match="marker_weights.RASI"):
        load_params(bad)
