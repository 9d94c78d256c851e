"""APDM Opal v5 HDF5 through the real h5py: round trip, determinism, bad files, timestamps."""

from __future__ import annotations

import time

import h5py
import numpy as np
import pytest

from analysis.errors import InputError
from analysis.io._common import ReadWarning
from analysis.io.opal import (
    OpalSensor,
    read_annotations,
    read_opal,
    sensor_names,
    validate_timestamps,
    write_opal,
)
from analysis.layout import ROOT

T0_US = 1_700_000_000_000_000  # 2023-11-14, µs since the Unix epoch
RATE = 128.0


def _time_us(n, rate=RATE):
    return (T0_US + np.round(np.arange(n) * 1e6 / rate)).astype(np.uint64)


def _sensor(sid, n=300, seed=0, quat=True):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return {
        "sensor_id": sid,
        "time_us": _time_us(n),
        "acc_m_s2": rng.normal(0, 1, (n, 3)) + [0, 0, 9.81],
        "gyro_rad_s": rng.normal(0, 0.5, (n, 3)),
        "mag_ut": rng.normal(0, 5, (n, 3)) + [20, 0, -40],
        "quat_wxyz": q if quat else None,
        "rate_hz": RATE,
    }


def _sensors():
    return {"Right Thigh": _sensor("1234", seed=1), "Right Shank": _sensor("5678", seed=2)}


ANN = [(T0_US + 1_000_000, 1234, "Trigger"), (T0_US + 2_000_000, 5678, "note: sit")]


def test_round_trip(tmp_path):
    s = _sensors()
    f = write_opal(tmp_path / "Y1_TUG06_opal.h5", s, annotations=ANN)
    o = read_opal(f)
    assert sorted(o) == ["Right Shank", "Right Thigh"]
    for lab, d in s.items():
        r = o[lab]
        assert isinstance(r, OpalSensor)
        assert r.sensor_id == d["sensor_id"] and r.label == lab and r.rate_hz == RATE
        assert r.time_us.dtype == np.uint64
        np.testing.assert_array_equal(r.time_us, d["time_us"])
        for k in ("acc_m_s2", "gyro_rad_s", "mag_ut", "quat_wxyz"):
            np.testing.assert_array_equal(getattr(r, k), d[k])  # float64 stored exactly
        assert r.n_samples == 300
    a = read_annotations(f)
    assert list(a.columns) == ["time_us", "sensor_id", "annotation"]
    assert a["time_us"].tolist() == [T0_US + 1_000_000, T0_US + 2_000_000]
    assert a["sensor_id"].tolist() == ["1234", "5678"]
    assert a["annotation"].tolist() == ["Trigger", "note: sit"]


def test_layout_matches_architecture(tmp_path):
    f = write_opal(tmp_path / "x.h5", _sensors(), annotations=ANN)
    with h5py.File(f, "r") as h:
        assert int(h.attrs["FileFormatVersion"]) == 5
        assert [v.decode() for v in h.attrs["CaseIdList"]] == ["1234", "5678"]
        assert h["Sensors/1234/Accelerometer"].shape == (300, 3)
        assert h["Sensors/1234/Accelerometer"].dtype == np.float64
        assert h["Sensors/1234/Time"].dtype == np.uint64
        cfg = h["Sensors/1234/Configuration"].attrs
        assert cfg["Label 0"] == b"Right Thigh" and int(cfg["Sample Rate"]) == 128
        assert h["Processed/5678/Orientation"].shape == (300, 4)
        assert h["Annotations"].dtype.names == ("Time", "Sensor ID", "Annotation")
        assert h["Annotations"].dtype["Annotation"] == np.dtype("S64")


def test_no_processed_gives_none(tmp_path):
    s = {"Right Thigh": _sensor("1", quat=False), "Right Shank": _sensor("2", quat=True)}
    f = write_opal(tmp_path / "x.h5", s)
    o = read_opal(f)
    assert o["Right Thigh"].quat_wxyz is None and o["Right Shank"].quat_wxyz is not None
    f2 = write_opal(tmp_path / "y.h5", {"A": _sensor("1", quat=False)})
    with h5py.File(f2, "r") as h:
        assert "Processed" not in h
    assert read_opal(f2)["A"].quat_wxyz is None
    assert read_annotations(f2).empty


def test_byte_deterministic_and_atomic(tmp_path):
    a = write_opal(tmp_path / "a.h5", _sensors(), annotations=ANN)
    time.sleep(1.1)  # HDF5 object timestamps have 1 s resolution
    b = write_opal(tmp_path / "b" / "b.h5", _sensors(), annotations=ANN)
    assert a.read_bytes() == b.read_bytes()
    # insertion order of the sensors dict does not matter
    s = _sensors()
    c = write_opal(tmp_path / "c.h5", {k: s[k] for k in reversed(list(s))}, annotations=ANN)
    assert c.read_bytes() == a.read_bytes()
    d = write_opal(
        tmp_path / "d.h5",
        {"Right Thigh": _sensor("1234", seed=9), "Right Shank": _sensor("5678", seed=2)},
    )
    assert d.read_bytes() != a.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.h5", "b", "c.h5", "d.h5"]


def test_writer_keeps_faulty_timestamps(tmp_path):
    s = _sensor("1")
    t = s["time_us"].copy()
    t[100], t[101] = t[101], t[100]  # swapped: non-monotonic
    s["time_us"] = t
    o = read_opal(write_opal(tmp_path / "x.h5", {"A": s}))
    np.testing.assert_array_equal(o["A"].time_us, t)  # not "repaired"
    with pytest.raises(InputError, match="backwards"):
        validate_timestamps(o["A"].time_us, o["A"].rate_hz, "x.h5:/Sensors/1/Time")


def test_writer_rejects(tmp_path):
    s = _sensor("1")
    bad = dict(s, gyro_rad_s=s["gyro_rad_s"][:-1])
    with pytest.raises(InputError, match="gyro_rad_s: must have shape"):
        write_opal(tmp_path / "x.h5", {"A": bad})
    with pytest.raises(InputError, match="time_us: must be"):
        write_opal(tmp_path / "x.h5", {"A": dict(s, time_us=s["time_us"].astype(float))})
    with pytest.raises(InputError, match="sensor_id 1 used by"):
        write_opal(tmp_path / "x.h5", {"A": s, "B": _sensor("1")})
    with pytest.raises(InputError, match="longer than 64"):
        write_opal(tmp_path / "x.h5", {"A": s}, annotations=[(T0_US, 1, "x" * 65)])
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------------- bad files
@pytest.fixture
def good(tmp_path):
    return write_opal(tmp_path / "Y1_TUG06_opal.h5", _sensors(), annotations=ANN)


def _edit(path, fn):
    with h5py.File(path, "r+") as h:
        fn(h)
    return path


def test_not_hdf5_and_missing(tmp_path):
    (tmp_path / "x.h5").write_bytes(b"not an hdf5 file at all" * 10)
    with pytest.raises(InputError, match=r"x\.h5: not an HDF5 file"):
        read_opal(tmp_path / "x.h5")
    (tmp_path / "e.h5").write_bytes(b"")
    with pytest.raises(InputError, match="not an HDF5 file"):
        read_opal(tmp_path / "e.h5")
    with pytest.raises(InputError, match="file not found"):
        read_opal(tmp_path / "none.h5")
    with pytest.raises(InputError, match="is a directory"):
        read_opal(tmp_path)
    with pytest.raises(InputError, match="not an HDF5 file"):
        read_annotations(tmp_path / "x.h5")


@pytest.mark.parametrize("frac", [0.05, 0.3, 0.6, 0.9, 0.999])
def test_truncated(tmp_path, good, frac):
    raw = good.read_bytes()
    f = tmp_path / "cut.h5"
    f.write_bytes(raw[: int(len(raw) * frac)])
    with pytest.raises(InputError) as ei:
        read_opal(f)
    assert str(ei.value).startswith(str(f)) and "\n" not in str(ei.value)


def test_missing_sensors_group(tmp_path):
    f = tmp_path / "n.h5"
    with h5py.File(f, "w") as h:
        h.create_group("Other")
    with pytest.raises(InputError, match=r"n\.h5:/Sensors: missing group"):
        read_opal(f)


@pytest.mark.parametrize("ds", ["Accelerometer", "Gyroscope", "Magnetometer", "Time"])
def test_missing_dataset_named(good, ds):
    _edit(good, lambda h: h.__delitem__(f"Sensors/1234/{ds}"))
    with pytest.raises(InputError, match=rf"Y1_TUG06_opal\.h5:/Sensors/1234/{ds}: missing dataset"):
        read_opal(good)


@pytest.mark.parametrize("attr", ["Label 0", "Sample Rate"])
def test_missing_configuration_attribute(good, attr):
    _edit(good, lambda h: h["Sensors/5678/Configuration"].attrs.__delitem__(attr))
    with pytest.raises(InputError, match=rf"/Sensors/5678/Configuration:{attr}: missing attribute"):
        read_opal(good)


def test_missing_configuration_group(good):
    _edit(good, lambda h: h.__delitem__("Sensors/5678/Configuration"))
    with pytest.raises(InputError, match="/Sensors/5678/Configuration: missing group"):
        read_opal(good)


def test_mismatched_lengths(good):
    def shorten(h):
        g = h["Sensors/1234/Gyroscope"][:-5]
        del h["Sensors/1234/Gyroscope"]
        h["Sensors/1234/Gyroscope"] = g

    _edit(good, shorten)
    with pytest.raises(
        InputError, match="/Sensors/1234/Gyroscope: has 295 samples but Time has 300"
    ):
        read_opal(good)


def test_mismatched_orientation_and_shapes(good):
    def bad_q(h):
        del h["Processed/1234/Orientation"]
        h["Processed/1234/Orientation"] = np.zeros((300, 3))

    _edit(good, bad_q)
    with pytest.raises(InputError, match=r"/Processed/1234/Orientation: must have shape \(N, 4\)"):
        read_opal(good)


def test_float_time_rejected(good):
    def ft(h):
        t = h["Sensors/1234/Time"][()].astype(float)
        del h["Sensors/1234/Time"]
        h["Sensors/1234/Time"] = t

    _edit(good, ft)
    with pytest.raises(InputError, match="/Sensors/1234/Time: must be integer microseconds"):
        read_opal(good)


def test_duplicate_labels(good):
    _edit(
        good,
        lambda h: h["Sensors/5678/Configuration"].attrs.__setitem__(
            "Label 0", np.bytes_(b"Right Thigh")
        ),
    )
    with pytest.raises(InputError, match="label 'Right Thigh' used by sensors 1234 and 5678"):
        read_opal(good)


def test_string_attributes_variable_length(good):
    """Files from other writers store "Label 0" as variable-length str: also accepted."""
    _edit(
        good, lambda h: h["Sensors/5678/Configuration"].attrs.__setitem__("Label 0", "Left Shank")
    )
    assert "Left Shank" in read_opal(good)


def test_bad_annotations_table(good):
    def ann(h):
        del h["Annotations"]
        h["Annotations"] = np.zeros(3, dtype=[("Time", "<u8"), ("Text", "S8")])

    _edit(good, ann)
    with pytest.raises(InputError, match="/Annotations: missing field 'Sensor ID'"):
        read_annotations(good)


# ---------------------------------------------------------------- timestamps
def test_validate_timestamps_clean_and_dropouts():
    t = _time_us(1000)
    assert validate_timestamps(t, RATE, "w") == []
    # APDM-like 128 Hz steps of 7812/7813 µs: no gap reported
    assert set(np.diff(t.astype(np.int64))) == {7812, 7813}
    keep = np.ones(1000, bool)
    keep[200:213] = False  # 13 samples lost
    keep[500] = False  # one sample lost: a 2-period step > 1.5 periods
    gaps = validate_timestamps(t[keep], RATE, "w")
    assert gaps == [(int(t[199]), int(t[213])), (int(t[499]), int(t[501]))]
    assert (gaps[0][1] - gaps[0][0]) / 1e6 == pytest.approx(14 / 128, abs=2e-6)  # µs rounding


def test_validate_timestamps_errors():
    t = _time_us(100).astype(np.int64)
    with pytest.raises(InputError, match=r"^s1: duplicated timestamp"):
        validate_timestamps(np.r_[t[:50], t[49:]], RATE, "s1")
    with pytest.raises(InputError, match="backwards at sample 10"):
        validate_timestamps(np.r_[t[:10], t[8:]], RATE, "s1")
    with pytest.raises(InputError, match="Sample Rate 100 Hz disagrees"):
        validate_timestamps(t, 100.0, "s1")
    # within the 1 % tolerance: accepted
    assert validate_timestamps(_time_us(100, rate=128.9), RATE, "s1") == []
    with pytest.raises(InputError, match="disagrees"):
        validate_timestamps(_time_us(100, rate=130.0), RATE, "s1")
    with pytest.raises(InputError, match="at least 2"):
        validate_timestamps(t[:1], RATE, "s1")


def test_fuzzed_files_only_raise_input_error(tmp_path, good):
    """Byte flips in the HDF5 metadata: InputError or a clean read, never another exception.

    Runs in a child process so that a crash of the HDF5 library would fail this test.
    """
    import subprocess
    import sys

    raw = good.read_bytes()
    rng = np.random.default_rng(21)
    files = []
    for k in range(80):
        b = bytearray(raw)
        for _ in range(int(rng.integers(1, 5))):
            b[int(rng.integers(0, 4096))] = int(rng.integers(0, 256))
        f = tmp_path / f"fz{k}.h5"
        f.write_bytes(bytes(b))
        files.append(str(f))
    code = (
        "import sys\nsys.path.insert(0, sys.argv[1])\n"
        "from analysis.io.opal import read_opal, read_annotations\n"
        "from analysis.errors import InputError\n"
        "ok = err = 0\n"
        "for f in sys.argv[2:]:\n"
        "    try:\n        read_opal(f)\n        read_annotations(f)\n        ok += 1\n"
        "    except InputError as e:\n        assert '\\n' not in str(e)\n        err += 1\n"
        "print(ok, err)\n"
    )
    repo = str(ROOT)
    r = subprocess.run(
        [sys.executable, "-c", code, repo, *files], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr[-800:]
    ok, err = map(int, r.stdout.split())
    assert ok + err == 80 and err > 0


# ---------------------------------------------------------------- sensors read by name
def test_named_read_ignores_other_sensors_and_matches_ids(good):
    """A damaged, unlabelled sensor the caller did not ask for does not refuse the file."""
    before = read_opal(good)["Right Shank"].gyro_rad_s

    def extra(h):
        h.create_group("Sensors/9999/Configuration")  # no label, no rate, no signals
        h["Sensors/9999/Time"] = np.arange(3, dtype=np.uint64)

    _edit(good, extra)
    with pytest.raises(InputError, match="/Sensors/9999/Configuration:Label 0: missing"):
        read_opal(good)  # the strict whole-file read still names it
    o = read_opal(good, labels=["right thigh", "5678", "Left Knee"])
    assert sorted(o) == ["5678", "right thigh"]  # keyed as asked; an absent name is absent
    assert o["right thigh"].sensor_id == "1234" and o["right thigh"].label == "Right Thigh"
    assert o["5678"].label == "Right Shank"
    np.testing.assert_array_equal(o["5678"].gyro_rad_s, before)
    assert sensor_names(good) == ["Right Thigh (1234)", "Right Shank (5678)", "9999"]


def test_named_read_missing_rate_and_magnetometer(good):
    def strip(h):
        del h["Sensors/1234/Configuration"].attrs["Sample Rate"]
        del h["Sensors/1234/Magnetometer"]

    _edit(good, strip)
    notes: list[str] = []
    with pytest.warns(ReadWarning) as caught:
        o = read_opal(good, labels=["Right Thigh"], notes=notes)
    assert [str(w.message) for w in caught] == notes
    s = o["Right Thigh"]
    assert s.mag_ut is None and s.rate_hz == pytest.approx(RATE, rel=1e-6)
    assert len(notes) == 2 and "/Sensors/1234/Magnetometer: absent" in notes[0]
    assert "Sample Rate: absent or invalid; 128 Hz from Time" in notes[1]


def test_named_read_without_magnetometers(good):
    """``magnetometer=False`` leaves the magnetometers unread (``mag_ut`` None, no note) and
    the other signals as read by default; a damaged magnetometer then cannot refuse the file."""
    full = read_opal(good, labels=["Right Thigh", "Right Shank"])
    _edit(good, lambda h: h["Sensors/1234/Magnetometer"].attrs.create("x", 1))  # still valid
    notes: list[str] = []
    o = read_opal(good, labels=["Right Thigh", "Right Shank"], notes=notes, magnetometer=False)
    assert notes == []
    for name, s in o.items():
        assert s.mag_ut is None and full[name].mag_ut is not None
        for attr in ("time_us", "acc_m_s2", "gyro_rad_s", "quat_wxyz"):
            np.testing.assert_array_equal(getattr(s, attr), getattr(full[name], attr))

    def damage(h):
        del h["Sensors/1234/Magnetometer"]
        h["Sensors/1234/Magnetometer"] = np.zeros((7, 2))  # wrong shape and length

    _edit(good, damage)
    with pytest.raises(InputError, match="/Sensors/1234/Magnetometer: must have shape"):
        read_opal(good, labels=["Right Thigh"])
    assert read_opal(good, labels=["Right Thigh"], magnetometer=False)["Right Thigh"].mag_ut is None


def test_named_read_ambiguous_label_and_unlabelled_sensor(good):
    _edit(
        good,
        lambda h: h["Sensors/5678/Configuration"].attrs.__setitem__(
            "Label 0", np.bytes_(b"Right Thigh")
        ),
    )
    with pytest.raises(InputError, match="Right Thigh: label used by sensors 1234, 5678"):
        read_opal(good, labels=["Right Thigh"])
    assert read_opal(good, labels=["5678"])["5678"].sensor_id == "5678"
    _edit(good, lambda h: h["Sensors/5678/Configuration"].attrs.__setitem__("Label 0", b""))
    assert read_opal(good, labels=["5678"])["5678"].label == "5678"


def test_pre_v5_layout_named(tmp_path):
    f = tmp_path / "old.h5"
    with h5py.File(f, "w") as h:
        h.attrs["FileFormatVersion"] = 3
        h.attrs["CaseIdList"] = [b"SI-000123"]
        h.create_group("SI-000123/Calibrated")
    with pytest.raises(InputError, match=r"old\.h5:/Sensors: missing group: an APDM file of the "
                       r"pre-v5 layout \(FileFormatVersion 3\)"):  # fmt: skip
        read_opal(f, labels=["x"])
