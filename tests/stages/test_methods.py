"""Stage 10 (analysis.stages.methods) on one generated trial: every option through the one
estimation path, the onboard option equal to stage 03, the disturbance curve reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.cohort.generate import GenerateRun, fault_table, generate_cohort, load_params
from analysis.core.estimate import flexion_from_imus
from analysis.core.options import MethodOptions
from analysis.ingest.store import read_ingested, write_ingested
from analysis.ingest.trial import ingest_trial
from analysis.io.manifest import read_manifest
from analysis.layout import PARAMS_DIR, ROOT, ingest_path
from analysis.params import load_subject_params
from analysis.stages import methods
from analysis.stages.ingest import ingest_options
from analysis.stages.pca import estimate_imu, imu_series


def _clean_trial(cp: dict) -> tuple[str, int]:
    """The first analysed trial without an injected fault (generator truth)."""
    faults = fault_table(cp)
    return next((s, t) for s in ("Y2", "Y1", "Y3") for t in (6, 7, 8) if (s, t) not in faults)


CP = load_params(PARAMS_DIR / "cohort.yaml")
SUBJECT, TRIAL = _clean_trial(CP)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("methods")
    cp = CP
    man_path = d / "data" / "manifest.csv"
    generate_cohort(
        cp,
        out=d / "data",
        manifest=man_path,
        subjects=[SUBJECT],
        trials=[TRIAL],
        run=GenerateRun(jobs=1, progress=False, root=ROOT, static=False),
    )
    man = read_manifest(man_path)
    sp = {**load_subject_params(PARAMS_DIR / "subjects" / f"{SUBJECT}.yaml"), "trials": [TRIAL]}
    tr = ingest_trial(man, SUBJECT, TRIAL, ingest_options(sp))
    write_ingested(ingest_path(d / "build", SUBJECT, TRIAL), tr)
    return cp, man, d / "build", sp


@pytest.fixture(scope="module")
def trial_rows(tiny):
    _, man, build, sp = tiny
    return methods.methods_trial(man, build, sp, TRIAL)


def test_every_option_is_estimated(trial_rows):
    rows, timing, batch = trial_rows
    import pandas as pd

    df = pd.DataFrame(rows)
    got = set(zip(df.estimator, df.orientation, df.axis, strict=True))
    assert got == set(methods.OPTIONS)
    gen = df[df.truth == "generator"]
    assert gen.rmse0_deg.notna().all(), gen[gen.rmse0_deg.isna()][["orientation", "axis", "error"]]
    assert (gen.rmse0_deg < 15).all()  # degrees; a broken option would be tens of degrees off
    assert df[df.estimator == "IMU"].e_axis_deg.between(0, 90).all()
    assert set(batch) == {"onboard", "vqf-offline", "vqf6d-heading"}
    assert len(timing) == len(methods.OPTIONS)
    # no OpenSim IK in this folder: the OpenSim truth is missing, not an error
    assert df[df.truth == "opensim"].rmse0_deg.isna().all()


def test_onboard_option_is_stage_03s_estimate(tiny, trial_rows):
    """The raw-recording path with orientation='onboard' and the trial bounds as the span gives
    exactly the estimate of the ingest's samples (stage 03's input): one estimation path."""
    _, _, build, sp = tiny
    _, _, batch = trial_rows
    tr = read_ingested(ingest_path(build, SUBJECT, TRIAL))
    ref = flexion_from_imus(
        imu_series(tr, "thigh"), imu_series(tr, "shank"), MethodOptions(frame=sp["frame"])
    )
    est = batch["onboard"]
    np.testing.assert_array_equal(est.time_s, ref.time_s)
    np.testing.assert_allclose(est.result.flexion_deg, ref.result.flexion_deg, atol=1e-9)
    stage03 = estimate_imu(tr, sp).flexion_deg  # stage 03 publishes eq. 3's own datum
    mine = methods.on_frames(tr.time_s, est.time_s, est.result.flexion_deg)
    d = (mine - stage03)[np.isfinite(stage03)]
    assert np.ptp(d) < 1e-6  # same waveform, only the datum differs


def test_summary_and_online(trial_rows):
    import pandas as pd

    rows, _, batch = trial_rows
    table = methods.summarise(pd.DataFrame(rows), "generator")
    assert len(table) == len(methods.OPTIONS)
    assert table.n_trials.isin([0, 1]).all()
    o = methods.online_trial(batch["vqf-offline"])
    assert o["converged_lam1"] and o["final_axis_diff_lam1_deg"] < 1e-6
    assert o["rmse0_online_lam1_deg"] < 3.0


def test_disturbance_scaling_and_curve(tiny, trial_rows):
    cp, _, _, sp = tiny
    p0 = methods.scaled_params(cp, 0.0)
    p2 = methods.scaled_params(cp, 2.0)
    mag = cp["magfield"]
    if "disturbance_scale" in mag:
        assert p0["magfield"]["disturbance_scale"] == 0.0
        assert p2["magfield"]["disturbance_scale"] == 2.0 * mag["disturbance_scale"]
    assert cp["magfield"] == mag  # the caller's parameters are not modified
    curve = methods.disturbance_curve(cp, {SUBJECT: sp}, [TRIAL], [1.0], ROOT)
    assert set(curve.orientation) == {"onboard", "vqf-offline", "vqf6d-heading"}
    # scale 1 regenerates the cohort's own trial: the same numbers as the stage's rows
    rows = trial_rows[0]
    for _, r in curve.iterrows():
        same = [
            x["rmse0_deg"]
            for x in rows
            if x["estimator"] == "IMU" and x["orientation"] == r.orientation
            and x["axis"] == "pca" and x["truth"] == "generator"
        ]  # fmt: skip
        assert r.rmse0_deg == pytest.approx(same[0], abs=1e-9)
