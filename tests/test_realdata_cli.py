"""Real-data check of ``python -m analysis angle`` (simulated IMU from marker triads, section 3.3).

Data: ../shared/realdata/opensim-moco-walk (OpenSim example, Apache-2.0; see its README):
markers_walk.trc (100 Hz, mm) and coordinates.sto (OpenSim IK + RRA, radians, 1000 Hz,
0.45-1.80 s). The reference is interpolated onto the marker times inside its span; the
zero-mean RMSE (eq. 4c) must be <= 4 deg on both legs with the correct flexion sign.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.core.kinematics.metrics import rmse
from analysis.layout import ROOT

REPO = ROOT
DATA = REPO.parent / "shared" / "realdata" / "opensim-moco-walk"

pytestmark = pytest.mark.realdata

LEGS = {
    "r": ("R.TH1,R.TH2,R.TH3", "R.SH1,R.SH2,R.SH3"),
    "l": ("L.TH1,L.TH2,L.TH3", "L.SH1,L.SH2,L.SH3"),
    # another triad of the 4-marker left thigh cluster: its straight-leg median margin is
    # < 1 deg (and of the wrong sign); the mid-range tie-breaker must get the sign right
    "l-alt": ("L.TH1,L.TH2,L.TH4", "L.SH1,L.SH2,L.SH3"),
}


def _read_sto(path: Path) -> pd.DataFrame:
    lines = path.read_text().splitlines()
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    return pd.read_csv(path, sep="\t", skiprows=end + 1)


#: marker sets without clusters invite a knee marker in both triads
SHARED_KNEE = {
    "r": ("R.TH1,R.TH2,R.Knee", "R.Knee,R.SH1,R.SH2"),
    "l": ("L.TH1,L.TH2,L.Knee", "L.Knee,L.SH1,L.SH2"),
}


@pytest.mark.parametrize("leg", ["r", "l"])
def test_a_knee_marker_in_both_triads_runs_with_a_warning(leg, tmp_path):
    if not DATA.is_dir():
        pytest.skip(f"real data folder absent: {DATA}")
    thigh, shank = SHARED_KNEE[leg]
    out = tmp_path / f"knee_{leg}.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "analysis", "angle", "--markers", str(DATA / "markers_walk.trc"),
         "--thigh", thigh, "--shank", shank, "--out", str(out)],
        capture_output=True, text=True, cwd=REPO, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    knee = f"{leg.upper()}.Knee"
    assert f"warning: {DATA / 'markers_walk.trc'}: marker '{knee}' is in both triads" in proc.stderr
    meta = json.loads(out.with_suffix(".json").read_text())
    assert any("in both triads" in w for w in meta["method_options"]["warnings"])
    est = pd.read_csv(out)
    ref = _read_sto(DATA / "coordinates.sto")
    col = f"/jointset/walker_knee_{leg}/knee_angle_{leg}/value"
    t = est["time_s"].to_numpy()
    inside = (t >= ref["time"].min()) & (t <= ref["time"].max())
    ref_deg = np.degrees(np.interp(t[inside], ref["time"], ref[col]))
    r = rmse(ref_deg, est["flexion_deg"].to_numpy()[inside])
    corr = np.corrcoef(ref_deg, est["flexion_deg"].to_numpy()[inside])[0, 1]
    print(f"\n{leg} ({thigh} / {shank}): zero-mean RMSE {r.zero_mean:.2f} deg, corr {corr:.3f}")
    assert corr > 0.95  # the sign
    assert r.zero_mean <= 6.0  # approximate: the two cluster triads give 2.3-3.3 (above)


@pytest.mark.parametrize("leg", ["r", "l", "l-alt"])
def test_realdata_walk_zero_mean_rmse(leg, tmp_path):
    if not DATA.is_dir():
        pytest.skip(f"real data folder absent: {DATA}")
    thigh, shank = LEGS[leg]
    side = leg[0]
    out = tmp_path / f"knee_{leg}.csv"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "analysis",
            "angle",
            "--markers",
            str(DATA / "markers_walk.trc"),
            "--thigh",
            thigh,
            "--shank",
            shank,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    est = pd.read_csv(out)
    assert len(est) == 238  # one row per marker frame
    ref = _read_sto(DATA / "coordinates.sto")
    col = f"/jointset/walker_knee_{side}/knee_angle_{side}/value"
    t = est["time_s"].to_numpy()
    inside = (t >= ref["time"].min()) & (t <= ref["time"].max())
    ref_deg = np.degrees(np.interp(t[inside], ref["time"], ref[col]))
    est_deg = est["flexion_deg"].to_numpy()[inside]
    r = rmse(ref_deg, est_deg)
    corr = np.corrcoef(ref_deg, est_deg)[0, 1]
    meta = json.loads(out.with_suffix(".json").read_text())
    print(
        f"\n{leg} ({thigh} / {shank}): zero-mean RMSE {r.zero_mean:.2f} deg, absolute {r.absolute:.2f} deg, "
        f"N={r.n}, corr {corr:.3f}, quality {meta['quality']:.3f}, "
        f"sign margin {meta['sign_margin_deg']:.1f} deg, mid-range {meta['sign_midrange_deg']:.1f}"
    )
    assert r.n >= 130
    assert r.zero_mean <= 4.0
    assert corr > 0.95  # correct sign
    assert meta["sign_rule"].endswith(":marker-functional-centre")
    assert meta["sign_confident"] is True
    assert meta["sign_midrange_deg"] > 10
