"""The factorial engine: resumable, identical results whatever runs it, a lost worker costs
nothing (analysis/factorial/engine.py). A 4-cell design, one orientation source."""

from __future__ import annotations

import os
import signal
import threading
from dataclasses import replace

import pandas as pd
import pytest

from analysis.factorial.__main__ import load_cohort
from analysis.factorial.design import load_design
from analysis.factorial.engine import finished_cells, read_dataset, run_design
from analysis.hold import HOLD_ENV, held, release, wait_for, wait_held
from analysis.layout import ROOT

COHORT, WORLD = load_cohort(ROOT / "params" / "cohort.yaml")
DESIGN = replace(load_design(ROOT / "params" / "factorial.yaml", "tiny"), orientations=("onboard",))
DESIGN = replace(DESIGN, blocks=(("tiny", (("mag_scale", (0.0, 2.0)),)),))  # 2 x 2 replicates


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    s = run_design(DESIGN, out, COHORT, WORLD, jobs=0, progress=False)
    assert s["n_computed"] == s["n_cells"] == 4
    return out, read_dataset(out)


def test_interrupted_run_resumes_to_identical_bytes(serial, tmp_path):
    out_a, table_a = serial
    s1 = run_design(DESIGN, tmp_path, COHORT, WORLD, jobs=0, progress=False, max_cells=1)
    assert s1["n_computed"] == 1 and finished_cells(tmp_path) == {0}
    # a half-written file of an interrupted write is not a finished cell
    (tmp_path / "cells" / "block=tiny" / ".cell-000001.tmp999").write_bytes(b"partial")
    s2 = run_design(DESIGN, tmp_path, COHORT, WORLD, jobs=0, progress=False)
    assert s2["n_done_before"] == 1 and s2["n_computed"] == 3
    pd.testing.assert_frame_equal(read_dataset(tmp_path), table_a)
    for p in sorted((out_a / "cells").rglob("cell-*.parquet")):
        assert (tmp_path / p.relative_to(out_a)).read_bytes() == p.read_bytes(), p.name
    # a second run does nothing new
    assert run_design(DESIGN, tmp_path, COHORT, WORLD, jobs=0, progress=False)["n_computed"] == 0


def test_changed_parameters_recompute_every_cell(serial, tmp_path):
    run_design(DESIGN, tmp_path, COHORT, WORLD, jobs=0, progress=False, max_cells=2)
    other = {**COHORT, "imu": {**COHORT["imu"], "filter_warmup_s": 30.0}}
    s = run_design(DESIGN, tmp_path, other, WORLD, jobs=0, progress=False, max_cells=1)
    assert s["n_done_before"] == 0 and finished_cells(tmp_path) == {0}


def test_rows_are_complete_summaries(serial):
    _, t = serial
    assert sorted(t.cell_index.unique()) == [0, 1, 2, 3]
    assert (t.groupby("cell_index").size() == 2).all()  # simIMU + IMU:onboard
    assert list(t.estimator[:2]) == ["simIMU", "IMU"] and t.error.eq("").all()
    imu = t[t.estimator == "IMU"]
    calm = imu[imu.mag_scale == 0.0].rel_heading_rms_deg.mean()
    assert calm < imu[imu.mag_scale == 2.0].rel_heading_rms_deg.mean()
    assert t.rmse0_deg.between(0.1, 15).all() and t.sign_correct.all()


def test_lost_worker_every_cell_once_same_numbers(serial, tmp_path, monkeypatch):
    """Two LocalCluster workers, each holding a cell (:mod:`analysis.hold`); one cell is let go
    and finishes, then the worker still holding its cell is killed (SIGKILL): Dask reruns that
    cell elsewhere, the dataset has every cell exactly once, equal to serial. The kill lands
    after exactly one finished cell and inside a running cell, however fast the machine."""
    _, table_a = serial
    hold = tmp_path / "hold"
    monkeypatch.setenv(HOLD_ENV, str(hold))  # the workers inherit it; this process runs no cell
    out = tmp_path / "out"
    killed = {}

    def killer():
        try:
            both = wait_held(hold, lambda h: len(set(h.values())) == 2, "two workers in a cell")
            first, victim = sorted(both.items())  # (point, pid) each
            release(hold, "cell", first[0].removeprefix("cell-"))
            killed["cells_done"] = len(wait_for(lambda: finished_cells(out), "a finished cell"))
            assert held(hold).get(victim[0]) == victim[1]  # still in its cell
            os.kill(victim[1], signal.SIGKILL)
            killed["in_flight"] = victim[0]
        finally:
            release(hold)  # everything else runs free (also when the test failed above)

    th = threading.Thread(target=killer, daemon=True)
    th.start()
    s = run_design(DESIGN, out, COHORT, WORLD, jobs=2, progress=False)
    th.join(timeout=60)
    assert killed.get("in_flight") and killed["cells_done"] == 1, killed
    assert s["n_computed"] == 4 and s["workers"] == 2
    t = read_dataset(out)
    assert not t.duplicated(["cell_index", "estimator", "orientation"]).any()
    pd.testing.assert_frame_equal(t, table_a)


def test_the_code_fingerprint_covers_the_sub_packages():
    """An edit anywhere in core/ (its sub-packages included) changes the fingerprint that
    keeps a cached factorial dataset from mixing two versions of the method."""
    from analysis.factorial.engine import PACKAGE_DIR, source_files

    files = set(source_files())
    for rel in ("core/axis/pca.py", "core/motion/classify.py", "core/datum/resolve.py"):
        assert PACKAGE_DIR / rel in files
