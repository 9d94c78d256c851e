"""``python -m analysis angle`` on every IMU form a lab holds (issue "Every common IMU recording
in"): one synthetic walking leg (tests/synthetic.py: make_leg, lateral sensors) written as an
Xsens pair, an OpenSense folder, an APDM CSV, an Opal HDF5 file, OpenSim's orientation-only
table, a C3D file's analog channels and a plain table with a column map, each read back
through the command line. Every form must give the same knee angle as the leg's truth (the
file's own rounding aside) with the sign decided, and the form's flags are checked."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from analysis.cli import main
from analysis.io.c3d import write_c3d
from analysis.io.opal import write_opal
from tests.io.imu_corpus import Truth, apdm_test_name_csv, write, xsens_text
from tests.synthetic import make_leg

RATE_HZ = 100.0
EARTH_UT = np.array([0.0, 20.0, -40.0])


@pytest.fixture(scope="module")
def leg():
    """The walking leg's two sensors as corpus truths (20 s, 100 Hz) and its knee angle."""
    h = make_leg("gait", "lateral", seed=4, rate_hz=RATE_HZ)
    n = h["theta_deg"].size
    t = np.arange(n) / RATE_HZ
    out = {}
    for seg, key in (("thigh", "a"), ("shank", "b")):
        d = h[f"d_g_{key}"]
        q = h[f"q_{key}"]
        mag = np.einsum("kji,j->ki", d, EARTH_UT)
        out[seg] = Truth(t, q, h[f"gyro_{key}"], h[f"acc_{key}"], mag)
    return out, h["theta_deg"]


def _run(args, out):
    rc = main(["angle", *map(str, args), "--out", str(out)])
    assert rc == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    return pd.read_csv(out), meta


def _agree(df, theta, meta, tol_deg=1.0):
    """The CLI's angle follows the truth (zero-mean, over the rows it computed) with the
    flexion sign decided confidently by a gait rule."""
    y = df.flexion_deg.to_numpy()
    x = np.interp(df.time_s.to_numpy(), np.arange(theta.size) / RATE_HZ, theta)
    ok = np.isfinite(y)
    assert ok.mean() > 0.95
    d = y[ok] - x[ok]
    assert np.sqrt(np.mean((d - d.mean()) ** 2)) < tol_deg
    assert meta["sign_confident"] and meta["sign_rule"].startswith(("swing-flexion", "gait-swing"))


def test_xsens_pair_and_opensense_folder(leg, tmp_path):
    trs, theta = leg
    files = {}
    for seg, dev in (("thigh", "00B4227B"), ("shank", "00B421AF")):
        text = xsens_text(
            trs[seg],
            header="old",
            orientation="quat",
            device=dev,
            counter=np.arange(65000, 65000 + trs[seg].n) % 65536,
        )
        files[seg] = write(tmp_path / f"walk-000_{dev}.txt", text)
    df, meta = _run(
        ["--thigh-imu", files["thigh"], "--shank-imu", files["shank"]], tmp_path / "a.csv"
    )
    _agree(df, theta, meta)
    assert (
        meta["inputs"]["format"] == "xsens-txt"
        and meta["inputs"]["sensors"]["thigh"]["id"] == "00B4227B"
    )
    xml = tmp_path / "myIMUMappings.xml"
    xml.write_text(
        "<?xml version='1.0' encoding='UTF-8'?><OpenSimDocument Version='40000'>"
        "<XsensDataReaderSettings><trial_prefix>walk-000_</trial_prefix><ExperimentalSensors>"
        "<ExperimentalSensor name='00B4227B'><name_in_model>femur_r_imu</name_in_model></ExperimentalSensor>"
        "<ExperimentalSensor name='00B421AF'><name_in_model>tibia_r_imu</name_in_model></ExperimentalSensor>"
        "</ExperimentalSensors></XsensDataReaderSettings></OpenSimDocument>"
    )
    df2, meta2 = _run(
        ["--imu-folder", tmp_path, "--mappings", xml, "--thigh", "femur_r", "--shank", "tibia_r"],
        tmp_path / "b.csv",
    )
    np.testing.assert_allclose(df2.flexion_deg, df.flexion_deg, atol=1e-9)
    assert meta2["inputs"]["sensors"]["shank"]["label"] == "tibia_r_imu"


def _opal_walk(trs, path):
    """The walking leg's two sensors as an Opal v5 file ("Right Thigh" ID 11, "Right Shank"
    ID 12)."""
    recs = {
        lab: {
            "sensor_id": sid, "time_us": (1_700_000_000_000_000 + np.round(tr.time_s * 1e6)).astype(np.uint64),
            "acc_m_s2": tr.acc_m_s2, "gyro_rad_s": tr.gyro_rad_s, "mag_ut": tr.mag, "quat_wxyz": tr.quat_wxyz, "rate_hz": RATE_HZ,
        }
        for lab, sid, tr in (("Right Thigh", "11", trs["thigh"]), ("Right Shank", "12", trs["shank"]))
    }  # fmt: skip
    return write_opal(path, recs)


def test_apdm_csv_and_opal_agree(leg, tmp_path):
    trs, theta = leg
    f = write(
        tmp_path / "walk.csv",
        apdm_test_name_csv({"RT": trs["thigh"], "RS": trs["shank"]}, rate_hz=RATE_HZ),
    )
    df, meta = _run(["--imu", f, "--thigh", "RT", "--shank", "RS"], tmp_path / "a.csv")
    _agree(df, theta, meta)
    h5 = _opal_walk(trs, tmp_path / "walk.h5")
    df2, meta2 = _run(["--imu", h5, "--thigh", "Right Thigh", "--shank", "12"], tmp_path / "b.csv")
    np.testing.assert_allclose(df2.flexion_deg, df.flexion_deg, atol=1e-5)
    assert meta2["inputs"]["format"] == "apdm-h5"


def test_an_opal_magnetometer_is_read_only_for_the_9d_orientation(leg, tmp_path, capsys):
    """The onboard orientation does not read the magnetometers (a damaged one does not refuse
    the file and the angle is the undamaged file's); ``--orientation vqf-offline``, which uses
    them, names the damaged dataset in a one-line error (exit 2)."""
    import h5py

    trs, _ = leg
    h5 = _opal_walk(trs, tmp_path / "walk.h5")
    args = ["--imu", h5, "--thigh", "Right Thigh", "--shank", "Right Shank"]
    df, _ = _run(args, tmp_path / "a.csv")
    with h5py.File(h5, "r+") as f:
        del f["Sensors/12/Magnetometer"]
        f["Sensors/12/Magnetometer"] = np.zeros((5, 3))
    df2, _ = _run(args, tmp_path / "b.csv")
    pd.testing.assert_frame_equal(df2, df)
    capsys.readouterr()
    assert (
        main(
            [
                "angle",
                *map(str, args),
                "--orientation",
                "vqf-offline",
                "--out",
                str(tmp_path / "c.csv"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Sensors/12/Magnetometer" in err, err


def test_plain_table_with_a_column_map_and_raw_orientation(leg, tmp_path):
    trs, theta = leg
    cols, vals = ["t"], [trs["thigh"].time_s]
    sensors = {}
    for seg in ("thigh", "shank"):
        tr = trs[seg]
        names = [f"{seg}_{q}{c}" for q in ("a", "g") for c in "xyz"]
        cols += names
        vals += [*(tr.acc_m_s2 / 9.80665).T, *np.rad2deg(tr.gyro_rad_s).T]
        sensors[seg] = {
            "acc": {"columns": names[:3], "unit": "g"},
            "gyro": {"columns": names[3:], "unit": "deg/s"},
        }
    f = tmp_path / "walk.tsv"
    f.write_text(
        "\t".join(cols)
        + "\n"
        + "\n".join("\t".join(f"{v:.9f}" for v in r) for r in np.array(vals).T)
        + "\n"
    )
    m = tmp_path / "map.yaml"
    m.write_text(
        yaml.safe_dump(
            {"delimiter": "tab", "time": {"column": "t", "unit": "s"}, "sensors": sensors}
        )
    )
    # no orientation in the table: onboard is refused in one line, the 6D option runs
    assert (
        main(
            [
                "angle",
                "--imu",
                str(f),
                "--columns",
                str(m),
                "--thigh",
                "thigh",
                "--shank",
                "shank",
                "--out",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    df, meta = _run(
        [
            "--imu",
            f,
            "--columns",
            m,
            "--thigh",
            "thigh",
            "--shank",
            "shank",
            "--orientation",
            "vqf6d-heading",
        ],
        tmp_path / "a.csv",
    )
    _agree(df, theta, meta, tol_deg=2.0)
    assert meta["method_options"]["orientation"] == "vqf6d-heading"


def test_c3d_analog_imus_on_the_markers_clock(leg, tmp_path):
    trs, theta = leg
    analog, units = {}, {}
    for name, seg in (("R_Thigh", "thigh"), ("R_Shank", "shank")):
        tr = trs[seg]
        for q, unit, x in (
            ("ACC", "g", tr.acc_m_s2 / 9.80665),
            ("GYRO", "deg/s", np.rad2deg(tr.gyro_rad_s)),
        ):
            for k, ax in enumerate("XYZ"):
                lab = f"{name}: {q}.{ax}"
                analog[lab], units[lab] = x[:, k], unit
    pts = np.zeros((theta.size, 1, 3))
    f = write_c3d(
        tmp_path / "walk.c3d",
        ["M1"],
        pts,
        RATE_HZ,
        analog=analog,
        analog_rate_hz=RATE_HZ,
        analog_units=units,
    )
    df, meta = _run(
        ["--imu", f, "--thigh", "R_Thigh", "--shank", "R_Shank", "--orientation", "vqf6d-heading"],
        tmp_path / "a.csv",
    )
    _agree(df, theta, meta, tol_deg=2.0)
    assert meta["inputs"]["format"] == "c3d"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--thigh-imu", "A.txt"], "--shank-imu: required with --thigh-imu"),
        (
            ["--thigh-imu", "A.txt", "--shank-imu", "B.txt", "--thigh", "x"],
            "--thigh: not with --thigh-imu",
        ),
        (
            ["--imu", "A.h5", "--thigh", "x", "--shank", "y", "--shank-imu", "B"],
            "--shank-imu: only with --thigh-imu",
        ),
        (
            ["--imu", "A.h5", "--thigh", "x", "--shank", "y", "--mappings", "m.xml"],
            "--mappings: only with --imu-folder",
        ),
        (
            ["--markers", "A.trc", "--thigh", "a,b,c", "--shank", "d,e,f", "--columns", "m.yaml"],
            "--columns: only with --imu",
        ),
        (
            ["--imu-folder", "D", "--thigh", "x", "--shank", "y"],
            "--mappings: required with --imu-folder",
        ),
        (["--imu", "A.h5", "--thigh", "x"], "--shank: required"),
        (
            ["--imu", "A.h5", "--thigh", "x", "--shank", "y", "--rate-hz", "0"],
            "--rate-hz: must be > 0",
        ),
    ],
)
def test_form_flags_are_one_line_errors(args, needle, tmp_path, capsys):
    assert main(["angle", *args, "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


def test_an_opal_file_needs_no_marker_or_table_libraries(leg, tmp_path):
    """The command on an Opal file, in a fresh interpreter, imports neither pandas nor ezc3d
    (the BIDS, C3D, .mot and marker modules are imported on use: README Speed, issue 26),
    and still writes its CSV and sidecar."""
    trs, _ = leg
    h5 = _opal_walk(trs, tmp_path / "walk.h5")
    out = tmp_path / "knee.csv"
    code = (
        "import sys\n"
        "from analysis.cli import main\n"
        f"rc = main(['angle', '--imu', {str(h5)!r}, '--thigh', 'Right Thigh', "
        f"'--shank', 'Right Shank', '--out', {str(out)!r}])\n"
        "print(rc, sorted(m for m in ('pandas', 'ezc3d', 'pyarrow') if m in sys.modules))\n"
    )
    root = Path(__file__).resolve().parents[1]
    got = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=False
    )
    assert got.stdout.strip().splitlines()[-1] == "0 []", got.stdout + got.stderr
    assert out.is_file() and out.with_suffix(".json").is_file()
