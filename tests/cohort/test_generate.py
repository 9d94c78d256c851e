"""Tests of the cohort orchestration: files, clocks, trigger, faults, determinism, CLI errors.

Runs small subsets of the real generator (world + instruments) into temporary folders.
"""

from __future__ import annotations

import csv
import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from analysis.cohort import generate as gen
from analysis.layout import ROOT

PARAMS = ROOT / "params" / "cohort.yaml"


def _params(**over):
    p = gen.load_params(PARAMS)
    p.update(over)
    return p


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _log(out: Path) -> list[dict]:
    with open(out / "generator_log.csv") as f:
        first = f.readline()
        assert "generator truth, not read by the pipeline" in first
        return list(csv.DictReader(f))


def _run(tmp: Path, name: str, subjects, trials, params=None, static=True):
    out = tmp / name / "synthetic"
    man = tmp / name / "data-manifest.csv"
    gen.generate_cohort(
        params or _params(),
        out,
        man,
        subjects,
        trials,
        run=gen.GenerateRun(jobs=1, progress=False, root=ROOT, static=static),
    )
    return out, man


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cohort")
    return _run(tmp, "a", ["Y2", "Y9"], [6, 7])


def test_files_and_manifest(smoke):
    out, man = smoke
    from analysis.io.c3d import read_c3d
    from analysis.io.manifest import read_manifest, verify_manifest
    from analysis.io.opal import read_opal

    for s in ("Y2", "Y9"):
        assert (out / s / f"{s}_static.c3d").is_file()
        for t in (6, 7):
            assert (out / s / f"{s}_TUG{t:02d}.c3d").is_file()
            assert (out / s / f"{s}_TUG{t:02d}_truth.mot").is_file()
    md = read_c3d(out / "Y9" / "Y9_TUG06.c3d")
    assert md.rate_hz == 100.0 and "HEAD" in md.labels and "Trigger" in md.analog
    assert md.analog_rate_hz == 1000.0
    assert 0.3 < np.nanstd(np.diff(md.points_mm[:, md.labels.index("HEAD"), 2])) < 50
    op = read_opal(out / "Y9" / "Y9_TUG06_opal.h5")
    assert set(op) == {"Right Thigh", "Right Shank"}
    assert op["Right Thigh"].rate_hz == 128.0 and op["Right Thigh"].quat_wxyz.shape[1] == 4
    from analysis.io.mot import read_mot

    tab, hdr = read_mot(out / "Y9" / "Y9_TUG06_truth.mot")
    assert list(tab.columns) == ["time", "knee_flexion", "knee_adduction", "knee_rotation"]
    assert hdr.in_degrees is True
    assert "generator truth" in (out / "Y9" / "Y9_TUG06_truth.mot").read_text()
    assert len(tab) == md.points_mm.shape[0]
    np.testing.assert_allclose(tab["time"].to_numpy(), np.arange(len(tab)) / 100.0, atol=1e-8)
    assert 40 < tab["knee_flexion"].max() < 140 and abs(np.percentile(tab["knee_flexion"], 5)) < 25
    m = read_manifest(man)
    kinds = set(m["kind"].astype(str))
    assert {"subjects", "static_c3d", "markers_c3d", "truth_mot"} <= kinds
    assert all(str(p).startswith("synthetic/") for p in m["path"])
    assert m["provenance"].astype(str).str.startswith("generator analysis.cohort").all()
    verify_manifest(m)
    subj = list(csv.DictReader(open(out / "subjects.csv")))
    assert [r["subject"] for r in subj] == ["Y2", "Y9"]
    assert [r["sync"] for r in subj] == ["xcorr", "trigger"]


def test_trigger_alignment_exact(smoke):
    out, _ = smoke
    import h5py

    from analysis.io.c3d import read_c3d

    rows = {(r["subject"], int(r["trial"])): r for r in _log(out)}
    for s, sync in (("Y9", "trigger"), ("Y2", "xcorr")):
        md = read_c3d(out / s / f"{s}_TUG06.c3d")
        trig = md.analog["Trigger"]
        r = rows[(s, 6)]
        if sync == "xcorr":
            assert not np.any(trig)
            continue
        i = int(np.argmax(trig > 2.5))
        t_c3d = i / md.analog_rate_hz
        assert t_c3d == pytest.approx(float(r["trigger_s"]), abs=1e-9)
        with h5py.File(out / s / f"{s}_TUG06_opal.h5") as f:
            ann = f["Annotations"][()]
        texts = [
            a["Annotation"].decode().strip("\x00")
            if isinstance(a["Annotation"], bytes)
            else str(a["Annotation"])
            for a in ann
        ]
        k = texts.index("Trigger")
        t_us = int(ann[k]["Time"])
        # physical instant of the annotation from the true clock model
        scale = 1 + float(r["drift_ppm"]) * 1e-6
        t_phys = (t_us - int(r["imu_first_time_us"])) / 1e6 / scale - float(r["lead_s"])
        assert t_phys == pytest.approx(t_c3d, abs=1e-6)
        # the IMU starts 1-4 s before the Vicon and ends after it
        assert 1.0 <= float(r["lead_s"]) <= 4.0
        with h5py.File(out / s / f"{s}_TUG06_opal.h5") as f:
            tt = f["Sensors"][list(f["Sensors"])[0]]["Time"][()].astype(np.int64)
        t0_phys = (tt[0] - int(r["imu_first_time_us"])) / 1e6 / scale - float(r["lead_s"])
        t1_phys = (tt[-1] - int(r["imu_first_time_us"])) / 1e6 / scale - float(r["lead_s"])
        assert t0_phys == pytest.approx(-float(r["lead_s"]), abs=1e-6)
        assert t1_phys > float(r["vicon_duration_s"]) + 0.4
        # the true offset in the log is the IMU clock reading at Vicon t = 0
        assert float(r["imu_time_at_vicon_start_us"]) == pytest.approx(
            int(r["imu_first_time_us"]) + float(r["lead_s"]) * scale * 1e6, abs=1.0
        )


def test_opal_content_physical(smoke):
    out, _ = smoke
    from analysis.io.opal import read_opal

    op = read_opal(out / "Y2" / "Y2_TUG07_opal.h5")
    for d in op.values():
        assert abs(np.median(np.linalg.norm(d.acc_m_s2, axis=1)) - 9.81) < 0.5
        assert 20 < np.median(np.linalg.norm(d.mag_ut, axis=1)) < 90
        assert np.allclose(np.linalg.norm(d.quat_wxyz, axis=1), 1.0)
        dt = np.diff(d.time_us.astype(np.int64))
        assert np.all((dt >= 7812) & (dt <= 7813))


def test_determinism_and_subset_equals_larger_run(smoke, tmp_path):
    out_a, man_a = smoke
    out_b, man_b = _run(tmp_path, "a", ["Y2", "Y9"], [6, 7])
    names = sorted(p.relative_to(out_a) for p in out_a.rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(out_b) for p in out_b.rglob("*") if p.is_file())
    for n in names:
        assert _sha(out_a / n) == _sha(out_b / n), n
    assert _sha(man_a) == _sha(man_b)
    out_c, _ = _run(tmp_path, "c", ["Y9"], [7])
    for n in (
        "Y9/Y9_TUG07.c3d",
        "Y9/Y9_TUG07_opal.h5",
        "Y9/Y9_TUG07_truth.mot",
        "Y9/Y9_static.c3d",
    ):
        assert _sha(out_a / n) == _sha(out_c / n), n


def test_faults_counts_and_effects(tmp_path):
    p = _params()
    table = gen.fault_table(p)
    cats = [d["category"] for d in table.values()]
    assert cats.count("missing") == 4 and cats.count("diverge") == 3
    assert all(6 <= t <= 15 for (_, t) in table)
    # same draw whatever the seed of a subset run sees; a different seed moves them
    assert list(gen.fault_table(_params())) == list(table)
    assert list(gen.fault_table(_params(seed=p["seed"] + 1))) != list(table)
    by_kind = {d["kind"]: k for k, d in table.items()}
    for kind, (s, t) in sorted(by_kind.items()):
        out, man = _run(tmp_path, kind, [s], [t], static=False)
        h5 = out / s / f"{s}_TUG{t:02d}_opal.h5"
        row = [r for r in _log(out) if int(r["trial"]) == t][0]
        assert row["fault_kind"] == kind
        if kind == "file_absent":
            assert not h5.exists()
            assert "imu_h5" not in man.read_text()
            continue
        import h5py

        with h5py.File(h5) as f:
            ids = list(f["Sensors"])
            times = [f["Sensors"][i]["Time"][()].astype(np.int64) for i in ids]
        vicon_end_us = (
            float(row["imu_time_at_vicon_start_us"]) + float(row["vicon_duration_s"]) * 1e6
        )
        if kind == "sensor_missing":
            assert len(ids) == 1
        elif kind == "stops_mid_trial":
            assert all(tt[-1] < vicon_end_us - 1e6 for tt in times)
        elif kind == "dropout":
            assert all(np.diff(tt).max() > 1.4e6 for tt in times)
        else:  # diverging onboard orientation, from the filter itself
            err = max(
                float(row["onboard_err_thigh_p95_deg"]), float(row["onboard_err_shank_p95_deg"])
            )
            assert err > 30.0, (kind, err)
    # normal trials keep a moderate onboard error
    rows = _log(_run(tmp_path, "normal", ["Y2"], [6, 7], static=False)[0])
    ok = [
        float(r["onboard_err_shank_p95_deg"])
        for r in rows
        if r["kind"] == "tug" and not r["fault_kind"]
    ]
    assert ok and max(ok) < 15.0


def _cli(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "analysis.cohort", *args], cwd=cwd, capture_output=True, text=True
    )


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda d: d["imu"].update(bogus=1), "imu.bogus"),
        (lambda d: d["vicon"].update(rate_hz="fast"), "vicon.rate_hz"),
        (lambda d: d.update(seed=1.5), "seed"),
        (lambda d: d["faults"].pop("n_missing"), "faults.n_missing"),
        (lambda d: d["magfield"]["dipoles"].append({"pos_m": [0, 0]}), "magfield.dipoles"),
    ],
)
def test_bad_params_exit_2_one_line(tmp_path, capsys, edit, where):
    from analysis.cohort.__main__ import main

    d = yaml.safe_load(PARAMS.read_text())
    edit(d)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(d))
    args = [
        "--params",
        str(bad),
        "--out",
        str(tmp_path / "o"),
        "--manifest",
        str(tmp_path / "m.csv"),
    ]
    assert main([*args, "--no-progress"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and where in lines[0]
    assert not (tmp_path / "m.csv").exists()


def test_cli_bad_input_exit_2(tmp_path):
    """The real command line (a subprocess): one line on stderr, exit status 2."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(PARAMS.read_text() + "\nunknown_knob: 3\n")
    r = _cli("--params", str(bad), "--no-progress")
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {bad}:unknown_knob: unknown key"
    r = _cli(
        "--subjects",
        "Y99",
        "--out",
        str(tmp_path / "o"),
        "--manifest",
        str(tmp_path / "m.csv"),
        "--no-progress",
    )
    assert r.returncode == 2 and r.stderr.strip().startswith("error: --subjects")


def _slow_task(args):
    import time

    time.sleep(0.15)
    return {"log": {}, "files": []}


@pytest.mark.parametrize("terminal", [False, True])
def test_progress_bar_into_a_log_is_two_lines_not_one_per_trial(monkeypatch, capsys, terminal):
    """The cohort's bar is analysis.progress.progress_bar: into a log (stderr not a terminal)
    it writes its first and its last state, not one carriage-return update per trial (eight
    trials of 0.15 s, well under the minute between two updates); on a terminal it is live."""
    monkeypatch.setattr(gen, "_run_task", _slow_task)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: terminal)
    gen._map([None] * 8, jobs=1, progress=True)
    states = [s for s in capsys.readouterr().err.split("\r") if s.strip()]
    assert "0/8" in states[0] and "8/8" in states[-1]
    if terminal:
        assert len(states) >= 8, states
    else:
        assert len(states) == 2, states
