"""BIDS-Motion in and out (analysis/io/bids.py, the CLI's --bids/--motion/--out-bids, .mot).

The session of the tests is built in the layout of the specification's example
(``src/modality-specific-files/motion.md``: one ``_motion.tsv`` without header per tracking
system, its ``_channels.tsv`` with ``name, component, type, tracked_point, units`` and a
``_motion.json``, the ``acq_time`` of each in ``scans.tsv``) with Noraxon-style names
(``leftThigh``, ``leftShank``, gyroscopes in deg/s, accelerometers in g) and a Qualisys
system of marker positions in metres. Its samples are one trial of the embedded synthetic
cohort, so both paths can be compared with the same trial read from its own files (Opal
HDF5, C3D). The cohort export and the derivatives are checked by the specification's own
validator (bids-validator-deno).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main
from analysis.cohort.bids_export import export_cohort
from analysis.errors import InputError
from analysis.ingest.trial import ingest_trial
from analysis.io.bids import (
    motion_imu,
    motion_markers,
    read_motion,
    system_offset_s,
    write_motion,
)
from analysis.io.bids_study import main as bids_study_main
from analysis.io.bids_study import study_from_bids
from analysis.io.c3d import read_c3d
from analysis.io.imu import detect_imu_format, read_imu
from analysis.io.manifest import read_manifest, resolve_path
from analysis.io.markers import ReadWarning, read_markers
from analysis.io.opal import read_opal
from analysis.params import load_subject_params

G = 9.80665
VALIDATOR = Path(sys.executable).with_name("bids-validator-deno")


def _validate(root: Path) -> list[dict]:
    """The validator's errors on ``root`` (every row of every TSV checked)."""
    r = subprocess.run(
        [str(VALIDATOR), str(root), "--format", "json", "--max-rows", "-1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    issues = json.loads(r.stdout)["issues"]["issues"]
    return [i for i in issues if i["severity"] == "error"]


@pytest.fixture(scope="module")
def trial(synthetic_cohort):
    """Y9 trial 6 (a trigger subject) of the synthetic cohort: (manifest folder, c3d, h5)."""
    manifest = synthetic_cohort(["Y9"], [6])
    folder = manifest.parent / "synthetic" / "Y9"
    return manifest, folder / "Y9_TUG06.c3d", folder / "Y9_TUG06_opal.h5"


@pytest.fixture(scope="module")
def noraxon(trial, tmp_path_factory):
    """A BIDS-Motion session: tracksys-noraxon (leftThigh/leftShank, deg/s, g, mG... as
    Noraxon exports name them) and tracksys-qualisys (POS in m), paired by acq_time."""
    _, c3d, h5 = trial
    root = tmp_path_factory.mktemp("bids") / "ds"
    root.mkdir()
    (root / "dataset_description.json").write_text(
        json.dumps({"Name": "noraxon test", "BIDSVersion": "1.10.0", "DatasetType": "raw"})
    )
    (root / "participants.tsv").write_text("participant_id\tage\nsub-01\t30\n")
    (root / "README").write_text("test session\n")
    motion = root / "sub-01" / "ses-lab" / "motion"
    ent = {"sub": "01", "ses": "lab", "task": "TUG", "run": "1"}
    sensors = read_opal(h5)
    names = {"Right Thigh": "leftThigh", "Right Shank": "leftShank"}
    rows, cols = [], []
    for o in sensors.values():
        pt = names[o.label]
        for kind, unit, x in (("ACCEL", "g", o.acc_m_s2 / G), ("GYRO", "deg/s",
                              np.degrees(o.gyro_rad_s)), ("MAGN", "uT", o.mag_ut)):  # fmt: skip
            rows += [(f"{pt}_{kind}_{c}", c, kind, pt, unit) for c in "xyz"]
            cols.append(x)
        rows += [
            (f"{pt}_{q}", q, "ORNT", pt, "n/a") for q in ("quat_w", "quat_x", "quat_y", "quat_z")
        ]
        cols.append(o.quat_wxyz)
    ch = pd.DataFrame(rows, columns=["name", "component", "type", "tracked_point", "units"])
    rate = next(iter(sensors.values())).rate_hz
    side = {"SamplingFrequency": rate, "TaskName": "TUG", "TrackingSystemName": "Noraxon"}
    imu = write_motion(motion, {**ent, "tracksys": "noraxon"}, ch, np.column_stack(cols), side)
    md = read_c3d(c3d)
    rows = [(f"{m}_{c}", c, "POS", m, "m") for m in md.labels for c in "xyz"]
    ch = pd.DataFrame(rows, columns=["name", "component", "type", "tracked_point", "units"])
    pts = md.points_mm.reshape(md.n_frames, -1) / 1000.0
    side = {"SamplingFrequency": md.rate_hz, "TaskName": "TUG", "TrackingSystemName": "Qualisys"}
    opt = write_motion(motion, {**ent, "tracksys": "qualisys"}, ch, pts, side)
    (motion.parent / "sub-01_ses-lab_scans.tsv").write_text(
        "filename\tacq_time\n"
        f"motion/{imu.name}\t2024-05-01T10:00:00.000000\n"
        f"motion/{opt.name}\t2024-05-01T10:00:03.250000\n"
    )
    return root, imu, opt


def _angle(args, capsys):
    status = main(["angle", *args])
    return status, capsys.readouterr().err


def test_both_paths_of_a_noraxon_and_qualisys_session(noraxon, trial, tmp_path, capsys):
    root, imu, opt = noraxon
    _, c3d, h5 = trial
    assert _validate(root) == []
    common = ["--bids", str(root), "--subject", "01", "--task", "TUG", "--session", "lab"]
    s, err = _angle([*common, "--thigh", "leftThigh", "--shank", "LeftShank",
                     "--out", str(tmp_path / "imu.csv")], capsys)  # fmt: skip
    assert s == 0, err
    s, err = _angle(["--imu", str(h5), "--thigh", "Right Thigh", "--shank", "Right Shank",
                     "--out", str(tmp_path / "ref.csv")], capsys)  # fmt: skip
    assert s == 0, err
    a = pd.read_csv(tmp_path / "imu.csv")
    b = pd.read_csv(tmp_path / "ref.csv")
    assert len(a) == len(b) and np.allclose(a["time_s"], b["time_s"])
    # deg/s and g converted back: the same angle up to the conversions' rounding
    assert np.nanmax(np.abs(a["flexion_deg"] - b["flexion_deg"])) < 1e-3
    tri = ["--thigh", "RTH1,RTH2,RTH3", "--shank", "RSH1,RSH2,RSH3"]
    s, err = _angle([*common, *tri, "--out", str(tmp_path / "mk.csv")], capsys)
    assert s == 0, err
    s, err = _angle(["--markers", str(c3d), *tri, "--out", str(tmp_path / "mref.csv")], capsys)
    assert s == 0, err
    a = pd.read_csv(tmp_path / "mk.csv")
    b = pd.read_csv(tmp_path / "mref.csv")
    assert len(a) == len(b)
    assert np.nanmax(np.abs(a["flexion_deg"] - b["flexion_deg"])) < 1e-3


def test_the_readers_units_and_the_pairing_rule(noraxon, trial):
    root, imu_path, opt_path = noraxon
    _, c3d, h5 = trial
    rec = read_motion(imu_path)
    imu = motion_imu(rec, ["LEFTTHIGH"])  # a tracked point named as a sensor is
    ref = next(o for o in read_opal(h5).values() if o.label == "Right Thigh")
    np.testing.assert_allclose(imu["LEFTTHIGH"].gyro_rad_s, ref.gyro_rad_s, rtol=1e-12)
    np.testing.assert_allclose(imu["LEFTTHIGH"].acc_m_s2, ref.acc_m_s2, rtol=1e-12)
    md = motion_markers(read_motion(opt_path))
    np.testing.assert_allclose(md.points_mm, read_c3d(c3d).points_mm, rtol=1e-12)
    assert system_offset_s(rec, read_motion(opt_path)) == pytest.approx(-3.25, abs=1e-9)


def _broken_copy(noraxon, tmp_path):
    root = tmp_path / "ds"
    shutil.copytree(noraxon[0], root)
    motion = root / "sub-01" / "ses-lab" / "motion"
    return root, motion, "sub-01_ses-lab_task-TUG_tracksys-noraxon_run-1"


def test_a_column_count_that_differs_from_the_channels_is_one_line(noraxon, tmp_path, capsys):
    root, motion, stem = _broken_copy(noraxon, tmp_path)
    ch = motion / f"{stem}_channels.tsv"
    ch.write_text("".join(ch.read_text().splitlines(keepends=True)[:-1]))
    s, err = _angle(["--motion", str(motion / f"{stem}_motion.tsv"), "--thigh", "leftThigh",
                     "--shank", "leftShank", "--out", str(tmp_path / "o.csv")], capsys)  # fmt: skip
    assert s == 2 and err.count("\n") == 1
    assert f"{stem}_motion.tsv:columns:" in err and "26 columns" in err and "25 channels" in err


def test_a_missing_sampling_frequency_is_one_line(noraxon, tmp_path, capsys):
    root, motion, stem = _broken_copy(noraxon, tmp_path)
    js = motion / f"{stem}_motion.json"
    meta = json.loads(js.read_text())
    del meta["SamplingFrequency"]
    js.write_text(json.dumps(meta))
    s, err = _angle(["--motion", str(motion / f"{stem}_motion.tsv"), "--thigh", "leftThigh",
                     "--shank", "leftShank", "--out", str(tmp_path / "o.csv")], capsys)  # fmt: skip
    assert s == 2 and err.count("\n") == 1
    assert f"{stem}_motion.json:SamplingFrequency: missing" in err


def test_a_tracked_point_that_is_not_there_is_one_line(noraxon, tmp_path, capsys):
    _, imu, _ = noraxon
    s, err = _angle(["--motion", str(imu), "--thigh", "rightThigh", "--shank", "leftShank",
                     "--out", str(tmp_path / "o.csv")], capsys)  # fmt: skip
    assert s == 2 and err.count("\n") == 1
    assert "_channels.tsv:tracked_point:rightThigh: sensor not found" in err
    assert "leftThigh" in err and "leftShank" in err


def test_bad_channels_are_read_as_absent(noraxon, tmp_path):
    root, motion, stem = _broken_copy(noraxon, tmp_path)
    ch = pd.read_csv(motion / f"{stem}_channels.tsv", sep="\t", dtype=str)
    ch["status"] = np.where(ch["name"] == "leftThigh_MAGN_y", "bad", "good")
    ch.to_csv(motion / f"{stem}_channels.tsv", sep="\t", index=False)
    with pytest.warns(ReadWarning, match="status bad: channel"):
        rec = read_motion(motion / f"{stem}_motion.tsv")
    assert np.isnan(rec.data[:, ch.index[ch["status"] == "bad"][0]]).all()
    with pytest.warns(ReadWarning, match="MAGN has a bad channel"):
        imu = motion_imu(rec, ["leftThigh", "leftShank"])
    assert imu["leftThigh"].mag_ut is None and imu["leftShank"].mag_ut is not None
    assert any("bad" in n for n in imu.notes)


def test_cohort_export_and_derivative_pass_the_validator(trial, tmp_path, capsys):
    manifest, c3d, h5 = trial
    out = tmp_path / "bids"
    r = subprocess.run(
        [sys.executable, "-m", "analysis.cohort.bids_export", "--manifest", str(manifest),
         "--out", str(out), "--params", "params/cohort.yaml"],
        capture_output=True, text=True, check=False, cwd=Path(__file__).parents[2],
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert _validate(out) == []
    ev = pd.read_csv(
        out / "sub-Y9" / "motion" / "sub-Y9_task-TUG_tracksys-optical_run-06_events.tsv", sep="\t"
    )
    assert {"rise", "walk", "turn", "sit"} <= set(ev["trial_type"])
    # acq_time pairing of a trigger subject: the trigger's clock offset, within its 1 ms step
    log = pd.read_csv(manifest.parent / "synthetic" / "generator_log.csv", comment="#")
    row = log[(log["subject"] == "Y9") & (log["trial"] == 6)].iloc[0]
    truth_s = (float(row["imu_time_at_vicon_start_us"]) - float(row["imu_first_time_us"])) / 1e6
    motion = out / "sub-Y9" / "motion"
    imu = read_motion(motion / "sub-Y9_task-TUG_tracksys-imu_run-06_motion.tsv")
    opt = read_motion(motion / "sub-Y9_task-TUG_tracksys-optical_run-06_motion.tsv")
    assert system_offset_s(opt, imu) == pytest.approx(truth_s, abs=1.5e-3)
    # the export carries the Opal file's samples exactly, and the angle with them
    deriv = tmp_path / "deriv"
    args = ["--bids", str(out), "--subject", "Y9", "--task", "TUG", "--run", "06",
            "--thigh", "Right Thigh", "--shank", "Right Shank"]  # fmt: skip
    s, err = _angle([*args, "--out", str(tmp_path / "a.csv"), "--out-bids", str(deriv)], capsys)
    assert s == 0, err
    s, err = _angle(["--imu", str(h5), "--thigh", "Right Thigh", "--shank", "Right Shank",
                     "--out", str(tmp_path / "b.csv")], capsys)  # fmt: skip
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert _validate(deriv) == []
    desc = json.loads((deriv / "dataset_description.json").read_text())
    assert desc["DatasetType"] == "derivative" and desc["GeneratedBy"][0]["Version"]
    (jnt,) = (deriv / "sub-Y9" / "motion").glob("*_motion.tsv")
    ch = pd.read_csv(jnt.with_name(jnt.name.replace("_motion.tsv", "_channels.tsv")), sep="\t")
    assert list(ch["type"]) == ["LATENCY", "JNTANG"] and ch["units"].iat[1] == "deg"
    meta = json.loads(jnt.with_suffix(".json").read_text())
    assert meta["KneeFlexionMethod"]["axis_A"] and meta["SamplingFrequency"] == 128.0
    vals = pd.read_csv(jnt, sep="\t", header=None, na_values="n/a")
    csv = pd.read_csv(tmp_path / "a.csv")
    np.testing.assert_allclose(vals[1], csv["flexion_deg"], atol=5e-7, equal_nan=True)


@pytest.mark.opensim
def test_opensim_reads_the_mot_and_its_values_are_the_csvs(trial, tmp_path, capsys):
    opensim = pytest.importorskip("opensim")
    _, _, h5 = trial
    args = ["--imu", str(h5), "--thigh", "Right Thigh", "--shank", "Right Shank"]
    assert _angle([*args, "--out", str(tmp_path / "k.csv")], capsys)[0] == 0
    s, err = _angle([*args, "--out", str(tmp_path / "k.mot")], capsys)
    assert s == 0, err
    table = opensim.TimeSeriesTable(str(tmp_path / "k.mot"))
    assert list(table.getColumnLabels()) == ["knee_angle_r"]
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    t = np.array([table.getIndependentColumn()[i] for i in range(table.getNumRows())])
    col = table.getDependentColumn("knee_angle_r")
    v = np.array([col[i] for i in range(col.size())])
    csv = pd.read_csv(tmp_path / "k.csv")
    np.testing.assert_array_equal(t, csv["time_s"].to_numpy())
    np.testing.assert_array_equal(v, csv["flexion_deg"].to_numpy())
    assert json.loads((tmp_path / "k.json").read_text())["outputs"]["columns"][1] == "knee_angle_r"


def test_read_imu_and_read_markers_take_a_motion_tsv(noraxon):
    """The one way in of each record reads BIDS-Motion too (io/imu.py, io/markers.py)."""
    _, imu_path, opt_path = noraxon
    assert detect_imu_format(imu_path) == "bids-motion"
    got = read_imu(imu_path, ["leftThigh", "leftShank"])
    ref = motion_imu(read_motion(imu_path), ["leftThigh", "leftShank"])
    assert got.format == "bids-motion" and got.names == ["leftThigh", "leftShank"]
    for name in got.names:
        for sig in ("time_s", "quat_wxyz", "gyro_rad_s", "acc_m_s2", "mag_ut"):
            np.testing.assert_array_equal(getattr(got[name], sig), getattr(ref[name], sig))
    md = read_markers(opt_path)
    np.testing.assert_array_equal(md.points_mm, motion_markers(read_motion(opt_path)).points_mm)
    with pytest.raises(InputError, match="tracked_point:RightThigh: sensor not found"):
        read_imu(imu_path, ["RightThigh"])


def test_a_bids_study_needs_the_instrumented_side(noraxon, tmp_path, capsys):
    root, _, _ = noraxon
    status = bids_study_main(["--root", str(root), "--out", str(tmp_path / "study")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1
    assert "participants.tsv:side: sub-01: R or L required" in err


def test_a_bids_study_lists_the_sessions_recordings(noraxon, tmp_path):
    root = tmp_path / "ds"
    shutil.copytree(noraxon[0], root)
    (root / "participants.tsv").write_text("participant_id\tage\tside\nsub-01\t30\tL\n")
    out = tmp_path / "study"
    s = study_from_bids(root, out, static_task=None, thigh="leftThigh", shank="leftShank")
    assert s == {"subjects": 1, "trials": 1, "manifest": str(out / "data-manifest.csv")}
    man = read_manifest(out / "data-manifest.csv")
    kinds = dict(zip(man["kind"], man["path"], strict=True))
    assert kinds["markers_c3d"].endswith("tracksys-qualisys_run-1_motion.tsv")
    assert kinds["imu"].endswith("tracksys-noraxon_run-1_motion.tsv")
    assert set(man["trial"].dropna()) == {1}
    p = load_subject_params(out / "params" / "01.yaml")
    assert (p["trials"], p["side"], p["sync"], p["imu_thigh_label"]) == (
        [1],
        "L",
        "acq_time",
        "leftThigh",
    )
    assert p["thigh_triad"] == ["LTH1", "LTH2", "LTH3"]


def test_a_bids_study_given_by_relative_paths_finds_its_files(noraxon, tmp_path, monkeypatch):
    # make all STUDY=build/bids/cohort: the Makefile passes the dataset and the study folder
    # relative to the working directory; every manifest row must resolve to an existing file
    shutil.copytree(noraxon[0], tmp_path / "ds")
    (tmp_path / "ds" / "participants.tsv").write_text("participant_id\tage\tside\nsub-01\t30\tL\n")
    monkeypatch.chdir(tmp_path)
    study_from_bids(Path("ds"), Path("ds/derivatives/knee-pca"), static_task=None,
                    thigh="leftThigh", shank="leftShank")  # fmt: skip
    man = read_manifest(tmp_path / "ds" / "derivatives" / "knee-pca" / "data-manifest.csv")
    missing = [p for p in man["path"] if not resolve_path(man, p).is_file()]
    assert not missing and "subjects" in set(man["kind"])


def test_a_bids_study_ingests_as_the_native_files(trial, tmp_path):
    """The cohort's export read as a study: the ingest pairs a trigger subject's two systems by
    acq_time (the trigger's lag) and the samples are the native files' (manifest kinds
    markers_c3d / imu, the one reading path)."""
    manifest, _, _ = trial
    out = tmp_path / "bids"
    export_cohort(manifest, out, None)
    part = pd.read_csv(out / "participants.tsv", sep="\t", dtype=str)
    assert part.loc[part["participant_id"] == "sub-Y9", "sync"].item() == "acq_time"
    study_from_bids(out, out / "derivatives" / "knee-pca")
    bids_man = read_manifest(out / "derivatives" / "knee-pca" / "data-manifest.csv")
    p = load_subject_params(out / "derivatives" / "knee-pca" / "params" / "Y9.yaml")
    keys = ("side", "sync", "imu_thigh_label", "imu_shank_label", "thigh_triad", "shank_triad")
    bids = ingest_trial(bids_man, "Y9", 6, {k: p[k] for k in keys})
    native = ingest_trial(read_manifest(manifest), "Y9", 6, {**{k: p[k] for k in keys},
                                                             "sync": "trigger"})  # fmt: skip
    assert (native.sync_method, bids.sync_method) == ("trigger", "acq_time")
    assert native.included and bids.included and native.start_s == bids.start_s
    np.testing.assert_array_equal(native.markers_mm, bids.markers_mm)
    for seg in ("thigh", "shank"):
        a, b = native.imu[seg], bids.imu[seg]
        np.testing.assert_allclose(a["time_s"], b["time_s"], rtol=0, atol=1e-6)
        np.testing.assert_allclose(a["quat_wxyz"], b["quat_wxyz"], rtol=0, atol=1e-15)  # renormed
        for sig in ("gyro_rad_s", "acc_m_s2", "mag_ut"):
            np.testing.assert_array_equal(a[sig], b[sig])
