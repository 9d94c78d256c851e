"""Run a factorial design on Dask distributed into a resumable Parquet dataset.

``run_design(design, out_dir)`` computes every cell of :func:`analysis.factorial.design.cells`
that is not finished yet and writes it as one Parquet file
``<out_dir>/cells/block=<block>/cell-<index>.parquet`` (pyarrow; a dataset partitioned by
design block, hive style). A file appears only when its cell is complete (written under a
temporary name, then renamed), so an interrupted run (Ctrl-C, a killed process, a lost worker)
leaves only finished cells, and the next run computes exactly the missing ones: every cell is
a pure function of the design, its index and the parameters, so the assembled dataset is the
same whatever order, machine or interruption produced it.

Where the work runs: a ``LocalCluster`` with ``jobs`` worker processes (one thread each) on
this machine, or an existing cluster at ``scheduler`` (``tcp://host:8786``; ``make factorial``
passes ``DASK_SCHEDULER``). Workers only compute; they return each cell's few summary rows
to this process, which writes them and releases the task, so nothing but summaries ever
crosses the network and worker memory stays bounded (each task holds one simulated trial).
The scheduler and the workers of an existing cluster must import this compendium's code from
a checkout of the same commit (``pip install -e . --no-deps`` into the environment they run in,
or ``PYTHONPATH=<clone>``; README, "Running the factorial study on a Dask cluster"): the
scheduler unpickles the task graph, the workers run the cells. Before it submits anything the
engine runs :func:`code_fingerprint` on the scheduler and on every worker; one that cannot
import the project or runs other code (another commit, edited files) is a one-line
:class:`~analysis.errors.InputError` naming the scheduler's address and the process, and so is
a worker that joins later with other code (each task compares the fingerprint first; a late
worker that cannot import the project stops on its first task, and Dask reruns that task).

``<out_dir>/design.json`` records the design and the fingerprint of everything the numbers
depend on (:func:`analysis.factorial.design.fingerprint`: design, both cohort parameter files,
the source of ``analysis/cohort``, ``analysis/core`` and this package); when it differs, the
stale cells are removed first and the run starts over.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import re
import shutil
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from analysis.errors import InputError
from analysis.factorial.cell import COLUMNS, run_cell
from analysis.factorial.design import Cell, Design, cells, fingerprint
from analysis.hold import hold_point
from analysis.layout import PACKAGE_DIR, ROOT
from analysis.progress import progress_bar

__all__ = [
    "run_design",
    "read_dataset",
    "finished_cells",
    "source_files",
    "code_fingerprint",
    "CodeMismatch",
]

_ARROW = {"int": pa.int64(), "float": pa.float64(), "str": pa.string(), "bool": pa.bool_()}
#: the Parquet schema of a cell file (the ``block`` column lives in the partition path)
SCHEMA = pa.schema([(c, _ARROW[t]) for c, t in COLUMNS.items() if c != "block"])

#: how to start a scheduler or worker that imports the project (README)
_INSTALL = (
    "start each where a clone is importable (pip install -e . --no-deps into its environment, "
    "or PYTHONPATH=<clone>)"
)
_OTHER_CODE = (
    "other analysis code than this process (code fingerprint of analysis/cohort, core, "
    "factorial differs: another commit or edited files)"
)
#: how long the check waits for a first worker of an existing cluster
WORKER_WAIT_S = 60.0


def source_files() -> list[Path]:
    """The source files a cell's numbers depend on (for the fingerprint): every module of the
    packages, their sub-packages included (core's kinematics, axis, sensors, ...)."""
    pkgs = ("cohort", "core", "factorial")
    return sorted(p for d in pkgs for p in (PACKAGE_DIR / d).rglob("*.py"))


def code_fingerprint() -> str:
    """sha256 of :func:`source_files` (run on the scheduler and every worker to check that they
    run the same code as the client)."""
    h = hashlib.sha256()
    for p in source_files():
        h.update(p.relative_to(ROOT).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _cell_path(out_dir: Path, cell: Cell) -> Path:
    return out_dir / "cells" / f"block={cell.block}" / f"cell-{cell.index:06d}.parquet"


def finished_cells(out_dir: str | Path) -> set[int]:
    """Indices of the cells whose files exist (finished) in a dataset folder."""
    return {int(p.stem[5:]) for p in Path(out_dir).glob("cells/block=*/cell-*.parquet")}


def _write_cell(out_dir: Path, cell: Cell, rows: list[dict]) -> None:
    """One cell's rows as a Parquet file, atomically (temporary name, then rename)."""
    path = _cell_path(out_dir, cell)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = {c: [r[c] for r in rows] for c in SCHEMA.names}
    table = pa.table(cols, schema=SCHEMA)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}")
    pq.write_table(table, tmp, compression="zstd")
    os.replace(tmp, path)


class CodeMismatch(RuntimeError):
    """Raised by a task on a worker whose code fingerprint is not the client's."""


@functools.cache
def _own_fingerprint() -> str:
    return code_fingerprint()


def _task(
    cell: Cell, design: Design, cohort: dict, world_params: dict, code: str | None = None
) -> tuple[int, list]:
    """Worker side: one cell (single-threaded numerics), its rows. ``code``: the client's
    :func:`code_fingerprint`, compared first (a worker that joined after the check)."""
    if code is not None and _own_fingerprint() != code:
        from distributed import get_worker

        raise CodeMismatch(f"worker {get_worker().address} runs {_OTHER_CODE}")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    hold_point("cell", cell.index)  # tests only (ANALYSIS_HOLD_DIR): lose a worker mid-cell
    return cell.index, run_cell(cell, design, cohort, world_params)


def _prepare(out_dir: Path, design: Design, fp: str, n_cells: int) -> None:
    """Create the dataset folder; drop stale cells when the fingerprint changed."""
    meta = out_dir / "design.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != fp:
            shutil.rmtree(out_dir / "cells", ignore_errors=True)
            logging.getLogger(__name__).warning(
                "factorial: %s: design, parameters or code changed; recomputing every cell", out_dir
            )
    out_dir.mkdir(parents=True, exist_ok=True)
    text = json.dumps(
        {"design": asdict(design), "fingerprint": fp, "n_cells": n_cells}, indent=1, default=str
    )
    meta.write_text(text + "\n")


def _client(scheduler: str | None, jobs: int):
    """A distributed Client: the existing cluster at ``scheduler``, or a new LocalCluster."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, ValueError) as exc:
            raise InputError(scheduler, f"cannot connect to a Dask scheduler ({exc})") from None
    cluster = LocalCluster(
        n_workers=int(jobs),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
        memory_limit="1.5GiB",
    )
    return Client(cluster), cluster


def _reason(exc: BaseException) -> str:
    """The first line of a remote exception's message (``No module named 'analysis'``; Dask
    hands a worker's as ``Exception('ModuleNotFoundError("No module named ...")')``)."""
    lines = str(exc).strip().splitlines()
    text = lines[0] if lines else type(exc).__name__
    wrapped = re.fullmatch(r"\w+\((['\"])(.*)\1\)", text)
    return wrapped.group(2) if wrapped else text


def _check_cluster(client, address: str) -> None:
    """The scheduler at ``address`` and every worker import this project at the client's code
    fingerprint; else one InputError naming each process and what is wrong (module docstring)."""
    mine = code_fingerprint()
    try:  # the scheduler unpickles the task graph: it needs the project too
        theirs = client.run_on_scheduler(code_fingerprint)
    except Exception as exc:  # whatever failed there (import, unpickling) is said in one line
        raise InputError(
            address,
            f"the scheduler cannot import this project ({_reason(exc)}); {_INSTALL} at this commit",
        ) from None
    if theirs != mine:
        raise InputError(address, f"the scheduler runs {_OTHER_CODE}; {_INSTALL} at this commit")
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        raise InputError(
            address, f"no worker joined the scheduler in {WORKER_WAIT_S:g} s"
        ) from None
    bad: dict[str, list[str]] = {}  # what is wrong -> the workers it is wrong with
    for worker, answer in sorted(client.run(code_fingerprint, on_error="return").items()):
        if isinstance(answer, BaseException):
            bad.setdefault(f"cannot import this project ({_reason(answer)})", []).append(worker)
        elif answer != mine:
            bad.setdefault(f"run {_OTHER_CODE}", []).append(worker)
    if bad:
        what = "; ".join(f"worker(s) {', '.join(ws)} {why}" for why, ws in bad.items())
        raise InputError(address, f"{what}; {_INSTALL} at this commit")


def run_design(
    design: Design,
    out_dir: str | Path,
    cohort: dict,
    world_params: dict,
    *,
    scheduler: str | None = None,
    jobs: int = 2,
    progress: bool = True,
    max_cells: int | None = None,
) -> dict:
    """Compute the missing cells of ``design`` into ``out_dir`` (module docstring).

    ``cohort`` / ``world_params``: the cohort's parameters (params/cohort.yaml and its world
    file). ``scheduler``: address of an existing Dask scheduler (None: a LocalCluster with
    ``jobs`` workers; ``jobs <= 0`` computes serially in this process, without Dask).
    ``max_cells``: stop after this many new cells (tests, benchmarks). Returns a summary:
    ``n_cells``, ``n_done_before``, ``n_computed``, ``wall_s``, ``workers``.
    """
    out_dir = Path(out_dir)
    all_cells = cells(design)
    fp = fingerprint(design, cohort, world_params, source_files())
    _prepare(out_dir, design, fp, len(all_cells))
    done = finished_cells(out_dir)
    todo = [c for c in all_cells if c.index not in done][: max_cells or None]
    summary = {
        "n_cells": len(all_cells),
        "n_done_before": len(done),
        "n_computed": 0,
        "wall_s": 0.0,
        "workers": 0,
    }
    if not todo:
        return summary
    t0 = time.perf_counter()
    bar = progress_bar(
        len(all_cells), "factorial cells", "cell", enabled=progress, initial=len(done)
    )
    by_index = {c.index: c for c in todo}
    try:
        if scheduler is None and jobs <= 0:
            summary["workers"] = 1
            for c in todo:
                _write_cell(out_dir, c, _task(c, design, cohort, world_params)[1])
                summary["n_computed"] += 1
                bar.update()
        else:
            inputs = (design, cohort, world_params)
            summary["workers"] = _run_dask(
                inputs, todo, by_index, out_dir, (scheduler, jobs), bar, summary
            )
    finally:
        bar.close()
        summary["wall_s"] = time.perf_counter() - t0
    return summary


def _result(fut, address: str | None):
    """A finished task's value; a worker that joined after the check with other code is a
    one-line InputError (one that cannot import the project stops on its first task, which
    Dask reruns elsewhere), any other failure raises as it is."""
    try:
        return fut.result()
    except CodeMismatch as exc:
        raise InputError(address, f"{exc}; {_INSTALL} at this commit") from None


def _run_dask(inputs, todo, by_index, out_dir, cluster_spec, bar, summary):
    """The cells ``todo`` on a Dask cluster; ``inputs = (design, cohort, world_params)`` sent
    to every worker once, ``cluster_spec = (scheduler, jobs)``. Returns the number of workers."""
    from distributed import as_completed

    design, cohort, world_params = inputs
    scheduler, jobs = cluster_spec
    client, cluster = _client(scheduler, jobs)
    try:
        code = None  # a LocalCluster imports the very files this process reads
        if scheduler:
            _check_cluster(client, scheduler)
            code = code_fingerprint()
        n_workers = len(client.scheduler_info()["workers"])
        d_f, c_f, w_f = (client.scatter(x, broadcast=True) for x in (design, cohort, world_params))
        keys = [f"factorial-cell-{c.index}" for c in todo]
        futures = client.map(
            _task,
            todo,
            design=d_f,
            cohort=c_f,
            world_params=w_f,
            code=code,
            key=keys,
            pure=False,
            retries=2,
        )
        for fut in as_completed(futures):
            index, rows = _result(fut, scheduler)
            _write_cell(out_dir, by_index[index], rows)
            fut.release()
            summary["n_computed"] += 1
            bar.update()
        return n_workers
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def read_dataset(out_dir: str | Path) -> pd.DataFrame:
    """The finished cells of a dataset folder as one table, sorted by cell and estimator
    (columns :data:`analysis.factorial.cell.COLUMNS`)."""
    path = Path(out_dir) / "cells"
    if not path.is_dir():
        raise InputError(out_dir, "no factorial dataset here (run make factorial)")
    table = pads.dataset(str(path), format="parquet", partitioning="hive").to_table()
    df = table.to_pandas()
    df["block"] = df["block"].astype(str)
    df = df[list(COLUMNS)]
    order = {"simIMU": 0, "IMU": 1}
    df["_e"] = df["estimator"].map(order)
    df = df.sort_values(["cell_index", "_e", "orientation"], kind="stable").drop(columns="_e")
    return df.reset_index(drop=True).astype({"cell_index": np.int64})
