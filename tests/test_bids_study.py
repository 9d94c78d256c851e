"""``make all STUDY=<BIDS root>`` gives the Table 1 of the same recordings read from their own files.

A tiny cohort (Y1, an xcorr subject, and Y9, a trigger subject; trials 6 and 7 and the static
trials) is run twice through the whole chain: as a study of its native files (C3D, Opal HDF5;
``data-manifest.csv`` and the cohort's parameters files) and as the BIDS-Motion dataset
``analysis.cohort.bids_export`` writes of it, whose manifest and parameters the Makefile
generates (analysis/io/bids_study.py). Table 1 must be the same, the BIDS study's outputs must
be inside ``derivatives/knee-pca``, and its ingest must pair Y9's systems by ``acq_time``.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pandas as pd
import pytest
import yaml

from analysis.cohort.bids_export import export_cohort
from analysis.io.manifest import build_manifest, read_manifest, resolve_path, write_manifest
from analysis.layout import PARAMS_DIR, ROOT

pytestmark = pytest.mark.smoke

SUBJECTS = ("Y1", "Y9")
TRIALS = [6, 7]


def _make_all(study: Path) -> None:
    r = subprocess.run(
        ["make", "--no-print-directory", "all", f"STUDY={study}", "JOBS=1"],
        cwd=ROOT, env={**os.environ, "MAKEFLAGS": ""}, capture_output=True, text=True,
        timeout=3600,
    )  # fmt: skip
    assert r.returncode == 0, (
        f"make all STUDY={study} failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}"
    )


@pytest.fixture(scope="module")
def studies(synthetic_cohort, tmp_path_factory):
    """(native study folder, BIDS root), both run through make all."""
    man = read_manifest(synthetic_cohort(SUBJECTS, TRIALS))
    native = tmp_path_factory.mktemp("native")
    rows = [
        {"path": resolve_path(man, r.path), "kind": r.kind, "subject": r.subject,
         "trial": None if pd.isna(r.trial) else int(r.trial),
         "rate_hz": None if pd.isna(r.rate_hz) else r.rate_hz, "provenance": r.provenance}
        for r in man.itertuples(index=False)
    ]  # fmt: skip
    write_manifest(build_manifest(rows, native), native / "data-manifest.csv")
    (native / "params").mkdir()
    for s in SUBJECTS:
        p = yaml.safe_load((PARAMS_DIR / "subjects" / f"{s}.yaml").read_text())
        p["trials"] = TRIALS
        (native / "params" / f"{s}.yaml").write_text(yaml.safe_dump(p, sort_keys=False))
    bids = tmp_path_factory.mktemp("bids") / "cohort"
    export_cohort(man.attrs["manifest"], bids, None)  # (the TUG phase events are not read)
    _make_all(native)
    _make_all(bids)
    return native, bids


def test_table1_of_the_bids_study_is_the_native_one(studies):
    native, bids = studies
    out = bids / "derivatives" / "knee-pca"
    a = pd.read_csv(native / "tables" / "table1.csv", dtype={"Subject": str})
    b = pd.read_csv(out / "tables" / "table1.csv", dtype={"Subject": str})
    assert set(a["Subject"]) == {*SUBJECTS, "Total"}
    pd.testing.assert_frame_equal(a, b)
    assert (out / "build" / "nb" / "index.html").is_file() and not (bids / "build").exists()


def test_the_bids_study_pairs_the_trigger_subject_by_acq_time(studies):
    native, bids = studies
    for s, method in (("Y1", "xcorr"), ("Y9", "acq_time")):
        inv = pd.read_csv(
            bids / "derivatives" / "knee-pca" / "build" / "results" / "ingest" / f"{s}.csv"
        )
        ref = pd.read_csv(native / "build" / "results" / "ingest" / f"{s}.csv")
        assert set(inv["sync_method"]) == {method}
        assert set(inv["imu_format"]) == {"bids-motion"}
        assert list(inv["included"]) == list(ref["included"])
        # the lag is on each study's IMU clock: the Opal epoch vs the BIDS file's first sample
        check = (inv["sync_check_s"] - ref["sync_check_s"]).abs().dropna()
        assert (check < 1e-6).all()
