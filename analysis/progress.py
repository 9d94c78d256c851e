"""What ``make`` prints while it works: one line per finished stage job, and a closing summary.

``make all`` runs about a hundred jobs (notebooks, OpenSim scaling and IK, the cohort) two at a
time; ``--output-sync`` holds each job's output back until it ends, so every job prints exactly
one line when it finishes::

    [ 7/112] [03_pca Y2] 8.1 s -> build/nb/03_pca/Y2.html

The count comes from a progress file that the ``all`` recipe starts (``start``, with the number
of jobs ``make -n`` would run) and every job appends to under an exclusive lock
(:func:`report`); without a progress file (a target made directly) the count is left out.
``N`` is exact for a cold run; after an edit it can be low (GNU make 4.3's dry run does not
follow grouped targets to what depends on them), and it then grows with ``k``.

``python -m analysis.progress start FILE --total N``
``python -m analysis.progress run --label L --show PATH [--stream] -- COMMAND ...``
``python -m analysis.progress summary FILE --read PATH [--outputs "figures tables"]``

``run`` wraps a command that is not a notebook (the notebook runner reports itself): it times
the command, keeps its output back unless ``--stream`` (then the command writes straight to
the terminal, e.g. the cohort generator's progress bar) and prints it only when the command
fails, or when it wrote to stderr. Console output only: nothing here reaches a result file.

:func:`progress_bar` is the one progress bar of the long computations (the cohort's trials,
the factorial's cells): live on a terminal, one update a minute into a log.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

from analysis.errors import InputError, exit_status

__all__ = [
    "PROGRESS_ENV",
    "BAR_INTERVAL_TERMINAL_S",
    "BAR_INTERVAL_LOG_S",
    "progress_bar",
    "start",
    "report",
    "summary",
    "run",
    "main",
]

#: environment variable naming the progress file of the running ``make all``
PROGRESS_ENV = "PROGRESS_FILE"
#: seconds between two updates of a :func:`progress_bar` on a terminal, and into a log
BAR_INTERVAL_TERMINAL_S = 0.1
BAR_INTERVAL_LOG_S = 60.0


def progress_bar(total: int, desc: str, unit: str, *, enabled: bool = True, initial: int = 0):
    """A tqdm bar on stderr for a long computation (the cohort's trials, the factorial's cells).

    On a terminal it updates up to ten times a second. When stderr is not a terminal (make's
    job output kept in a log, a CI log, ``nohup``) it writes one update a minute and the last
    one when it closes, instead of one carriage-return update per item: ``mininterval`` and
    ``maxinterval`` are both :data:`BAR_INTERVAL_LOG_S` (with only the first, tqdm's monitor
    thread still forces an update every ``maxinterval``, 10 s by default). ``enabled=False``
    writes nothing. Console output only.
    """
    from tqdm import tqdm

    interval_s = BAR_INTERVAL_TERMINAL_S if sys.stderr.isatty() else BAR_INTERVAL_LOG_S
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit=unit,
        disable=not enabled,
        smoothing=0.1,
        mininterval=interval_s,
        maxinterval=max(10.0, interval_s),
    )


def start(path: str | Path, total: int) -> None:
    """Begin a progress file: a header with the wall-clock start and the expected job count."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"#start\t{time.time():.3f}\t{int(total)}\n", encoding="utf-8")


def _read(path: Path) -> tuple[float, int, list[tuple[str, float, str]]]:
    t0, total, jobs = time.time(), 0, []
    for line in path.read_text(encoding="utf-8").splitlines():
        parts = line.split("\t")
        if parts[0] == "#start" and len(parts) == 3:
            t0, total = float(parts[1]), int(parts[2])
        elif len(parts) == 3:
            jobs.append((parts[0], float(parts[1]), parts[2]))
    return t0, total, jobs


def _record(path: Path, label: str, seconds: float, shown: str) -> tuple[int, int]:
    """Append one finished job under an exclusive lock; return (its number k, expected N)."""
    with open(path, "a+", encoding="utf-8") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            f.write(f"{label}\t{seconds:.3f}\t{shown}\n")
            f.flush()
            _, total, jobs = _read(path)
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
    return len(jobs), max(total, len(jobs))


def report(label: str, seconds: float, shown: str | Path, *, failed: bool = False) -> str:
    """Print (and return) the one line of a finished job: ``[k/N] [label] 8.1 s -> shown``.

    ``k/N`` is printed when the environment names a progress file (:data:`PROGRESS_ENV`).
    """
    prefix = ""
    pf = os.environ.get(PROGRESS_ENV)
    if pf and Path(pf).is_file() and not failed:
        k, n = _record(Path(pf), label, seconds, str(shown))
        prefix = f"[{k:{len(str(n))}d}/{n}] "
    tail = "FAILED" if failed else f"-> {shown}"
    line = f"{prefix}[{label}] {seconds:.1f} s {tail}"
    print(line, flush=True)
    return line


def _duration(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s:02d} s" if m else f"{seconds:.1f} s"


def summary(
    path: str | Path,
    read: str,
    outputs: str = "",
    what: str = "every rendered notebook, table and figure",
) -> str:
    """The closing lines of ``make all``: wall time, jobs run, the slowest, where to start."""
    path = Path(path)
    t0, _, jobs = _read(path) if path.is_file() else (time.time(), 0, [])
    wall = time.time() - t0
    if jobs:
        slow = max(jobs, key=lambda j: j[1])
        head = (
            f"done: {len(jobs)} stage job(s) in {_duration(wall)} wall time "
            f"(slowest: {slow[0]}, {_duration(slow[1])})"
        )
    else:
        head = "done: everything was up to date, nothing to make"
    lines = [head, f"start reading: {read}" + (f" ({what})" if what else "")]
    if outputs.strip():
        lines.append(f"published outputs: {', '.join(outputs.split())}")
    text = "\n".join(lines)
    print(text, flush=True)
    return text


def run(label: str, shown: str, cmd: list[str], *, stream: bool = False) -> int:
    """Run ``cmd``, then print its one progress line; return its exit status.

    The command's output is kept back unless ``stream``; it is printed when the command fails
    (then the line says FAILED), and its stderr also when it succeeded but wrote there.
    """
    if not cmd:
        raise InputError("analysis.progress run", "no command given")
    t = time.perf_counter()
    if stream:
        proc = subprocess.run(cmd)
        out = err = ""
    else:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        out, err = proc.stdout, proc.stderr
    seconds = time.perf_counter() - t
    if proc.returncode != 0:
        sys.stdout.write(out)
        sys.stderr.write(err)
        report(label, seconds, shown, failed=True)
        return proc.returncode
    if err.strip():
        sys.stderr.write(err)
    report(label, seconds, shown)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.progress", description=__doc__.splitlines()[0]
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("start")
    a.add_argument("file")
    a.add_argument("--total", type=int, default=0)
    r = sub.add_parser("run")
    r.add_argument("--label", required=True)
    r.add_argument("--show", required=True)
    r.add_argument("--stream", action="store_true")
    r.add_argument("command", nargs=argparse.REMAINDER)
    s = sub.add_parser("summary")
    s.add_argument("file")
    s.add_argument("--read", required=True)
    s.add_argument("--outputs", default="")
    s.add_argument("--what", default="every rendered notebook, table and figure")
    args = ap.parse_args(argv)
    if args.cmd == "start":
        start(args.file, args.total)
        return 0
    if args.cmd == "summary":
        summary(args.file, args.read, args.outputs, args.what)
        return 0
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    return exit_status(lambda: run(args.label, args.show, command, stream=args.stream))


if __name__ == "__main__":
    sys.exit(main())
