"""The datums in the stages: the PCA stage's per-trial columns and static recordings
(analysis.stages.pca) and Table 1's added columns (analysis.stages.bland_altman)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.core.datum.resolve import DatumResult
from analysis.core.kinematics.rotations import wrap_deg
from analysis.io.c3d import write_c3d
from analysis.io.manifest import build_manifest
from analysis.stages.bland_altman import TABLE1_COLUMNS, table1
from analysis.stages.pca import TrialEstimate, datum_columns, static_recordings

PAPER_COLUMNS = [
    "rmse0_simimu_deg",
    "rmse0_imu_deg",
    "rmse0_simseel_deg",
    "rmse_abs_simimu_deg",
]


def test_trial_estimate_with_each_datum_and_its_columns():
    t = np.arange(300) / 100.0
    truth = 30.0 - 25.0 * np.cos(2 * np.pi * t)
    paper = wrap_deg(truth + 170.0 + 0.5 * np.sin(7 * t))  # eq. 3 straddles +-180 deg
    datums = {
        "paper": DatumResult("paper", 0.0, np.nan, "eq. 3 as published", False),
        "auto": DatumResult("auto", 171.0, 3.5, "gait-extension:walking", True),
    }
    e = TrialEstimate("simIMU", paper, None, "", datums)
    auto = e.with_datum("auto")
    np.testing.assert_allclose(auto, truth - 1.0 + 0.5 * np.sin(7 * t), atol=1e-9)
    assert np.isnan(e.with_datum("static")).all()
    cols = datum_columns(e, truth)
    expected = np.sqrt(np.mean((1.0 - 0.5 * np.sin(7 * t)) ** 2))
    assert cols["rmse_abs_auto_deg"] == pytest.approx(expected, rel=1e-9)
    assert cols["offset_auto_deg"] == pytest.approx(np.mean(1.0 - 0.5 * np.sin(7 * t)))
    assert cols["datum_auto_rule"] == "gait-extension:walking" and cols["datum_auto_confident"]
    assert np.isnan(cols["rmse_abs_static_deg"]) and cols["datum_static_rule"] == ""


def _pca_rows(rng, with_datums: bool) -> pd.DataFrame:
    rows = []
    for s in ("Y1", "Y2"):
        for trial in (6, 7):
            for est in ("simIMU", "IMU"):
                for truth in ("opensim", "generator"):
                    r = {
                        "subject": s,
                        "trial": trial,
                        "included": True,
                        "estimator": est,
                        "truth": truth,
                        "rmse_abs_deg": rng.uniform(5, 30),
                        "rmse0_deg": rng.uniform(1, 5),
                        "n": int(rng.integers(500, 900)),
                    }
                    if with_datums:
                        r["rmse_abs_auto_deg"] = rng.uniform(1, 6)
                        r["rmse_abs_static_deg"] = rng.uniform(1, 6) if est == "simIMU" else np.nan
                    rows.append(r)
    return pd.DataFrame(rows)


def test_table1_keeps_the_paper_columns_and_pools_the_datum_columns_by_samples():
    rng = np.random.default_rng(3)
    pca = _pca_rows(rng, with_datums=True)
    seel = pd.DataFrame(
        [
            {"subject": s, "trial": t, "included": True, **{f"rmse0_{k}_deg": 2.0 for k in ("opensim", "generator")},
             **{f"n_{k}": 600 for k in ("opensim", "generator")}}
            for s in ("Y1", "Y2") for t in (6, 7)
        ]
    )  # fmt: skip
    tab, both = table1(pca, seel, "opensim")
    old, _ = table1(pca.drop(columns=["rmse_abs_auto_deg", "rmse_abs_static_deg"]), seel, "opensim")
    names = [TABLE1_COLUMNS[c] for c in PAPER_COLUMNS]
    assert list(tab.columns[:6]) == ["Subject", "n_trials", *names]  # the paper's, first
    pd.testing.assert_frame_equal(tab[names], old[names])
    assert old[TABLE1_COLUMNS["rmse_abs_auto_simimu_deg"]].isna().all()
    p = pca[(pca.truth == "opensim") & (pca.estimator == "simIMU")]
    expect = np.sqrt(np.sum(p.n * p.rmse_abs_auto_deg**2) / p.n.sum())
    total = tab[tab.Subject == "Total"].iloc[0]
    assert total[TABLE1_COLUMNS["rmse_abs_auto_simimu_deg"]] == pytest.approx(expect, rel=1e-12)
    assert np.isnan(total[TABLE1_COLUMNS["rmse_abs_static_imu_deg"]])
    assert set(both.truth) == {"opensim", "generator"}
    assert "rmse_abs_static_simimu_deg_trialmean" in both


def _leg_c3d(path, labels, n=200):
    t = np.arange(n) / 100.0
    pts = np.zeros((n, len(labels), 3))
    for i in range(len(labels)):
        pts[:, i, 0] = 100.0 * i
        pts[:, i, 1] = 20.0 * (i % 3)
        pts[:, i, 2] = 900.0 - 80.0 * i + 0.01 * np.sin(t)
    write_c3d(path, labels, pts, 100.0)


def test_static_recordings_from_the_manifest(tmp_path):
    labels = ["RTH1", "RTH2", "RTH3", "RSH1", "RSH2", "RSH3"]
    _leg_c3d(tmp_path / "Y1_static.c3d", labels)
    _leg_c3d(tmp_path / "Y2_static.c3d", labels[:5])
    man = build_manifest(
        [
            {"path": tmp_path / "Y1_static.c3d", "kind": "static_c3d", "subject": "Y1", "rate_hz": 100},
            {"path": tmp_path / "Y2_static.c3d", "kind": "static_c3d", "subject": "Y2", "rate_hz": 100},
        ],
        tmp_path,
    )  # fmt: skip
    man.attrs["root"] = str(tmp_path)
    params = {
        "lowpass_hz": 30.0,
        "lowpass_order": 6,
        "gap_fill_max_frames": 10,
        "thigh_triad": labels[:3],
        "shank_triad": labels[3:],
        "imu_thigh_label": "Right Thigh",
        "imu_shank_label": "Right Shank",
    }
    got = static_recordings(man, {**params, "subject": "Y1"})
    rec = got["simIMU"]
    assert rec.rate_hz == 100.0 and len(rec.thigh) == 3 and rec.thigh[0].shape == (200, 3)
    assert rec.where.endswith("Y1_static.c3d")
    assert "no static_imu_h5 row" in got["IMU"]
    got = static_recordings(man, {**params, "subject": "Y2"})
    assert "Y2_static.c3d:RSH3" in got["simIMU"] and "not in the static trial" in got["simIMU"]
    got = static_recordings(man, {**params, "subject": "Y3"})
    assert "no static_c3d row" in got["simIMU"]
