"""Run a stage notebook with papermill, safely, and render it to HTML.

``python -m analysis.notebook NOTEBOOK OUT.ipynb [--params-file P.yaml] [-p key value ...]``

What this adds to plain ``papermill``:

* parameters are checked against the notebook's own parameters cell (papermill silently
  accepts unknown names) and against the subject schema of :mod:`analysis.params` when a
  parameters file is given; values keep their types (``-p`` values are parsed as YAML
  scalars only when the parameters cell's default is not a string, so ``001`` stays
  ``"001"`` for a string parameter);
* the kernel is ``python3`` from this project's ``.venv`` (found through ``JUPYTER_PATH``,
  set by the Makefile), never a user-level kernel;
* on POSIX the kernel talks over ZeroMQ's IPC transport, on sockets in a private temporary
  folder removed afterwards, not over TCP: jupyter_client picks free TCP ports and closes
  them before the kernel binds them, so two kernels starting at once (``make -j2``, the
  tests' workers) can pick the same port, and one then dies before replying to
  ``kernel_info`` ("Address already in use" in its ``.kernel.log``);
* the executed notebook and its HTML are written to temporary names and moved into place
  only when the run succeeded, so an interrupted run never leaves a file that looks
  finished;
* papermill's timing metadata are removed, and its injected-parameters cell gets a fixed id,
  so that the same inputs give the same bytes;
* the kernel draws figures inline (``MPLBACKEND`` is set to matplotlib-inline's backend for the
  kernel only, whatever the caller's ``MPLBACKEND``, e.g. the Makefile's ``Agg``), so the
  executed notebook and its HTML carry every plot as a PNG output; the figure files a stage
  saves are unaffected (the inline backend changes no rcParams and saving renders with Agg);
* with ``ANALYSIS_HOLD_DIR`` set (tests only, :mod:`analysis.hold`) it waits after the
  notebook ran and before anything is renamed into place, until released or killed;
* on success it prints the one progress line of the job (:func:`analysis.progress.report`,
  ``[k/N] [03_pca Y2] 8.1 s -> build/nb/03_pca/Y2.html``), nothing else.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import yaml

from analysis.errors import InputError, exit_status
from analysis.files import atomic_path, atomic_write_text
from analysis.hold import hold_point
from analysis.params import load_subject_params
from analysis.progress import report

__all__ = [
    "INLINE_BACKEND",
    "notebook_parameters",
    "resolve_parameters",
    "kernel_environment",
    "kernel_transport",
    "count_images",
    "run_notebook",
    "main",
]

_VOLATILE_NB_KEYS = ("start_time", "end_time", "duration")
#: matplotlib backend of the kernel: figures become ``image/png`` outputs of their cell
INLINE_BACKEND = "module://matplotlib_inline.backend_inline"


def notebook_parameters(notebook: str | Path) -> dict:
    """Names and default values of a notebook's ``parameters`` cell (papermill inspection)."""
    import papermill as pm

    info = pm.inspect_notebook(str(notebook))
    out = {}
    for name, spec in info.items():
        default = spec["default"]
        try:
            out[name] = yaml.safe_load(default)
        except yaml.YAMLError:
            out[name] = default
    return out


def _coerce(name: str, text: str, default):
    if isinstance(default, str):
        return text
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        raise InputError(f"-p {name}", f"cannot parse value {text!r}") from None


def resolve_parameters(
    notebook: str | Path, params_file: str | None, pairs: list[tuple[str, str]]
) -> dict:
    """Merge a subject parameters file and ``-p`` pairs; reject names the notebook lacks."""
    declared = notebook_parameters(notebook)
    values: dict = {}
    if params_file:
        values.update(load_subject_params(params_file))
    for name, text in pairs:
        if name not in declared:
            raise InputError(
                f"-p {name}",
                f"not a parameter of {notebook} (known: {', '.join(sorted(declared))})",
            )
        values[name] = _coerce(name, text, declared[name])
    unknown = sorted(set(values) - set(declared))
    if unknown:
        raise InputError(f"{params_file}:{unknown[0]}", f"not a parameter of {notebook}")
    for name, value in values.items():
        default = declared[name]
        if default is not None and value is not None and type(default) is not type(value):
            if not (isinstance(default, float) and isinstance(value, int)):
                raise InputError(
                    f"parameter {name}",
                    f"expected {type(default).__name__} like the notebook default, got {type(value).__name__} {value!r}",
                )
    return values


@contextlib.contextmanager
def kernel_environment(**overrides: str) -> Iterator[None]:
    """Set environment variables for a kernel started inside the block, then restore them.

    The kernel process inherits this process's environment; the Makefile exports
    ``MPLBACKEND=Agg`` for every other process, which inside a kernel would draw nothing.
    """
    saved = {k: os.environ.get(k) for k in overrides}
    os.environ.update(overrides)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def count_images(nb) -> int:
    """Number of ``image/png`` outputs in an executed notebook (a ``nbformat`` node)."""
    return sum(
        "image/png" in out.get("data", {})
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
    )


def _strip_volatile(nb) -> None:
    pm_meta = nb.metadata.get("papermill", {})
    for key in _VOLATILE_NB_KEYS:
        pm_meta.pop(key, None)
    for cell in nb.cells:
        cell.metadata.get("papermill", {}).clear()
        cell.metadata.pop("execution", None)
        if "injected-parameters" in cell.metadata.get("tags", []):
            cell["id"] = "injected-parameters"  # papermill draws a random id for this cell


def run_notebook(
    notebook: str | Path, out: str | Path, parameters: dict, *, html: bool = True
) -> None:
    """Execute ``notebook`` with ``parameters`` into ``out`` (and ``out`` with .html)."""
    import nbformat
    from nbconvert import HTMLExporter

    out = Path(out)
    failed = out.with_suffix(".failed.ipynb")
    if failed.exists():
        failed.unlink()
    with atomic_path(out, suffix=".ipynb") as tmp:
        try:
            _execute(notebook, tmp, parameters, out.with_suffix(".kernel.log"))
            # tests only (ANALYSIS_HOLD_DIR): every cell ran, nothing is in place yet
            hold_point("notebook", out.stem)
        except BaseException:
            if tmp.exists():  # keep the partial run for debugging, under a name no rule consumes
                os.replace(tmp, failed)
            raise
        nb = nbformat.read(tmp, as_version=4)
        _strip_volatile(nb)
        nb.metadata.get("papermill", {})["output_path"] = str(out)
        nbformat.write(nb, tmp)
        if html:  # written before the notebook: the notebook is the make target
            body, _ = HTMLExporter().from_notebook_node(nb)
            atomic_write_text(out.with_suffix(".html"), body)


#: Longest IPC socket folder (bytes): a socket's path (``sun_path``) holds 108 bytes on Linux
#: and 104 on macOS, and jupyter_client adds ``/k-<port number>`` to it.
SOCKET_FOLDER_MAX_BYTES = 80


def _socket_folder(candidates=(None, "/tmp")) -> str | None:
    """A fresh private folder for the kernel's sockets, in the temporary folder (``TMPDIR``)
    or else in ``/tmp``, whose path leaves room for the socket names; ``None`` when neither
    does (a deep ``TMPDIR`` and no usable ``/tmp``), and the kernel then uses TCP.

    >>> folder = _socket_folder()
    >>> len(os.fsencode(folder)) <= SOCKET_FOLDER_MAX_BYTES
    True
    >>> os.rmdir(folder)
    """
    for base in candidates:
        try:
            root = tempfile.gettempdir() if base is None else base
            if len(os.fsencode(os.path.join(root, "kernel-12345678"))) > SOCKET_FOLDER_MAX_BYTES:
                continue
            return tempfile.mkdtemp(prefix="kernel-", dir=root)
        except OSError:
            continue
    return None


@contextlib.contextmanager
def kernel_transport() -> Iterator[dict]:
    """Configuration of the kernel's connection: IPC sockets in a fresh private folder on
    POSIX (:func:`_socket_folder`; removed on leaving the block), jupyter_client's default
    TCP elsewhere or when no folder has a path short enough for a socket.

    Each kernel gets its own folder, so no two kernels can choose the same endpoint,
    whatever else runs on the machine; see the module docstring for the TCP race.
    """
    folder = _socket_folder() if os.name == "posix" else None
    if folder is None:
        yield {}
        return
    try:
        yield {"KernelManager": {"transport": "ipc", "ip": os.path.join(folder, "k")}}
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _execute(notebook: str | Path, tmp: Path, parameters: dict, log: Path) -> None:
    """papermill on the project's kernel with the inline plot backend; the kernel's start-up
    chatter on the OS-level stderr goes to ``log``."""
    import papermill as pm
    from traitlets.config import Config

    sys.stderr.flush()
    saved = os.dup(2)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 2)
    try:
        with kernel_environment(MPLBACKEND=INLINE_BACKEND), kernel_transport() as transport:
            pm.execute_notebook(
                str(notebook),
                str(tmp),
                parameters=parameters,
                kernel_name="python3",
                progress_bar=False,
                cwd=os.getcwd(),
                config=Config(transport),
            )
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(fd)


def _terminated(signum, frame):
    # make signals its recipe too when the group is signalled: a second SIGTERM during the
    # clean-up would cut it short (a partial notebook or a hold marker left behind)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.notebook", description=__doc__.splitlines()[0]
    )
    ap.add_argument("notebook")
    ap.add_argument("out")
    ap.add_argument("--params-file", help="a params/subjects/<S>.yaml file")
    ap.add_argument("-p", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    ap.add_argument("--no-html", action="store_true")
    args = ap.parse_args(argv)
    # make (or a user's Ctrl-C, or a CI timeout) stops a job with SIGTERM: turn it into an
    # exception so the partial notebook is moved aside and no temporary file is left behind
    signal.signal(signal.SIGTERM, _terminated)
    return exit_status(lambda: _run(args))


def _run(args) -> int:
    """The body of :func:`main`: resolve the parameters, execute, report; exit status."""
    if not Path(args.notebook).is_file():
        raise InputError(args.notebook, "notebook not found")
    values = resolve_parameters(args.notebook, args.params_file, [tuple(p) for p in args.p])
    t0 = time.perf_counter()
    try:
        run_notebook(args.notebook, args.out, values, html=not args.no_html)
    except Exception as exc:
        failed = Path(args.out).with_suffix(".failed.ipynb")
        # papermill's PapermillExecutionError carries the exception raised in the notebook
        if getattr(exc, "ename", "") == "InputError":
            # bad input found by the stage (a file, a field): one line, exit status 2
            print(f"error: {getattr(exc, 'evalue', exc)}", file=sys.stderr)
            return 2
        name = getattr(exc, "ename", type(exc).__name__)
        print(
            f"error: {args.notebook}: execution failed ({name}: {getattr(exc, 'evalue', exc)}); "
            f"the partial run is kept in {failed}",
            file=sys.stderr,
        )
        return 1
    label = " ".join(str(x) for x in (Path(args.notebook).stem, values.get("subject")) if x)
    shown = Path(args.out) if args.no_html else Path(args.out).with_suffix(".html")
    report(label, time.perf_counter() - t0, shown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
