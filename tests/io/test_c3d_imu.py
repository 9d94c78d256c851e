"""IMU channels in a C3D file's analog section: files written with ``write_c3d`` (ezc3d) with
Delsys- and Noraxon-style labels and units, read against the values written and against
ezc3d's own reading of the analog channels; the clock shared with the markers; bad input as
one-line errors."""

from __future__ import annotations

import numpy as np
import pytest
from imu_corpus import truth

from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from analysis.io.c3d import read_c3d, write_c3d
from analysis.io.c3d_imu import read_c3d_imu
from analysis.io.imu import read_imu

ezc3d = pytest.importorskip("ezc3d")
pytestmark = pytest.mark.filterwarnings("ignore::analysis.io.markers.ReadWarning")

POINT_HZ, ANALOG_HZ, FRAMES = 100.0, 1000.0, 40
NA = int(FRAMES * ANALOG_HZ / POINT_HZ)
G = 9.80665
#: unit -> factor from SI to the unit the channel is written in
TO_UNIT = {
    "g": 1 / G,
    "mG": 1000 / G,
    "m/s^2": 1.0,
    "deg/s": 180 / np.pi,
    "rad/s": 1.0,
    "uT": 1.0,
    "mT": 1e-3,
}

# style: label pattern ({s} sensor, {q} quantity word, {a} axis), quantity words, units
STYLES = {
    "delsys_spaces": ("{s} {q} {a}", ("ACC", "GYRO", "MAG"), ("g", "deg/s", "uT")),
    "delsys_file_utility": ("{s}: {q}.{a} 1", ("ACC", "GYRO", "MAG"), ("g", "deg/s", "uT")),
    "trigno_im": ("{s} IM {q} {a}", ("ACC", "GYRO", "MAG"), ("g", "deg/s", "mT")),
    "underscores_si": ("{s}_{q}_{a}", ("ACC", "GYRO", "MAG"), ("m/s^2", "rad/s", "uT")),
    "noraxon": (
        "{s} {q} {a}",
        ("Accel Sensor", "Gyroscope", "Magnetometer"),
        ("mG", "deg/s", "uT"),
    ),
}
SENSORS = {"R_Thigh": 1, "R_Shank": 2}


def _write(tmp_path, style, *, units_in_label=False, extra=True, edit=None):
    pattern, words, units = STYLES[style]
    analog, unit_of = {}, {}
    trs = {}
    for name, seed in SENSORS.items():
        tr = truth(NA, ANALOG_HZ, seed=seed)
        trs[name] = tr
        for q, unit, x in zip(words, units, (tr.acc_m_s2, tr.gyro_rad_s, tr.mag), strict=True):
            for k, a in enumerate("XYZ"):
                lab = pattern.format(s=name, q=q, a=a) + (f" ({unit})" if units_in_label else "")
                analog[lab] = x[:, k] * TO_UNIT[unit]
                unit_of[lab] = "" if units_in_label else unit
    if extra:
        analog["Fx1"], unit_of["Fx1"] = np.zeros(NA), "N"
        analog["Trigger"], unit_of["Trigger"] = np.zeros(NA), "V"
        analog["EMG 1"], unit_of["EMG 1"] = np.zeros(NA), "V"
    if edit:
        edit(analog, unit_of)
    pts = np.random.default_rng(0).normal(size=(FRAMES, 2, 3)) * 100
    f = write_c3d(tmp_path / "trial.c3d", ["M1", "M2"], pts, POINT_HZ, analog=analog,
                  analog_rate_hz=ANALOG_HZ, analog_units=unit_of)  # fmt: skip
    return f, trs


@pytest.mark.parametrize("style", sorted(STYLES))
def test_labelled_imu_channels_are_read_in_si_units(tmp_path, style):
    f, trs = _write(tmp_path, style)
    rec = read_imu(f)
    assert rec.format == "c3d" and rec.names == list(SENSORS)
    c = ezc3d.c3d(str(f))
    labels = [s.strip() for s in c["parameters"]["ANALOG"]["LABELS"]["value"]]
    raw = np.asarray(c["data"]["analogs"])[0]
    _, words, units = STYLES[style]
    for name, tr in trs.items():
        s = rec[name]
        assert s.quat_wxyz is None and rec.info[name].rate_hz == ANALOG_HZ
        np.testing.assert_allclose(s.time_s, np.arange(NA) / ANALOG_HZ)
        for ours, x, _unit in zip(
            (s.acc_m_s2, s.gyro_rad_s, s.mag_ut),
            (tr.acc_m_s2, tr.gyro_rad_s, tr.mag),
            units,
            strict=True,
        ):
            np.testing.assert_allclose(
                ours, x, rtol=1e-6, atol=1e-6 * np.abs(x).max()
            )  # float32 storage
        # the same numbers ezc3d reads, times the unit's factor
        j = [labels.index(lab) for lab in read_c3d_imu(f, [name])[name].channels["gyro"]]
        np.testing.assert_allclose(s.gyro_rad_s, raw[j].T / TO_UNIT[units[1]], rtol=1e-12)


def test_units_in_the_label_when_analog_units_is_empty(tmp_path):
    f, trs = _write(tmp_path, "noraxon", units_in_label=True)
    s = read_imu(f, ["r_thigh"])["r_thigh"]
    np.testing.assert_allclose(s.acc_m_s2, trs["R_Thigh"].acc_m_s2, rtol=1e-6, atol=1e-5)


def test_imu_samples_are_on_the_markers_clock(tmp_path):
    f, _ = _write(tmp_path, "delsys_spaces")
    md = read_c3d(f)
    s = read_imu(f)["R_Thigh"]
    ratio = int(ANALOG_HZ / POINT_HZ)
    np.testing.assert_allclose(s.time_s[::ratio], md.time_s, atol=1e-12)


def test_column_map_for_other_labels(tmp_path):
    """Labels without the sensor's name (Nexus device outputs) are read through a map; a unit
    the map omits is the channel's ANALOG:UNITS."""
    f, trs = _write(tmp_path, "delsys_spaces")
    cmap = {"sensors": {"thigh": {"id": "1234", "acc": {"columns": ["R_Thigh ACC X", "R_Thigh ACC Y", "R_Thigh ACC Z"]},
                                  "gyro": {"columns": ["R_Thigh GYRO X", "R_Thigh GYRO Y", "R_Thigh GYRO Z"], "unit": "deg/s"}}}}  # fmt: skip
    rec = read_imu(f, ["1234"], columns=cmap)
    s = rec["1234"]
    assert rec.info["1234"].label == "thigh" and s.mag_ut is None
    np.testing.assert_allclose(s.gyro_rad_s, trs["R_Thigh"].gyro_rad_s, rtol=1e-6, atol=1e-6)
    with pytest.raises(InputError, match=r"columns:time: does not apply to a C3D file"):
        read_imu(f, columns={**cmap, "time": {"column": "x"}})
    bad = {
        "sensors": {"thigh": {"gyro": {"columns": ["R_Thigh GYRO X", "nope", "R_Thigh GYRO Z"]}}}
    }
    with pytest.raises(
        InputError, match=r"columns:sensors.thigh.gyro.columns: column 'nope' is not in"
    ):
        read_imu(f, columns=bad)


def _volts(analog, units):
    units["R_Shank GYRO Y"] = "V"


def _no_unit(analog, units):
    units["R_Thigh ACC Z"] = ""


def _drop_axis(analog, units):
    del analog["R_Shank MAG Y"], units["R_Shank MAG Y"]


def _twice(analog, units):
    analog["R_Thigh_ACC_X"], units["R_Thigh_ACC_X"] = analog["R_Thigh ACC X"], "g"


BAD = {
    "volts": (_volts, ":R_Shank GYRO Y", "raw voltage"),
    "no_unit": (_no_unit, ":R_Thigh ACC Z", "no unit"),
    "missing_axis": (
        _drop_axis,
        ":R_Shank MAG X, R_Shank MAG Z",
        "axis Y of sensor 'R_Shank' not found",
    ),
    "axis_twice": (_twice, ":R_Thigh_ACC_X", "same sensor, signal and axis as 'R_Thigh ACC X'"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_channels_are_one_line_errors_naming_them(tmp_path, name):
    edit, field, what = BAD[name]
    f, _ = _write(tmp_path, "delsys_spaces", edit=edit)
    with pytest.raises(InputError) as err:
        read_imu(f)
    msg = str(err.value)
    assert "\n" not in msg and f"{f}{field}" in msg and what in msg, msg


def _only_force_and_trigger(analog, units):
    for k in [k for k in analog if k not in ("Fx1", "Trigger")]:
        del analog[k], units[k]


def test_no_imu_channels_and_unknown_sensor(tmp_path):
    f, _ = _write(tmp_path, "delsys_spaces", edit=_only_force_and_trigger)
    with pytest.raises(
        InputError, match=r"trial.c3d: no IMU channels .* analog channels: Fx1, Trigger"
    ):
        read_imu(f)
    f, _ = _write(tmp_path, "delsys_spaces")
    with pytest.raises(
        InputError, match=r"trial.c3d:L_Thigh: sensor not found; available: R_Thigh, R_Shank"
    ):
        read_imu(f, ["L_Thigh"])


# ------------------------------------------- Delsys Trigno IM through Nexus: Pitch / Roll / Yaw
#: proper (P_SWAP @ signal) and improper readings of a right-handed sensor frame's X, Y, Z as
#: the file's Pitch, Roll, Yaw channels: as is, and with X and Y swapped (a mirror)
READINGS = {"as_xyz": np.eye(3), "x_y_swapped": np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1.0]])}


def _write_trigno(tmp_path, reading, series):
    """A Nexus C3D with Delsys Trigno IM channels ``DelsysTrignoBase 1: Sensor <n>IM ACC
    Pitch`` ... of ``series`` {n: ImuSeries} (100 Hz), the sensor's X, Y, Z written through
    ``READINGS[reading]`` as Pitch, Roll, Yaw; g, deg/s, uT."""
    perm = READINGS[reading]
    analog, unit_of = {}, {}
    for n, s in series.items():
        for q, unit, x in (("ACC", "g", s.acc_m_s2), ("GYR", "deg/s", s.gyro_rad_s),
                           ("MAG", "uT", s.mag_ut)):  # fmt: skip
            y = x @ perm.T
            for k, a in enumerate(("Pitch", "Roll", "Yaw")):
                lab = f"DelsysTrignoBase 1: Sensor {n}IM {q} {a}"
                analog[lab], unit_of[lab] = y[:, k] * TO_UNIT[unit], unit
    analog["DelsysTrignoBase 1: Sensor 9EMG 9"], unit_of["DelsysTrignoBase 1: Sensor 9EMG 9"] = (
        np.zeros(next(iter(series.values())).n_samples), "V")  # fmt: skip
    nf = next(iter(series.values())).n_samples
    pts = np.random.default_rng(0).normal(size=(nf, 2, 3)) * 100
    return write_c3d(tmp_path / f"trigno_{reading}.c3d", ["M1", "M2"], pts, 100.0,
                     analog=analog, analog_rate_hz=100.0, analog_units=unit_of)  # fmt: skip


@pytest.fixture(scope="module")
def hinge_imus():
    from tests.synthetic import raw_hinge

    _, imu, _ = raw_hinge(duration_s=30.0)
    return {9: imu["thigh"], 10: imu["shank"]}


@pytest.mark.parametrize("reading", sorted(READINGS))
def test_trigno_pitch_roll_yaw_channels_are_read_right_handed(tmp_path, hinge_imus, reading):
    """Real Nexus exports of Trigno IM sensors name the axes Pitch, Roll, Yaw, which says
    nothing of the frame's handedness: read as X, Y, Z, and mirrored back when the signals
    show that reading is a mirror. Either way the result is a rotation of the true frame."""
    f = _write_trigno(tmp_path, reading, hinge_imus)
    rec = read_imu(f)
    assert rec.names == ["DelsysTrignoBase 1: Sensor 9", "DelsysTrignoBase 1: Sensor 10"]
    assert read_imu(f, ["Sensor 10"]).names == ["Sensor 10"]  # the device prefix may be left out
    want = np.diag([1.0, 1.0, -1.0]) @ READINGS[reading] if reading != "as_xyz" else np.eye(3)
    assert np.linalg.det(want) > 0
    for n, truth_s in hinge_imus.items():
        s = rec[f"DelsysTrignoBase 1: Sensor {n}"]
        for ours, x in ((s.acc_m_s2, truth_s.acc_m_s2), (s.gyro_rad_s, truth_s.gyro_rad_s),
                        (s.mag_ut, truth_s.mag_ut)):  # fmt: skip
            np.testing.assert_allclose(ours, x @ want.T, rtol=1e-6, atol=1e-5 * np.abs(x).max())
    said = "a right-handed frame, as the signals show" if reading == "as_xyz" else "then mirrored"
    assert sum(said in n for n in rec.notes) == 2, rec.notes


def test_trigno_channels_without_rotation_are_kept_and_said_unchecked(tmp_path):
    """Signals that do not show the frame (no motion) keep the X, Y, Z reading, and say so."""
    n = 400
    still = ImuSeries(np.arange(n) / 100.0, None, np.zeros((n, 3)),
                      np.tile([0.0, 0.0, G], (n, 1)), np.tile([20.0, 0.0, -40.0], (n, 1)))  # fmt: skip
    f = _write_trigno(tmp_path, "as_xyz", {9: still, 10: still})
    rec = read_imu(f, ["Sensor 9"])
    np.testing.assert_allclose(rec["Sensor 9"].acc_m_s2[:, 2], G, rtol=1e-6)
    assert any("too little rotation" in n and "kept, unchecked" in n for n in rec.notes)
