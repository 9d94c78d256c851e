"""A long recording read in pieces (analysis/core/daylong.py) against the method on the whole
recording: five timed-up-and-go bouts, each followed by 79 s of sitting (tests/synthetic.py's
physically coordinated leg), read through an in-memory source in 100-s pieces, with the
analysed windows capped below what the bouts offer so that the even spread is exercised."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.core import daylong
from analysis.core.daylong import (
    flexion_from_pieces,
    informative_windows,
    relative_speed_rad_s,
    timeline_summary,
)
from analysis.core.estimate import flexion_from_imus
from analysis.core.motion.features import CODE, LABELS
from analysis.core.sensors.imu import ImuSeries
from analysis.errors import InputError
from tests.synthetic import make_leg

RATE_HZ = 100.0
BOUTS = 5
BOUT_S = 100.0


class Source:
    """Two ImuSeries as the source of flexion_from_pieces (what analysis.io.opal.OpalPieces
    is for an Opal file)."""

    def __init__(self, a: ImuSeries, b: ImuSeries):
        self.a, self.b = a, b
        self.n_samples, self.rate_hz = a.n_samples, RATE_HZ

    def piece(self, i0, i1):
        return self.a.take(slice(i0, i1)), self.b.take(slice(i0, i1))


@pytest.fixture(scope="module")
def day():
    # one placement of the sensors (the seed draws it): the same leg all day
    legs = [make_leg("tug", duration_s=BOUT_S, rate_hz=RATE_HZ, seed=0)] * BOUTS
    n = sum(h["q_a"].shape[0] for h in legs)
    t = np.arange(n) / RATE_HZ

    def series(key):
        cat = {f: np.concatenate([h[f"{f}_{key}"] for h in legs]) for f in ("q", "gyro", "acc")}
        return ImuSeries(t, cat["q"], cat["gyro"], cat["acc"])

    return series("a"), series("b")


@pytest.fixture(scope="module")
def both(day):
    a, b = day
    mp = pytest.MonkeyPatch()
    mp.setattr(daylong, "PIECE_S", 100.0)
    mp.setattr(daylong, "MAX_EXCERPT_S", 240.0)
    try:
        pieces = flexion_from_pieces(Source(a, b))
    finally:
        mp.undo()
    return pieces, flexion_from_imus(a, b)


def test_pieces_give_the_whole_recordings_angle(both):
    pieces, whole = both
    assert pieces.selection["rule"] == "informative windows spread evenly (capped)"
    assert pieces.selection["analysed_s"] <= 240.0 < pieces.selection["informative_s"]
    assert pieces.result.sign_rule == whole.result.sign_rule
    assert abs(pieces.excerpt.datum.value_deg - whole.datum.value_deg) < 0.2
    d = np.abs(((pieces.result.flexion_deg - whole.result.flexion_deg) + 180.0) % 360.0 - 180.0)
    assert np.nanmax(d) < 0.2
    assert np.array_equal(pieces.time_s, whole.time_s)


def test_pieces_label_the_whole_recording(both):
    pieces, whole = both
    agree = float(np.mean(pieces.codes == whole.result.motion.codes))
    assert agree >= 0.99, agree
    s = pieces.summary
    assert abs(sum(s["seconds"].values()) - pieces.time_s.size / RATE_HZ) < 0.05
    assert s["seconds"]["sitting"] > 0.7 * BOUTS * 79.0 and s["runs"]["walking"] >= BOUTS
    assert all(w["end_s"] - w["start_s"] >= daylong.LISTED_MIN_S for w in s["windows"])


def test_relative_speed_is_the_relative_rotation_rate():
    # the shank turns about the thigh's y axis at 2 rad/s while both turn about Z at 1 rad/s
    from scipy.spatial.transform import Rotation

    t = np.arange(200) / RATE_HZ
    common = Rotation.from_rotvec(np.outer(t, [0.0, 0.0, 1.0]))
    q_a = common.as_quat(scalar_first=True)
    q_b = (common * Rotation.from_rotvec(np.outer(2.0 * t, [0.0, 1.0, 0.0]))).as_quat(
        scalar_first=True
    )
    assert np.allclose(relative_speed_rad_s(q_a, q_b, RATE_HZ), 2.0, atol=1e-9)


def test_windows_widened_capped_forced_or_spread(monkeypatch):
    n_blocks, block_n = 100, 1000
    speed = np.zeros(n_blocks)
    speed[[10, 50, 90]] = 1.0  # three bouts of one block
    rate = block_n / daylong.BLOCK_S
    widen = int(daylong.MARGIN_S / daylong.BLOCK_S)
    got, fig = informative_windows(speed, block_n, n_blocks * block_n, rate)
    assert fig["rule"] == "informative blocks" and fig["informative_blocks"] == 3
    assert got == [((k - widen) * block_n, (k + widen + 1) * block_n) for k in (10, 50, 90)]
    forced, _ = informative_windows(speed, block_n, n_blocks * block_n, rate, force=(500, 700))
    assert forced[0] == (500, 700)
    monkeypatch.setattr(daylong, "MAX_EXCERPT_S", 10 * daylong.BLOCK_S)
    none, fig = informative_windows(np.zeros(n_blocks), block_n, n_blocks * block_n, rate)
    assert fig["rule"].startswith("no informative block") and len(none) == 10
    assert none[0][0] == 0 and none[-1][1] == n_blocks * block_n  # spread over the recording
    capped, fig = informative_windows(speed, block_n, n_blocks * block_n, rate)
    assert fig["rule"].endswith("(capped)")  # 3 windows of 7 blocks, room for 10: one, whole
    assert capped == [got[0]]
    monkeypatch.setattr(daylong, "MAX_EXCERPT_S", 5 * daylong.BLOCK_S)  # shorter than one
    capped, _ = informative_windows(speed, block_n, n_blocks * block_n, rate)
    assert capped == [(got[0][0], got[0][0] + 5 * block_n)]


def test_summary_counts_and_caps_the_runs(monkeypatch):
    codes = np.repeat(np.tile([CODE["sitting"], CODE["walking"]], 50), 1000).astype(np.int8)
    monkeypatch.setattr(daylong, "MAX_LISTED_WINDOWS", 7)
    s = timeline_summary(codes, RATE_HZ)
    assert s["n_runs"] == 100 and s["runs"] == {"sitting": 50, "walking": 50}
    assert s["n_listed"] == 7 and s["n_runs_at_least_listed_min"] == 100
    assert s["seconds"]["walking"] == 500.0 and set(s["seconds"]) <= set(LABELS)


def test_sensors_on_other_clocks_are_refused(day):
    a, b = day
    late = ImuSeries(b.time_s + 0.004, b.quat_wxyz, b.gyro_rad_s, b.acc_m_s2)
    with pytest.raises(InputError, match="timestamps differ at sample 0"):
        flexion_from_pieces(Source(a, late))


def test_the_command_reads_a_long_opal_file_in_pieces(day, tmp_path, monkeypatch):
    """``angle --imu FILE.h5`` on a recording above the long-recording length (lowered to 100 s
    here, 2 h by default): Parquet and CSV outputs with the same numbers, the day's motion
    summarised, the analysed windows in the sidecar, and the angle of the whole-file path."""
    import json

    import pandas as pd

    from analysis import angle
    from analysis.cli import main
    from analysis.io.opal import write_opal

    a, b = day
    n = a.n_samples
    recs = {
        label: {
            "sensor_id": sid,
            "time_us": (1_000_000_000 + np.arange(n) * 10_000).astype(np.uint64),
            "quat_wxyz": s.quat_wxyz,
            "gyro_rad_s": s.gyro_rad_s,
            "acc_m_s2": s.acc_m_s2,
            "mag_ut": np.zeros((n, 3)),
            "rate_hz": RATE_HZ,
        }
        for label, sid, s in (("Right Thigh", "11", a), ("Right Shank", "12", b))
    }
    f = write_opal(tmp_path / "day.h5", recs)
    args = ["angle", "--imu", str(f), "--thigh", "Right Thigh", "--shank", "Right Shank"]
    assert main([*args, "--out", str(tmp_path / "whole.csv")]) == 0
    monkeypatch.setattr(angle, "LONG_RECORDING_S", 100.0)
    assert main([*args, "--out", str(tmp_path / "day.parquet")]) == 0
    meta_pq = json.loads((tmp_path / "day.json").read_text())
    assert meta_pq["outputs"] == {"parquet": str(tmp_path / "day.parquet"),
                                  "columns": ["time_s", "flexion_deg"]}  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "day.csv")]) == 0
    pq_ = pd.read_parquet(tmp_path / "day.parquet")
    csv = pd.read_csv(tmp_path / "day.csv")
    whole = pd.read_csv(tmp_path / "whole.csv")
    assert len(pq_) == len(csv) == len(whole) == n
    assert np.allclose(pq_.to_numpy(), csv.to_numpy(), atol=5e-7, equal_nan=True)
    d = np.abs(((pq_.flexion_deg - whole.flexion_deg) + 180.0) % 360.0 - 180.0)
    assert d.max() < 0.2
    meta = json.loads((tmp_path / "day.json").read_text())
    whole_meta = json.loads((tmp_path / "whole.json").read_text())
    assert meta["outputs"]["csv"].endswith("day.csv")
    lr = meta["long_recording"]
    assert lr["rule"] == "informative blocks" and lr["windows"] == len(lr["windows_s"]) == BOUTS
    assert set(meta["motion"]) >= {"seconds", "runs", "windows", "n_runs"}
    assert meta["sign_rule"] == whole_meta["sign_rule"]
    assert abs(meta["datum"]["value_deg"] - whole_meta["datum"]["value_deg"]) < 0.2
    assert meta["inputs"]["sensors"]["thigh"]["id"] == "11" and "motion" not in meta["inputs"]
