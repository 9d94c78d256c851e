"""OpenSim TRC and MOT/STO readers and writers (real OpenSim files when available)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.errors import InputError
from analysis.io.markers import ReadWarning, read_markers
from analysis.io.mot import read_mot, write_mot
from analysis.io.trc import TrcFormat, read_trc, write_trc
from analysis.layout import ROOT

REAL = ROOT.parent / "shared" / "realdata" / "opensim-moco-walk"
TRC = REAL / "markers_walk.trc"
STO = REAL / "coordinates.sto"


def _need(f: Path) -> Path:
    if not f.parent.is_dir():
        pytest.skip(f"real data folder {f.parent} is absent")
    return f


def _sha(f: Path) -> str:
    return hashlib.sha256(f.read_bytes()).hexdigest()


# ---------------------------------------------------------------- TRC, real file
def test_real_trc():
    f = _need(TRC)
    assert _sha(f) == "fb2757ff812c6cc18d942aba7e9f9acfb3d921fd2d4ccafd5fdf47bb90aaa50e"
    md = read_markers(f)
    assert md.points_mm.shape == (238, 41, 3)
    assert md.rate_hz == 100.0 and md.first_frame == 1 and md.start_time_s == 0.0
    assert md.time_s[-1] == pytest.approx(2.37)
    assert not np.isnan(md.points_mm).any()  # README: no gaps
    for lab in ["R.TH1", "R.TH2", "R.TH3", "L.TH4", "R.SH4", "L.SH3", "R.Knee", "R.ASIS"]:
        assert lab in md.labels
    # first data row, first marker (R.Shoulder), straight from the file text
    np.testing.assert_allclose(md.marker("R.Shoulder")[0], [-652.630, 1529.542, -94.520])
    np.testing.assert_allclose(md.marker("R.Shoulder")[1], [-641.082, 1531.254, -94.682])


def test_real_trc_round_trip(tmp_path):
    md = read_trc(_need(TRC))
    out = write_trc(tmp_path / "w.trc", md.labels, md.points_mm, md.rate_hz)
    back = read_trc(out)
    assert back.labels == md.labels
    np.testing.assert_allclose(back.points_mm, md.points_mm, atol=1e-6)
    np.testing.assert_allclose(back.time_s, md.time_s, atol=1e-9)


# ---------------------------------------------------------------- TRC, synthetic
def _pts(n=30, m=3, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.normal(0.0, 500.0, size=(n, m, 3))
    pts[4:7, 1] = np.nan
    pts[-2:, 2] = np.nan  # trailing gap in the last marker: empty last fields
    return pts


@pytest.mark.parametrize("units", ["mm", "cm", "m"])
def test_trc_round_trip_units_and_gaps(tmp_path, units):
    pts = _pts()
    f = write_trc(
        tmp_path / "a.trc",
        ["A", "B", "C"],
        pts,
        50.0,
        start_time_s=1.5,
        fmt=TrcFormat(units=units, first_frame=76),
    )
    text = f.read_text().splitlines()
    assert text[2].split("\t")[4] == units
    assert text[0] == "PathFileType\t4\t(X/Y/Z)\ta.trc"
    md = read_trc(f)
    assert md.labels == ["A", "B", "C"] and md.rate_hz == 50.0 and md.first_frame == 76
    assert md.start_time_s == pytest.approx(1.5)
    np.testing.assert_array_equal(np.isnan(md.points_mm), np.isnan(pts))
    # 6 decimals in file units: 1e-6 m = 1e-3 mm
    np.testing.assert_allclose(
        md.points_mm, pts, atol={"mm": 1e-6, "cm": 1e-5, "m": 1e-3}[units], equal_nan=True
    )


@pytest.mark.parametrize("rate_hz", [60.0, 120.0, 240.0])
def test_trc_written_with_3_decimals_reads_back_on_the_grid(tmp_path, rate_hz):
    """write_trc(fmt=TrcFormat(decimals=3)) rounds Time too (0.017 s at 60 Hz): read back at
    start + k / rate, with one note giving the largest deviation of the printed times."""
    pts = _pts(n=200)
    f = write_trc(
        tmp_path / "d3.trc",
        ["A", "B", "C"],
        pts,
        rate_hz,
        start_time_s=2.0,
        fmt=TrcFormat(decimals=3),
    )
    printed = np.array([float(ln.split("\t")[1]) for ln in f.read_text().splitlines()[6:]])
    with pytest.warns(ReadWarning, match=r"d3\.trc:Time: the Time column is not exactly"):
        md = read_trc(f)
    np.testing.assert_allclose(md.time_s, 2.0 + np.arange(200) / rate_hz, rtol=0, atol=1e-12)
    dev_ms = 1e3 * np.abs(printed - md.time_s).max()
    assert 0 < dev_ms <= 0.5 + 1e-9  # 2.000 is exact: each row rounds by at most 0.5 ms
    assert f"largest deviation {dev_ms:.3g} ms" in md.notes[0]


def test_trc_units_honoured_on_read(tmp_path):
    pts = np.full((2, 1, 3), 1234.5)
    f = write_trc(tmp_path / "m.trc", ["A"], pts, 100.0, fmt=TrcFormat(units="m"))
    assert "\t1.234500\t" in f.read_text()
    np.testing.assert_allclose(read_trc(f).marker("A"), 1234.5)


def test_trc_empty_fields_are_nan(tmp_path):
    f = tmp_path / "h.trc"
    f.write_text(
        "PathFileType\t4\t(X/Y/Z)\th.trc\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
        "100\t100\t3\t2\tmm\t100\t1\t3\n"
        "Frame#\tTime\tA\t\t\tB\t\t\n"
        "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
        "\n"
        "1\t0.00\t1\t2\t3\t4\t5\t6\n"
        "2\t0.01\t\t\t\t4\t5\t6\n"
        "3\t0.02\t1\t2\t3\n"
    )
    md = read_trc(f)
    assert np.isnan(md.marker("A")[1]).all() and np.isnan(md.marker("B")[2]).all()
    np.testing.assert_array_equal(md.marker("B")[0], [4, 5, 6])


def test_trc_deterministic(tmp_path):
    pts = _pts(seed=2)
    a = write_trc(tmp_path / "x.trc", ["A", "B", "C"], pts, 100.0)
    b = write_trc(tmp_path / "d" / "x.trc", ["A", "B", "C"], pts.copy(), 100.0)
    assert a.read_bytes() == b.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "x.trc"]  # no temporary left


def _trc_text(
    units="mm", nframes="2", nmarkers="1", rate="100", rows=("1\t0.00\t1\t2\t3", "2\t0.01\t1\t2\t3")
):
    return (
        "PathFileType\t4\t(X/Y/Z)\tb.trc\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
        f"{rate}\t100\t{nframes}\t{nmarkers}\t{units}\t100\t1\t2\n"
        "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n" + "\n".join(rows) + "\n"
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"units": "in"}, r"b\.trc:Units: unsupported units"),
        ({"nmarkers": "2"}, r"b\.trc:NumMarkers"),
        ({"rate": "abc"}, r"b\.trc:DataRate: not a number"),
        (  # 2 rows 0.00, 0.01 would be the 2-decimal rounding of 0.004 + k / 250 Hz; 5 are not
            {"rate": "250", "rows": tuple(f"{i + 1}\t0.0{i}\t1\t2\t3" for i in range(5))},
            r"b\.trc:DataRate: 250.0 Hz disagrees",
        ),
        ({"rows": ("1\t0.00\t1\t2\t3", "2\t0.00\t1\t2\t3")}, r"b\.trc:Time: not increasing"),
        ({"rows": ("1\t0.00\t1\t2\t3", "2\t0.01\t1\tx\t3")}, r"b\.trc: unreadable TRC data"),
        ({"rows": ("1\t0.00\t1\t2\t3\t4", "2\t0.01\t1\t2\t3")}, r"b\.trc: unreadable TRC data"),
    ],
)
def test_trc_bad_inputs(tmp_path, kwargs, match):
    f = tmp_path / "b.trc"
    f.write_text(_trc_text(**kwargs))
    with pytest.raises(InputError, match=match):
        read_trc(f)


def test_trc_not_a_trc(tmp_path):
    (tmp_path / "x.trc").write_text("hello\n")
    with pytest.raises(InputError, match="not a TRC file"):
        read_trc(tmp_path / "x.trc")
    (tmp_path / "y.trc").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not a TRC"):
        read_trc(tmp_path / "y.trc")
    with pytest.raises(InputError, match="file not found"):
        read_trc(tmp_path / "none.trc")
    with pytest.raises(InputError, match="is a directory"):
        read_trc(tmp_path)
    # a real file cut in the middle: NumFrames no longer matches; OpenSim reads the rows
    # present, and so does read_trc, with a note (it used to refuse the file)
    if TRC.is_file():
        lines = TRC.read_text().splitlines()
        (tmp_path / "cut.trc").write_text("\n".join(lines[:100]) + "\n")
        with pytest.warns(ReadWarning, match="NumFrames: header says 238 frames, the file has 94"):
            md = read_trc(tmp_path / "cut.trc")
        assert md.n_frames == 94 and len(md.notes) == 1


def test_trc_numframes_disagreeing_is_a_note(tmp_path):
    f = tmp_path / "b.trc"
    f.write_text(_trc_text(nframes="3"))  # it used to be an error
    with pytest.warns(ReadWarning, match=r"b\.trc:NumFrames: header says 3 frames, the file has 2"):
        md = read_trc(f)
    assert md.n_frames == 2


# ---------------------------------------------------------------- MOT / STO
def test_real_sto():
    f = _need(STO)
    assert _sha(f) == "981e94b5d7bb6fcae403a381fee8c3011533d8c683b17460096b400d20044cdb"
    df, h = read_mot(f)
    assert h.in_degrees is False and h.version == 3 and h.name == "Coordinates"
    assert df.shape == (1350, 32)
    assert df["time"].iloc[0] == pytest.approx(0.45) and df["time"].iloc[-1] == pytest.approx(
        1.799, abs=1e-9
    )
    assert np.median(np.diff(df["time"])) == pytest.approx(0.001)
    knee = df["/jointset/walker_knee_r/knee_angle_r/value"].to_numpy()
    assert knee[0] == pytest.approx(0.378135077733834)
    # walking: peak knee flexion 50-80 degrees, flexion positive (README)
    assert 50 < np.degrees(knee.max()) < 80 and np.degrees(knee.min()) > -10
    assert h.notes == [
        "nColumns=40 but the table has 32 columns"
    ]  # OpenSim's own mismatch, reported


def test_mot_round_trip_and_header(tmp_path):
    t = np.arange(200) / 100.0
    df = pd.DataFrame(
        {
            "time": t,
            "knee_flexion": 30 * (1 - np.cos(2 * np.pi * t)),
            "knee_adduction": np.sin(t),
            "knee_rotation": -np.cos(t),
        }
    )
    f = write_mot(
        tmp_path / "Y1_TUG06_truth.mot", df, "generator_truth", True, comments=["exact kinematics"]
    )
    lines = f.read_text().splitlines()
    assert lines[:7] == [
        "name generator_truth",
        "version=1",
        "nRows=200",
        "nColumns=4",
        "inDegrees=yes",
        "exact kinematics",
        "endheader",
    ]
    back, h = read_mot(f)
    assert h.name == "generator_truth" and h.in_degrees is True and h.version == 1
    assert h.comments == ["exact kinematics"] and h.notes == []
    assert list(back.columns) == list(df.columns)
    np.testing.assert_allclose(back.to_numpy(), df.to_numpy(), atol=5e-9)


def test_mot_sto_jointset_round_trip_and_deterministic(tmp_path):
    df, _ = read_mot(_need(STO))
    a = write_mot(tmp_path / "a.sto", df, "Coordinates", False, decimals=10)
    b = write_mot(tmp_path / "b.sto", df.copy(), "Coordinates", False, decimals=10)
    assert a.read_bytes() == b.read_bytes()
    back, h = read_mot(a)
    assert h.in_degrees is False
    assert list(back.columns) == list(df.columns)
    np.testing.assert_allclose(back.to_numpy(), df.to_numpy(), atol=1e-10)


def test_mot_readable_by_opensim(tmp_path):
    opensim = pytest.importorskip("opensim")
    df = pd.DataFrame({"time": [0.0, 0.01, 0.02], "knee_flexion": [1.0, 2.0, 3.0]})
    f = write_mot(tmp_path / "o.mot", df, "generator_truth", True, comments=["not a measurement"])
    table = opensim.TimeSeriesTable(str(f))
    assert table.getNumRows() == 3
    assert table.getColumnLabels() == ("knee_flexion",)
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    assert table.getDependentColumn("knee_flexion").to_numpy()[2] == pytest.approx(3.0)


def test_mot_simm_style_header(tmp_path):
    f = tmp_path / "s.mot"
    f.write_text(
        "name gait\ndatacolumns 2\ndatarows 2\nrange 0 0.01\nendheader\ntime knee\n0 1\n0.01 2\n"
    )
    df, h = read_mot(f)
    assert h.name == "gait" and h.in_degrees is None and h.fields["datarows"] == "2"
    np.testing.assert_array_equal(df["knee"], [1.0, 2.0])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("a\nversion=1\n", "no 'endheader'"),
        ("a\nendheader\n", "no column-name line"),
        ("a\nendheader\nframe\tx\n0\t1\n", "first column must be 'time'"),
        ("a\nendheader\ntime\tx\tx\n0\t1\t2\n", "duplicate columns: x"),
        ("a\ninDegrees=maybe\nendheader\ntime\tx\n0\t1\n", r"m\.mot:inDegrees: must be yes or no"),
        ("a\nendheader\ntime\tx\n0\t1\n0\t2\n", r"m\.mot:time: not increasing"),
        ("a\nendheader\ntime\tx\n0\tabc\n", "unreadable table data"),
        ("a\nversion=x\nendheader\ntime\tx\n0\t1\n", r"m\.mot:version: not an integer"),
    ],
)
def test_mot_bad_inputs(tmp_path, text, match):
    f = tmp_path / "m.mot"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_mot(f)


def test_mot_nrows_disagreeing_is_a_note(tmp_path):
    """OpenSim reads a table whose nRows disagrees with its rows; so does read_mot, with a
    note and a ReadWarning (it used to refuse it)."""
    f = tmp_path / "m.mot"
    f.write_text("a\nnRows=3\nendheader\ntime\tx\n0\t1\n0.1\t2\n")
    with pytest.warns(ReadWarning, match=r"m\.mot:nRows: header says 3 rows, the file has 2"):
        df, h = read_mot(f)
    assert len(df) == 2 and len(h.notes) == 1


def test_mot_writer_rejects(tmp_path):
    with pytest.raises(InputError, match="first column is 'time'"):
        write_mot(tmp_path / "x.mot", pd.DataFrame({"t": [0.0]}), "n", True)
    with pytest.raises(InputError, match="time: must increase"):
        write_mot(tmp_path / "x.mot", pd.DataFrame({"time": [0.0, 0.0]}), "n", True)
    with pytest.raises(InputError, match="comment"):
        write_mot(tmp_path / "x.mot", pd.DataFrame({"time": [0.0]}), "n", True, comments=["a=b"])
    with pytest.raises(InputError, match="file not found"):
        read_mot(tmp_path / "x.mot")
