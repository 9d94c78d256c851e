"""Real-data check of this project's IK code path (analysis.opensim.ik.run_ik, paper 3.3).

Public OpenSim example walk (../shared/realdata/opensim-moco-walk, see its README): the
distributed scaled model, marker file and IK task set go through run_ik for 0.45-1.80 s;
the knee angles must match the distributed reference (IK + RRA, radians, 1000 Hz) within
3.5 degrees RMS on both legs (about 2.8 / 1.5 degrees when that folder was made).
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis.layout import ROOT

REAL = ROOT.parent / "shared" / "realdata" / "opensim-moco-walk"

pytestmark = [pytest.mark.realdata, pytest.mark.opensim]


def test_walk_knee_angle_matches_reference(tmp_path):
    if not REAL.is_dir():
        pytest.skip(f"real data folder absent: {REAL}")
    pytest.importorskip("opensim")
    from analysis.io.mot import read_mot
    from analysis.opensim.ik import IkSettings, run_ik

    res = run_ik(
        REAL / "subject_walk_scaled.osim",
        REAL / "markers_walk.trc",
        tmp_path / "walk_ik.mot",
        IkSettings(task_set_xml=REAL / "ik_tasks_walk.xml", start_s=0.45, end_s=1.80),
        log_path=tmp_path / "opensim.log",
    )
    assert res.time_s[0] == pytest.approx(0.45) and res.time_s[-1] == pytest.approx(1.80)
    assert res.time_s.size == 136
    ref, header = read_mot(REAL / "coordinates.sto")
    assert header.in_degrees is False
    rms = {}
    for s in "rl":
        col = ref[f"/jointset/walker_knee_{s}/knee_angle_{s}/value"].to_numpy()
        ref_deg = np.rad2deg(np.interp(res.time_s, ref["time"].to_numpy(), col))
        d = res.knee_deg(s) - ref_deg
        rms[s] = float(np.sqrt(np.mean(d**2)))
        assert np.ptp(ref_deg) > 40  # a real gait knee excursion, not a flat line
    assert rms["r"] < 3.5 and rms["l"] < 3.5, rms
    # marker fit of a real trial: centimetre-level, as OpenSim's own report says
    assert res.summary()["marker_rms_m"] < 0.03
