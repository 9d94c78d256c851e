"""The factorial engine on a real Dask cluster: ``dask scheduler`` and ``dask worker`` processes
of this environment on 127.0.0.1 (not a LocalCluster), started outside the clone and importing
the project through ``PYTHONPATH`` as the README says (analysis/factorial/engine.py).

* the tiny design's eight cells (onboard orientation only, as in test_engine.py: the other two
  sources triple a cell's cost and run the same code path) with one worker killed (SIGKILL)
  inside a cell it holds, after exactly one finished cell (:mod:`analysis.hold`), give the same cell files, byte for byte, as the serial run;
* a scheduler or a worker that cannot import the project, or runs other code, is one line
  ``error: <scheduler address>: ...`` from ``python -m analysis.factorial``'s ``main`` with
  exit status 2, and nothing else on stderr (no traceback, no log line).

Every process is started in its own session and ended by its id when the test ends, passed or
failed. A process that "cannot import the project" gets a preload that refuses ``analysis``, so
the test does not depend on whether this environment has the project installed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from analysis.factorial.__main__ import load_cohort
from analysis.factorial.__main__ import main as factorial_main
from analysis.factorial.design import load_design
from analysis.factorial.engine import finished_cells, read_dataset, run_design
from analysis.hold import HOLD_ENV, held, release, wait_for, wait_held
from analysis.layout import PACKAGE_DIR, ROOT, params_path

pytestmark = pytest.mark.slow

COHORT, WORLD = load_cohort(params_path("cohort"))
DESIGN = replace(load_design(params_path("factorial"), "tiny"), orientations=("onboard",))
#: the venv's own dask command (scheduler and worker)
DASK = Path(sys.executable).with_name("dask")
START_TIMEOUT_S = 90.0

#: a --preload that makes a process behave as one started where the project is not importable
NO_PROJECT = """import sys


class NoProject:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "analysis":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, NoProject())
"""


class Cluster:
    """Scheduler and worker subprocesses, each ended by its id in :meth:`close`."""

    def __init__(self, tmp: Path):
        self.tmp, self.procs, self.logs = tmp, [], []

    def _start(self, name: str, args: list[str], pythonpath: Path | None, blocked: bool,
               hold: Path | None = None):  # fmt: skip
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", HOLD_ENV)}
        env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONHASHSEED="0")
        if hold is not None:
            env[HOLD_ENV] = str(hold)
        if pythonpath is not None:
            env["PYTHONPATH"] = str(pythonpath)
        if blocked:
            preload = self.tmp / "no_project.py"
            preload.write_text(NO_PROJECT)
            args = [*args, "--preload", str(preload)]
        log = self.tmp / f"{name}.log"
        self.logs.append(log)
        with open(log, "wb") as fh:
            proc = subprocess.Popen([str(DASK), *args], cwd=self.tmp, env=env, stdout=fh,
                                    stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
        self.procs.append(proc)
        return proc

    def scheduler(self, pythonpath: Path | None = ROOT, blocked: bool = False) -> str:
        """Start a scheduler on a free port; its address once it listens."""
        sfile = self.tmp / "scheduler.json"
        proc = self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", "0",
                           "--no-dashboard", "--idle-timeout", "300s", "--scheduler-file",
                           str(sfile)], pythonpath, blocked)  # fmt: skip

        def address() -> str | None:
            """The address once the scheduler wrote its file whole (it is not written
            atomically: a partial file is not read as one)."""
            try:
                return json.loads(sfile.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                return None

        wait_for(lambda: address() or proc.poll() is not None, "the scheduler", START_TIMEOUT_S)
        assert address(), self.tail()
        return address()

    def worker(self, address: str, name: str, pythonpath: Path | None = ROOT,
               blocked: bool = False, hold: Path | None = None) -> subprocess.Popen:  # fmt: skip
        """A one-thread worker without a nanny: killing it kills the worker itself (its cells
        run in its own process). ``hold``: its cells wait at :mod:`analysis.hold`'s point."""
        return self._start(name, ["worker", address, "--name", name, "--nthreads", "1",
                           "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                           "--death-timeout", "60s"], pythonpath, blocked, hold)  # fmt: skip

    def workers(self, address: str, n: int) -> dict[str, str]:
        """Wait until ``n`` workers joined; their addresses by name."""
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(n, timeout=START_TIMEOUT_S)
            return {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}

    def tail(self) -> str:
        return "\n".join(
            f"--- {p.name}\n{p.read_text(errors='replace')[-2000:]}" for p in self.logs
        )

    def close(self) -> None:
        """SIGKILL to each process still running (nothing of theirs needs a clean shutdown)."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
        for proc in self.procs:
            proc.wait(timeout=30)


@contextmanager
def cluster(tmp: Path):
    c = Cluster(tmp)
    try:
        yield c
    finally:
        c.close()


def _cell_bytes(out: Path) -> dict[str, bytes]:
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in (out / "cells").rglob("*")
            if p.is_file()}  # fmt: skip


def test_real_cluster_lost_worker_same_bytes_as_serial(tmp_path):
    """Scheduler + 2 workers whose cells wait at a hold point (:mod:`analysis.hold`); once each
    worker holds a cell, worker 2's is let go and finishes, then worker 1, still holding its
    cell, is killed: Dask reruns that cell on worker 2, the run completes, and every cell file
    has the serial run's bytes (read_dataset assembles the dataset from them). The kill lands
    after exactly one finished cell and inside a running one, however fast the machine."""
    serial = tmp_path / "serial"
    run_design(DESIGN, serial, COHORT, WORLD, jobs=0, progress=False)
    out, hold, killed = tmp_path / "cluster", tmp_path / "hold", {}
    with cluster(tmp_path) as cl:
        address = cl.scheduler()
        w1, w2 = cl.worker(address, "w1", hold=hold), cl.worker(address, "w2", hold=hold)
        cl.workers(address, 2)

        def killer():
            try:
                pids = {w1.pid, w2.pid}
                both = wait_held(hold, lambda h: set(h.values()) == pids, "both workers in a cell")
                point = {pid: p for p, pid in both.items()}
                release(hold, "cell", point[w2.pid].removeprefix("cell-"))
                killed["cells_done"] = len(wait_for(lambda: finished_cells(out), "a cell"))
                assert held(hold).get(point[w1.pid]) == w1.pid  # still in its cell
                w1.send_signal(signal.SIGKILL)
                killed["in_flight"] = point[w1.pid]
            finally:
                release(hold)  # every other cell runs free (also when the test failed above)

        th = threading.Thread(target=killer, daemon=True)
        th.start()
        s = run_design(DESIGN, out, COHORT, WORLD, scheduler=address, progress=False)
        th.join(timeout=60)
        assert w1.wait(timeout=10) == -signal.SIGKILL, cl.tail()
        assert w2.poll() is None, cl.tail()
    assert killed.get("in_flight") and killed["cells_done"] == 1, killed
    assert s["n_computed"] == s["n_cells"] == 8 and s["workers"] == 2
    expected = _cell_bytes(serial)
    assert len(expected) == 8 and _cell_bytes(out) == expected
    pd.testing.assert_frame_equal(read_dataset(out), read_dataset(serial))


def _factorial(tmp: Path, address: str, capfd) -> tuple[int, str]:
    """``python -m analysis.factorial`` in this process; its status and everything written to
    file descriptor 2 (its messages and any log or traceback of the libraries)."""
    capfd.readouterr()
    argv = ["--design", "tiny", "--out", str(tmp / "out"), "--scheduler", address, "--no-progress"]
    status = factorial_main(argv)
    return status, capfd.readouterr().err


def test_scheduler_without_the_project_is_one_line(tmp_path, capfd):
    """The issue's case: a scheduler that cannot import ``analysis`` (it unpickles the task
    graph) was a 40-line traceback from the client; now one line naming its address."""
    with cluster(tmp_path) as cl:
        address = cl.scheduler(pythonpath=None, blocked=True)
        status, err = _factorial(tmp_path, address, capfd)
    assert status == 2, err
    assert err.startswith(
        f"error: {address}: the scheduler cannot import this project (No module named 'analysis'); "
        "start each where a clone is importable (pip install -e . --no-deps"
    ), err
    assert err.count("\n") == 1 and "Traceback" not in err, err


def _other_commit(tmp: Path) -> Path:
    """A copy of the project (analysis/ and params/) with one source file edited."""
    other = tmp / "other"
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(PACKAGE_DIR, other / "analysis", ignore=ignore)
    shutil.copytree(ROOT / "params", other / "params", ignore=ignore)
    with open(other / "analysis" / "core" / "axis" / "pca.py", "a", encoding="utf-8") as fh:
        fh.write("# another commit\n")
    return other


def test_workers_without_the_project_or_with_other_code_are_one_line(tmp_path, capfd):
    """One worker cannot import the project, one runs edited code, one is right: one line
    naming the scheduler and each bad worker with what is wrong; nothing is computed."""
    with cluster(tmp_path) as cl:
        address = cl.scheduler()
        cl.worker(address, "good")
        cl.worker(address, "noimport", pythonpath=None, blocked=True)
        cl.worker(address, "other", pythonpath=_other_commit(tmp_path))
        names = cl.workers(address, 3)
        status, err = _factorial(tmp_path, address, capfd)
    assert status == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    line = err.strip()
    assert line.startswith(f"error: {address}: worker(s) ")
    assert f"worker(s) {names['noimport']} cannot import this project (No module named " in line
    assert f"worker(s) {names['other']} run other analysis code than this process" in line
    assert names["good"] not in line
    assert not finished_cells(tmp_path / "out")
