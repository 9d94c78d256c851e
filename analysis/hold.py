"""Hold points: a job that waits at a named point, so that a test interrupts it while it runs.

A test of what an interruption leaves behind (a killed ``make``, a lost Dask worker) must kill
a job that is certainly still running; waiting for a file to appear and killing then is a race
that a fast machine loses. With ``ANALYSIS_HOLD_DIR`` set to a folder, each
:func:`hold_point` a job passes writes ``<folder>/<name>-<key>.held`` (the process id) and
waits until the test releases it (:func:`release`: ``<name>-<key>.go``, or ``all.go`` for every
point), then removes its ``.held`` file and goes on; a signal (SIGTERM, SIGKILL) ends the
process where it waits. Without the variable (every normal run: the Makefile never sets it) a
hold point returns at once and changes nothing. The runner of the stage notebooks holds after
the notebook ran and before its outputs are renamed into place (:mod:`analysis.notebook`); a
factorial worker holds before computing a cell (:mod:`analysis.factorial.engine`).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from analysis.files import atomic_write_text

__all__ = ["HOLD_ENV", "hold_point", "held", "release", "wait_for", "wait_held"]

#: the environment variable that turns hold points on (a folder)
HOLD_ENV = "ANALYSIS_HOLD_DIR"
_POLL_S = 0.02


def _stem(name: str, key: object) -> str:
    return f"{name}-{key}"


def hold_point(name: str, key: object = "") -> None:
    """Wait here while ``ANALYSIS_HOLD_DIR`` is set and this point is not released (module
    docstring); return at once when the variable is unset or empty."""
    folder = os.environ.get(HOLD_ENV)
    if not folder:
        return
    folder = Path(folder)
    stem = _stem(name, key)
    marker = folder / f"{stem}.held"
    folder.mkdir(parents=True, exist_ok=True)
    try:  # the marker is written inside: a signal right after it still removes it
        atomic_write_text(marker, f"{os.getpid()}\n")  # whole or absent for :func:`held`
        while not ((folder / f"{stem}.go").exists() or (folder / "all.go").exists()):
            time.sleep(_POLL_S)
    finally:
        marker.unlink(missing_ok=True)


def held(folder: str | Path) -> dict[str, int]:
    """The points that wait in ``folder`` now: ``{"<name>-<key>": pid}``."""
    out = {}
    for p in sorted(Path(folder).glob("*.held")):
        try:
            text = p.read_text().strip()
        except FileNotFoundError:  # released meanwhile
            continue
        out[p.stem] = int(text)
    return out


def release(folder: str | Path, name: str | None = None, key: object = "") -> None:
    """Let the point ``name``/``key`` go on (``name`` None: every point, now and later)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ("all.go" if name is None else f"{_stem(name, key)}.go")).touch()


def wait_for(condition, what: str, timeout_s: float = 900.0):
    """Poll ``condition()`` until it returns something true; return that.

    For tests: ``timeout_s`` only bounds a job that never gets there (a bug, reported with
    ``what``); how fast the job gets there does not change the outcome.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what}: not after {timeout_s:.0f} s")
        time.sleep(_POLL_S)


def wait_held(folder: str | Path, until, what: str, timeout_s: float = 900.0) -> dict[str, int]:
    """:func:`wait_for` ``until(held(folder))``; return the points held then."""

    seen: dict[str, int] = {}

    def check() -> bool:
        seen.clear()
        seen.update(held(folder))
        return bool(until(seen))

    wait_for(check, what, timeout_s)
    return dict(seen)
