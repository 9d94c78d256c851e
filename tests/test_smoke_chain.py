"""Smoke run of the whole notebook chain on a tiny synthetic cohort (2 subjects, 2 trials).

Runs the real Makefile (papermill, the .venv kernel, OpenSim IK, every stage) into a
temporary build folder, so the committed figures/ and tables/ are never touched. Checks that
every published output is produced, that Table 1 has finite numbers, and that a second run
does no work (make -q).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import nbformat
import pandas as pd
import pytest

from analysis import layout
from analysis.layout import ROOT
from analysis.notebook import count_images
from analysis.report import verify

pytestmark = pytest.mark.smoke


@pytest.fixture(scope="module")
def tiny_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    make_vars = [
        f"BUILD={out / 'build'}",
        f"FIGURES={out / 'figures'}",
        f"TABLES={out / 'tables'}",
        f"RENDERED={out / 'rendered'}",
        f"MANIFEST={out / 'data-manifest.csv'}",
        "GENERATE=1",
        "SUBJECTS=Y1 Y2",
        "TRIALS=6 7",
        "COHORT_ARGS=--subjects Y1,Y2 --trials 6,7",
        "FIG2_SUBJECT=Y2",
        "FIG2_TRIAL=6",
        "FIG4_SUBJECT=Y1",
        "FIG5_SUBJECTS=Y1 Y2",
    ]
    env = {**os.environ, "MAKEFLAGS": ""}
    r = subprocess.run(
        ["make", "--no-print-directory", "all", *make_vars],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    if r.returncode != 0:
        pytest.fail(f"make all (tiny cohort) failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    return out, make_vars, env


def test_every_published_output_exists(tiny_build):
    out, _, _ = tiny_build
    for name in (
        "fig2_knee_angle",
        "fig4_circumferential",
        "fig5a_bland_altman",
        "fig5b_bland_altman",
        "fig5c_bland_altman",
        "fig6_mixed_model",
        "example_hinge",
    ):
        for ext in ("png", "pdf"):
            f = out / "figures" / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    for name in ("table1", "table2", "bland_altman", "paper_vs_reproduction", "ik_marker_errors"):
        assert (out / "tables" / f"{name}.csv").is_file(), name
    for stage in ("01_ingest", "02_simimu", "03_pca", "04_seel", "05_circumferential"):
        for s in ("Y1", "Y2"):
            assert (out / "build" / "nb" / stage / f"{s}.html").is_file()


#: code that draws a figure in a stage notebook
DRAWING = ("plt.", "figures.figure", "save_figure", "plot_bland_altman")


def test_every_notebook_that_draws_carries_its_figures(tiny_build):
    """Executed notebooks (and their HTML) show their plots, not a list of saved file paths."""
    out, _, _ = tiny_build
    nb_dir = out / "build" / "nb"
    checked = 0
    for src in sorted((ROOT / "notebooks").glob("*.ipynb")):
        code = "\n".join(c.source for c in nbformat.read(src, 4).cells if c.cell_type == "code")
        if not any(k in code for k in DRAWING):
            continue
        runs = sorted((nb_dir / src.stem).glob("*.ipynb")) or [nb_dir / f"{src.stem}.ipynb"]
        for run in (r for r in runs if r.exists()):  # stages outside make all (make methods)
            assert count_images(nbformat.read(run, 4)) >= 1, f"{run} has no image"
            assert "<img" in run.with_suffix(".html").read_text(encoding="utf-8"), run
            checked += 1
    assert checked >= 10
    index = (nb_dir / "index.html").read_text(encoding="utf-8")
    assert "03_pca/Y1.html" in index and "paper_vs_reproduction" in index
    rendered = sorted(p.name for p in (out / "rendered").glob("*.ipynb"))
    assert "07_bland_altman.ipynb" in rendered and "03_pca_Y2.ipynb" in rendered, rendered


def test_table1_has_finite_rmse(tiny_build):
    out, _, _ = tiny_build
    t1 = pd.read_csv(out / "tables" / "table1.csv", dtype={"Subject": str})
    assert list(t1["Subject"]) == ["Y1", "Y2", "Total"]
    sim = t1["RMSE0 (simIMU)"]
    assert sim.notna().all() and (sim > 0).all() and (sim < 20).all()


def test_second_run_does_nothing(tiny_build):
    _, make_vars, env = tiny_build
    r = subprocess.run(
        ["make", "-q", "_all", *make_vars], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, f"make -q reports out-of-date targets:\n{r.stdout}\n{r.stderr}"


def _outputs(out: Path) -> dict[str, int]:
    """mtime of every file the chain made, except make's own bookkeeping (build/make/)."""
    return {
        str(p): p.stat().st_mtime_ns
        for p in sorted(out.rglob("*"))
        if p.is_file() and "make" not in p.relative_to(out).parts[:2]
    }


def test_no_op_make_all_touches_nothing(tiny_build):
    out, make_vars, env = tiny_build
    before = _outputs(out)
    r = subprocess.run(
        ["make", "--no-print-directory", "all", *make_vars],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    after = _outputs(out)
    assert {k for k in after if after[k] != before.get(k)} == set(), r.stdout


def _question(make_vars, env, changed: str, target: Path) -> int:
    """make -q: 1 when ``target`` would be remade if ``changed`` were edited (-W), else 0."""
    deps_mk = (
        next(v.split("=", 1)[1] for v in make_vars if v.startswith("BUILD=")) + "/make/deps.mk"
    )
    r = subprocess.run(
        ["make", "-q", "-o", deps_mk, "-W", changed, str(target), *make_vars],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert r.returncode in (0, 1), r.stderr
    return r.returncode


def test_editing_a_module_reruns_what_uses_it(tiny_build):
    """make's own answer on the built tree (-W: as if the file had just been edited)."""
    out, make_vars, env = tiny_build
    build = out / "build"
    ik = "analysis/opensim/ik.py"
    assert _question(make_vars, env, ik, layout.ik_summary_path(build, "Y1")) == 1
    assert _question(make_vars, env, ik, layout.result_path(build, "seel", "Y2")) == 1
    assert _question(make_vars, env, ik, layout.result_path(build, "simimu", "Y1")) == 0
    assert _question(make_vars, env, ik, layout.scaled_model_path(build, "Y1")) == 0
    tug = "analysis/cohort/tug.py"
    assert _question(make_vars, env, tug, layout.result_path(build, "simimu", "Y1")) == 1
    assert _question(make_vars, env, tug, out / "figures" / "example_hinge.data.json") == 0
    seel = (
        "analysis/core/axis/seel.py"  # also an axis of core/estimate.py, so the PCA stage uses it
    )
    assert _question(make_vars, env, seel, layout.result_path(build, "seel", "Y1")) == 1
    assert _question(make_vars, env, seel, layout.result_path(build, "pca", "Y1")) == 1
    circ = "analysis/core/circumferential.py"
    assert _question(make_vars, env, circ, layout.result_path(build, "circumferential", "Y1")) == 1
    assert _question(make_vars, env, circ, layout.result_path(build, "pca", "Y1")) == 0
    assert _question(make_vars, env, circ, layout.result_path(build, "seel", "Y1")) == 0


def test_figure_records_and_verify_on_the_chain_outputs(tiny_build, tmp_path):
    out, _, _ = tiny_build
    for png in sorted((out / "figures").glob("*.png")):
        rec = json.loads(png.with_suffix(".data.json").read_text(encoding="utf-8"))
        assert verify.png_size(png) == tuple(rec["size_px"]) and rec["axes"], png.name
    published = tmp_path / "published"
    shutil.copytree(out / "tables", published / "tables")
    shutil.copytree(out / "figures", published / "figures")
    args = ["--tables", str(out / "tables"), "--figures", str(out / "figures")]
    assert verify.main([*args, "--expected", str(published)]) == 0
    t1 = published / "tables" / "table1.csv"
    text = t1.read_text(encoding="utf-8")
    cell = text.splitlines()[1].split(",")[2]  # Y1's RMSE0 (simIMU), printed %.2f
    t1.write_text(text.replace(cell, f"{float(cell) + 0.5:.2f}", 1), encoding="utf-8")
    assert verify.main([*args, "--expected", str(published)]) == 1
