"""The CLI and the stages compute knee flexion with the same functions (analysis.core.estimate).

One cohort trial is generated and ingested; the PCA stage's estimates and the command-line
tool's, fed with the same samples, must agree to 1e-9 degrees:

* markers: the ingested (already filtered) triads go through ``angle.angle_from_marker_data``
  with ``lowpass_hz=0`` and through ``stages.pca.estimate_simimu``;
* IMUs: the ingested IMU samples are written to an Opal HDF5 file and read back by the CLI's
  own ``main`` (a real file round trip), against ``stages.pca.estimate_imu``;
* every axis estimator (``pca``, ``seel``, ``olsson``): the CLI's ``--axis`` against the stage
  that publishes it (``stages.seel.seel_trial``, the simSeel column) or the methods stage's call
  (``flexion_from_triads`` / ``flexion_from_imus`` with ``MethodOptions(axis=...)``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.angle import angle_from_marker_data
from analysis.cli import main
from analysis.cohort import generate as gen
from analysis.core.estimate import flexion_from_imus, flexion_from_triads
from analysis.core.options import AXES, MethodOptions
from analysis.ingest.trial import ingest_subject
from analysis.io._common import MarkerData
from analysis.io.opal import write_opal
from analysis.layout import PARAMS_DIR, ROOT
from analysis.params import load_subject_params
from analysis.stages.common import triad_points
from analysis.stages.ingest import ingest_options
from analysis.stages.pca import estimate_imu, estimate_simimu, imu_series
from analysis.stages.seel import seel_trial

SUBJECT, TRIAL = "Y3", 7


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("onepath")
    man = tmp / "data-manifest.csv"
    params = gen.load_params(PARAMS_DIR / "cohort.yaml")
    gen.generate_cohort(
        params,
        tmp / "synthetic",
        man,
        [SUBJECT],
        [TRIAL],
        run=gen.GenerateRun(jobs=1, progress=False, root=ROOT),
    )
    sp = load_subject_params(PARAMS_DIR / "subjects" / f"{SUBJECT}.yaml")
    sp["trials"] = [TRIAL]
    ingest_subject(man, SUBJECT, ingest_options(sp), out_dir=tmp / "ingest")
    from analysis.ingest.store import read_ingested

    tr = read_ingested(tmp / "ingest" / SUBJECT / f"{SUBJECT}_TUG{TRIAL:02d}.h5")
    assert tr.included, tr.reason
    return tr, sp, tmp


def test_marker_path_is_one_function(trial):
    tr, sp, _ = trial
    stage = estimate_simimu(tr, sp)
    md = MarkerData(labels=list(tr.labels), points_mm=tr.markers_mm, rate_hz=tr.marker_rate_hz)
    opts = MethodOptions(frame=sp["frame"], datum="paper")
    _, res, _ = angle_from_marker_data(
        md, sp["thigh_triad"], sp["shank_triad"], opts, lowpass_hz=0.0
    )
    ok = np.isfinite(stage.flexion_deg)
    assert ok.sum() > 500
    assert np.array_equal(ok, np.isfinite(res.flexion_deg))
    assert np.max(np.abs(res.flexion_deg[ok] - stage.flexion_deg[ok])) < 1e-9
    assert res.sign_rule == stage.result.sign_rule
    # the CLI's default datum (auto) is the stage's auto datum of the same estimate
    _, res, _ = angle_from_marker_data(
        md, sp["thigh_triad"], sp["shank_triad"], MethodOptions(frame=sp["frame"]), lowpass_hz=0.0
    )
    assert np.max(np.abs(res.flexion_deg[ok] - stage.with_datum("auto")[ok])) < 1e-9


def _stage_triads(tr, sp, axis):
    """What the stages compute with ``axis`` on the trial's triads (the paper's datum)."""
    if axis == "pca":
        return estimate_simimu(tr, sp).result, None
    if axis == "seel":
        est = seel_trial(tr, sp)
    else:
        opts = MethodOptions(frame=sp["frame"], axis=axis, datum="paper")
        thigh, shank = triad_points(tr, sp["thigh_triad"]), triad_points(tr, sp["shank_triad"])
        est = flexion_from_triads(thigh, shank, tr.marker_rate_hz, opts)
    return est.result, est.axis_quality


@pytest.mark.parametrize("axis", AXES)
def test_every_axis_estimator_is_one_path_markers(trial, axis):
    tr, sp, _ = trial
    stage, quality = _stage_triads(tr, sp, axis)
    md = MarkerData(labels=list(tr.labels), points_mm=tr.markers_mm, rate_hz=tr.marker_rate_hz)
    opts = MethodOptions(frame=sp["frame"], axis=axis, datum="paper")
    _, res, _ = angle_from_marker_data(
        md, sp["thigh_triad"], sp["shank_triad"], opts, lowpass_hz=0.0
    )
    ok = np.isfinite(stage.flexion_deg)
    assert ok.sum() > 500
    assert np.array_equal(ok, np.isfinite(res.flexion_deg))
    assert np.max(np.abs(res.flexion_deg[ok] - stage.flexion_deg[ok])) < 1e-9
    np.testing.assert_allclose(res.axis_B, stage.axis_B, atol=1e-12)
    if axis != "pca":
        # the estimator's own axis, not the PCA's: a different axis, its own quality figure
        pca = estimate_simimu(tr, sp).result
        assert quality["name"] == {"seel": "rms_residual", "olsson": "axis_sd"}[axis]
        assert 0.0 < quality["pca_axis_angle_deg"]["B"] < 25.0
        assert np.degrees(np.arccos(min(1.0, abs(float(res.axis_B @ pca.axis_B))))) > 1e-6
        assert res.sign_rule == pca.sign_rule  # the PCA of the same samples decided the sign


def _opal_file(tr, sp, tmp_path):
    t0_us = 1_700_000_000_000_000
    recs = {}
    for seg, label in (("thigh", sp["imu_thigh_label"]), ("shank", sp["imu_shank_label"])):
        d = tr.imu[seg]
        recs[label] = {
            "sensor_id": str(100 + len(recs)),
            "time_us": (
                t0_us + np.round((d["time_s"] - tr.imu["thigh"]["time_s"][0]) * 1e6)
            ).astype(np.uint64),
            "quat_wxyz": d["quat_wxyz"],
            "gyro_rad_s": d["gyro_rad_s"],
            "acc_m_s2": d["acc_m_s2"],
            "mag_ut": d["mag_ut"],
            "rate_hz": 128.0,
        }
    return write_opal(tmp_path / "trial_opal.h5", recs)


@pytest.mark.parametrize("axis", ["seel", "olsson"])
def test_every_axis_estimator_is_one_path_imus(trial, tmp_path, axis):
    from analysis.angle import angle_from_imu

    tr, sp, _ = trial
    f = _opal_file(tr, sp, tmp_path)
    opts = MethodOptions(frame=sp["frame"], axis=axis, datum="paper")
    stage = flexion_from_imus(imu_series(tr, "thigh"), imu_series(tr, "shank"), opts)
    _, res, _ = angle_from_imu(f, sp["imu_thigh_label"], sp["imu_shank_label"], opts)
    assert res.flexion_deg.shape == stage.result.flexion_deg.shape
    assert np.max(np.abs(res.flexion_deg - stage.result.flexion_deg)) < 1e-9
    assert stage.axis_method == axis and "pca_axis_angle_deg" in stage.axis_quality


def test_imu_path_is_one_function_through_a_file(trial, tmp_path):
    tr, sp, _ = trial
    stage = estimate_imu(tr, sp)
    assert stage.result is not None, stage.error
    f = _opal_file(tr, sp, tmp_path)
    out = tmp_path / "knee.csv"
    rc = main(
        ["angle", "--imu", str(f), "--thigh", sp["imu_thigh_label"], "--shank",
         sp["imu_shank_label"], "--frame", sp["frame"], "--datum", "paper", "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    cli = pd.read_csv(out)["flexion_deg"].to_numpy()
    # the stage's native-rate series (before its interpolation onto the Vicon frames)
    assert cli.shape == stage.result.flexion_deg.shape
    assert np.max(np.abs(cli - stage.result.flexion_deg)) < 1e-5  # CSV keeps 6 decimals
    # and in memory, without the CSV's rounding: the same function gives the same numbers
    from analysis.angle import angle_from_imu

    _, res, _ = angle_from_imu(
        f,
        sp["imu_thigh_label"],
        sp["imu_shank_label"],
        MethodOptions(frame=sp["frame"], datum="paper"),
    )
    assert np.max(np.abs(res.flexion_deg - stage.result.flexion_deg)) < 1e-9
    assert res.sign_rule == stage.result.sign_rule
