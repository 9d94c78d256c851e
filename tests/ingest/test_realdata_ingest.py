"""Marker part of the ingest on two real Vicon Nexus C3D files (250 Hz, large gaps, force
plates, no HEAD marker, no IMU): ../shared/realdata/vicon-c3d/ (see its README.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from analysis.core.kinematics.filtering import fill_gaps
from analysis.ingest.detectors import DEFAULT_PARAMS
from analysis.ingest.trial import ingest_markers
from analysis.io.markers import gap_statistics, read_markers
from analysis.layout import ROOT

pytestmark = pytest.mark.realdata

REAL = ROOT.parent / "shared" / "realdata" / "vicon-c3d"
FILES = ["walking2.c3d", "walking5.c3d"]


@pytest.fixture(scope="module", params=FILES)
def real(request):
    if not REAL.is_dir():
        pytest.skip(f"real data folder {REAL} is absent")
    md = read_markers(REAL / request.param)
    out, gaps = ingest_markers(md)
    return request.param, md, out, gaps


def test_reader_path_and_rate(real):
    name, md, out, _ = real
    assert md.rate_hz == 250.0
    assert md.analog_rate_hz == 2000.0 and len(md.analog) > 0  # force-plate channels
    assert DEFAULT_PARAMS["head_label"] not in md.labels  # no head marker: no trial bounds
    assert out.shape == md.points_mm.shape
    for lab in ("RTH1", "RTH2", "RTH3", "RTB1", "RTB2", "RTB3"):
        assert lab in md.labels


def test_gap_table_matches_gap_statistics(real):
    name, md, out, gaps = real
    stats = gap_statistics(md).set_index("label")
    per = gaps.groupby("label")["length_frames"].agg(["sum", "count", "max"])
    missing = stats[stats["n_missing"] > 0]
    assert set(per.index) == set(missing.index)
    assert (per["sum"] == missing.loc[per.index, "n_missing"]).all()
    assert (per["count"] == missing.loc[per.index, "n_gaps"]).all()
    assert (per["max"] == missing.loc[per.index, "longest_gap_frames"]).all()
    # the large cluster gaps of the README: 300-600 missing frames in RTH1..3 / RTB1..3
    for lab in ("RTH1", "RTH3", "RTB1", "RTB2", "RTB3"):
        assert 300 <= stats.loc[lab, "n_missing"] <= 700, (lab, stats.loc[lab, "n_missing"])
    # all real gaps touch the recording edges: nothing may be filled, NaN kept exactly
    long_or_edge = (gaps["length_frames"] > DEFAULT_PARAMS["gap_fill_max_frames"]) | (
        gaps["note"] == "at recording edge"
    )
    assert not gaps.loc[long_or_edge, "filled"].any()
    miss_in = np.isnan(md.points_mm).any(axis=2)
    filled_frames = int(gaps.loc[gaps["filled"], "length_frames"].sum())
    assert int(np.isnan(out).any(axis=2).sum()) == int(miss_in.sum()) - filled_frames
    print(
        f"\n{name}: {len(gaps)} gaps, {int(gaps['filled'].sum())} filled, "
        f"longest {int(gaps['length_frames'].max())} frames, "
        f"{int((gaps['note'] == 'at recording edge').sum())} at the edges"
    )


def test_filter_at_250hz_is_gentle_in_band_and_cuts_high_frequencies(real):
    name, md, out, _ = real
    d = out - md.points_mm
    rms = float(np.sqrt(np.nanmean(d**2)))
    assert rms < 1.0, rms  # measured about 0.3 mm: 30 Hz keeps gait kinematics
    # longest valid run of RKNE-like lateral knee marker: compare spectra above 60 Hz
    lab = "RLFC" if "RLFC" in md.labels else md.labels[0]
    m = md.labels.index(lab)
    ok = np.isfinite(md.points_mm[:, m, 0])
    idx = np.flatnonzero(ok)
    seg = slice(idx[0], idx[0] + 256)
    assert ok[seg].all()
    f, p_raw = welch(md.points_mm[seg, m, 0], fs=250.0, nperseg=128)
    _, p_out = welch(out[seg, m, 0], fs=250.0, nperseg=128)
    hi = f > 60
    assert 10 * np.log10(p_out[hi].sum() / p_raw[hi].sum()) < -20.0


def test_injected_short_interior_gaps_are_filled_on_real_trajectories(real):
    name, md, _, _ = real
    raw = md.points_mm
    p = raw.copy()
    valid = ~np.isnan(p).any(axis=2)
    made = 0
    for m in range(p.shape[1]):  # one 10-frame gap in the middle of each long valid stretch
        idx = np.flatnonzero(valid[:, m])
        if idx.size < 300:
            continue
        s = idx[len(idx) // 2]
        if valid[s - 20 : s + 30, m].all():
            p[s : s + 10, m] = np.nan
            made += 1
    assert made >= 20
    filled, gaps = fill_gaps(p, md.labels, md.rate_hz, 10)
    assert int(gaps["filled"].sum()) == made
    sel = np.isnan(p).any(axis=2) & valid
    err = np.linalg.norm(filled[sel] - raw[sel], axis=1)
    # 40 ms gaps on real gait trajectories: median error of a millimetre or so
    assert np.median(err) < 2.0, np.median(err)
    print(f"\n{name}: {made} injected 10-frame gaps, fill error median {np.median(err):.2f} mm")
