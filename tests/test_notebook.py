"""The notebook runner: inline figures whatever MPLBACKEND says, unchanged figure files,
machine-independent metadata, and the one progress line per finished notebook."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import matplotlib
import nbformat
import pytest

from analysis.layout import ROOT
from analysis.notebook import INLINE_BACKEND, count_images, kernel_environment

matplotlib.use("Agg")

CODE = """
import matplotlib.pyplot as plt
from analysis.report import figures
figures.configure()
fig, ax = plt.subplots(figsize=(4, 3))
ax.plot([0, 1, 2], [0, 1, 4], label="y = x^2")
ax.legend()
figures.save_figure(fig, f"{out_dir}/probe");
"""
# what the kernel was told to connect over (printed into the executed notebook)
TRANSPORT = """
import json
from ipykernel.connect import get_connection_info
connection = json.loads(get_connection_info())
print(connection["transport"], connection["ip"])
"""


def _probe_notebook(path):
    nb = nbformat.v4.new_notebook()
    params = nbformat.v4.new_code_cell('out_dir = "."\n')
    params.metadata["tags"] = ["parameters"]
    nb.cells = [
        nbformat.v4.new_markdown_cell("# Probe"),
        params,
        nbformat.v4.new_code_cell(CODE),
        nbformat.v4.new_code_cell(TRANSPORT),
    ]
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, path)
    return path


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("nb")
    src = _probe_notebook(tmp / "probe.ipynb")
    out = tmp / "out" / "probe.ipynb"
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",  # what the Makefile exports for every process
        "JUPYTER_PATH": str(ROOT / ".venv" / "share" / "jupyter"),
        "PROGRESS_FILE": str(tmp / "progress.tsv"),
    }
    subprocess.run(
        [
            sys.executable,
            "-m",
            "analysis.progress",
            "start",
            str(tmp / "progress.tsv"),
            "--total",
            "3",
        ],
        check=True,
        cwd=ROOT,
    )
    r = subprocess.run(
        [sys.executable, "-m", "analysis.notebook", str(src), str(out), "-p", "out_dir", str(tmp)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return tmp, out, r


def test_figures_are_inline_even_with_agg_in_the_environment(executed):
    _, out, _ = executed
    nb = nbformat.read(out, as_version=4)
    assert count_images(nb) == 1
    assert "<img" in out.with_suffix(".html").read_text(encoding="utf-8")


def test_saved_figure_files_are_those_of_a_plain_agg_run(executed, tmp_path):
    tmp, _, _ = executed
    import matplotlib.pyplot as plt

    from analysis.report import figures

    figures.configure()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1, 2], [0, 1, 4], label="y = x^2")
    ax.legend()
    figures.save_figure(fig, tmp_path / "probe")
    plt.close(fig)
    for ext in ("png", "pdf"):
        assert (tmp / f"probe.{ext}").read_bytes() == (tmp_path / f"probe.{ext}").read_bytes()


def test_metadata_name_the_final_file_and_carry_no_timing(executed):
    _, out, _ = executed
    nb = nbformat.read(out, as_version=4)
    pm = nb.metadata["papermill"]
    assert pm["output_path"] == str(out)
    assert not {"start_time", "end_time", "duration"} & set(pm)
    assert all("execution" not in c.metadata for c in nb.cells)
    # papermill's injected cell has a random id unless the runner fixes it
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert [c.id for c in injected] == ["injected-parameters"]


def test_one_progress_line_with_count(executed):
    _, out, r = executed
    lines = [line for line in r.stdout.splitlines() if line.strip()]
    assert len(lines) == 1, r.stdout
    assert lines[0].startswith("[1/3] [probe] ") and lines[0].endswith(
        f"-> {out.with_suffix('.html')}"
    )


@pytest.mark.skipif(os.name != "posix", reason="IPC sockets are POSIX-only; TCP elsewhere")
def test_the_kernel_talks_over_ipc_in_a_folder_removed_afterwards(executed):
    # over TCP, two kernels starting at once can be handed the same free port by
    # jupyter_client; one dies before replying to kernel_info (Address already in use)
    _, out, _ = executed
    nb = nbformat.read(out, as_version=4)
    (printed,) = [o["text"] for o in nb.cells[-1].outputs if o.get("name") == "stdout"]
    transport, ip = printed.split()
    assert transport == "ipc"
    assert not os.path.exists(os.path.dirname(ip))


def test_kernel_environment_restores_the_caller_environment(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("SOME_UNSET_VARIABLE", raising=False)
    with kernel_environment(MPLBACKEND=INLINE_BACKEND, SOME_UNSET_VARIABLE="1"):
        assert os.environ["MPLBACKEND"] == INLINE_BACKEND
    assert os.environ["MPLBACKEND"] == "Agg" and "SOME_UNSET_VARIABLE" not in os.environ


# A stand-in for the runner at its hold point: make signals the recipe's process group, then
# forwards SIGTERM to its child, so the runner can get a second SIGTERM while its first one's
# clean-up runs. The child sends itself that second SIGTERM inside the clean-up (before the
# marker's removal) and gives the handler time to run: deterministic, whatever the speed.
SECOND_SIGTERM = """
import os, signal, sys, time
from pathlib import Path
from analysis import notebook
from analysis.hold import hold_point

unlink = Path.unlink
def unlink_after_a_second_sigterm(self, *args, **kwargs):
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(0.3)
    return unlink(self, *args, **kwargs)
Path.unlink = unlink_after_a_second_sigterm
signal.signal(signal.SIGTERM, notebook._terminated)
try:
    hold_point("notebook", "probe")
finally:
    print("cleaned up", flush=True)
"""


def test_a_second_sigterm_during_the_clean_up_does_not_cut_it_short(tmp_path):
    from analysis.hold import HOLD_ENV, held, wait_held

    hold = tmp_path / "hold"
    env = dict(os.environ, **{HOLD_ENV: str(hold)})
    p = subprocess.Popen(
        [sys.executable, "-c", SECOND_SIGTERM],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_held(hold, lambda h: h or p.poll() is not None, "the probe's hold point")
        p.terminate()
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 128 + 15, err  # SystemExit(143) from the first SIGTERM
    assert out == "cleaned up\n", err
    assert held(hold) == {}, "the hold marker outlived its process"


@pytest.mark.skipif(os.name != "posix", reason="IPC sockets are POSIX-only; TCP elsewhere")
def test_a_deep_temporary_folder_puts_the_sockets_in_tmp_or_falls_back_to_tcp(
    tmp_path, monkeypatch
):
    # a socket's path holds ~104-108 bytes: a deep TMPDIR would make the kernel fail to bind
    from analysis import notebook

    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    monkeypatch.setattr(tempfile, "tempdir", str(deep))
    with notebook.kernel_transport() as transport:
        folder = os.path.dirname(transport["KernelManager"]["ip"])
        assert os.path.dirname(folder) == "/tmp" and os.path.isdir(folder)
    assert not os.path.exists(folder)
    assert notebook._socket_folder(candidates=(None, str(deep))) is None
    monkeypatch.setattr(notebook, "_socket_folder", lambda: None)
    with notebook.kernel_transport() as transport:
        assert transport == {}
