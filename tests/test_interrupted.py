"""An interrupted `make` never leaves a partial output that looks finished, and a rerun finishes.

The example stage (papermill notebook + figures) is killed while it certainly runs: with
``ANALYSIS_HOLD_DIR`` set (:mod:`analysis.hold`) the notebook runner waits after every cell ran
and before anything is renamed into place, and the test sends SIGTERM to make's process group
only once the runner says it waits. So no machine is too fast or too slow for the kill to land
inside the stage. The executed notebook is written under a temporary name and renamed only when
complete, and make's own `.DELETE_ON_ERROR` removes anything a killed recipe touched: each of
the rule's outputs must then be absent or complete and equal to an uninterrupted run's, and a
rerun must give the uninterrupted run's bytes.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import nbformat

from analysis.hold import HOLD_ENV, held, wait_for, wait_held
from analysis.layout import ROOT

#: the rule's outputs under a run's folder (the notebook, its HTML, the figure files)
OUTPUTS = (
    "nb/00_example_hinge.ipynb",
    "nb/00_example_hinge.html",
    "fig/example_hinge.png",
    "fig/example_hinge.pdf",
    "fig/example_hinge.data.json",
)


def _make(out: Path, build: Path, hold: Path | None = None) -> subprocess.Popen:
    """make the example stage into ``out``; ``build`` holds only make's own generated fragments
    (build/make/deps.mk, trials.mk), so the three runs share it and make it once. ``hold``: the
    runner's hold folder (none: a normal run)."""
    target = out / "nb" / "00_example_hinge.ipynb"
    env = {k: v for k, v in os.environ.items() if k != HOLD_ENV}
    env["MAKEFLAGS"] = ""
    if hold is not None:
        env[HOLD_ENV] = str(hold)
    return subprocess.Popen(
        [
            "make",
            "--no-print-directory",
            str(target),
            f"PNB={out / 'nb'}",
            f"FIGURES={out / 'fig'}",
            f"BUILD={build}",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=env,
    )


def _running(pid: int) -> bool:
    import psutil

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for d in ("nb", "fig") for p in (out / d).glob(".*.tmp*"))


def test_killed_stage_leaves_no_finished_looking_output_and_rerun_completes(tmp_path):
    build = tmp_path / "build"
    ref = tmp_path / "ref"
    p = _make(ref, build)
    assert p.wait(timeout=900) == 0, p.stderr.read()
    expected = {name: (ref / name).read_bytes() for name in OUTPUTS}

    out, hold = tmp_path / "run", tmp_path / "hold"
    p = _make(out, build, hold)
    try:
        points = wait_held(hold, lambda h: h or p.poll() is not None, "the example stage")
        assert p.poll() is None, (
            f"the stage ended without reaching its hold point: {p.stderr.read()}"
        )
        assert list(points) == ["notebook-00_example_hinge"], points
        # still running, by construction: every cell ran, nothing is renamed into place
        assert not (out / OUTPUTS[0]).exists() and not (out / OUTPUTS[1]).exists()
        os.killpg(p.pid, signal.SIGTERM)
        p.wait(timeout=120)
        # make may exit before its recipe (the runner) has finished cleaning up: wait for it
        wait_for(lambda: not _running(points["notebook-00_example_hinge"]), "the runner's end")
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode != 0
    said = p.stderr.read()
    for name in OUTPUTS[:2]:  # written after the hold point: never under the final name
        assert not (out / name).exists(), f"an interrupted run left {name} under its final name"
    for name in OUTPUTS[2:]:  # written by the notebook: absent, or complete and the reference's
        if (out / name).exists():
            assert (out / name).read_bytes() == expected[name], f"{name}: a partial output"
    assert not _leftovers(out), "a temporary file was left behind"
    left = held(hold)
    assert not left, (
        f"the hold marker outlived its process: {left}, runner running: "
        f"{[_running(pid) for pid in left.values()]}; make said: {said}"
    )

    p = _make(out, build)
    assert p.wait(timeout=900) == 0, p.stderr.read()
    nb = nbformat.read(out / OUTPUTS[0], as_version=4)
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    for name in OUTPUTS[2:]:  # the notebooks name their own path (papermill's output_path)
        assert (out / name).read_bytes() == expected[name], name
    assert not _leftovers(out), "a temporary file was left behind"
