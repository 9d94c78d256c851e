"""Files on the ground floor: the one atomic writer, input-file checks and the stages' results.

Every package writes through :func:`atomic_path` (with :func:`atomic_write_text` on top): a
file is written under a temporary name in its own folder and renamed into place only when
complete, so an interrupted run never leaves a file that looks finished. The stages write their
per-subject result tables with :func:`write_result` and the stages and the report read them back
with :func:`read_results` (paths from :mod:`analysis.layout`). This module imports nothing of the
compendium but :mod:`analysis.errors` and :mod:`analysis.layout` (docs/architecture.md, the
layer order), so the notebook runner and the front page depend on no reader.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from analysis.errors import InputError
from analysis.layout import result_path

if TYPE_CHECKING:  # pandas is imported by the result-table functions: a reader needs none
    import pandas as pd

__all__ = ["atomic_path", "atomic_write_text", "check_input_file", "write_result", "read_results"]


@contextlib.contextmanager
def atomic_path(target: str | Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` only on success.

    The temporary file is ``.<name>.tmp<pid><suffix>`` in the target's folder (created if
    needed), so :func:`os.replace` is atomic: readers see either the old file or the
    complete new one. ``suffix`` serves writers that insist on an extension (ezc3d appends
    ".c3d", OpenSim tools pick formats by extension). When the block raises, or leaves no
    file, the temporary file is removed and ``target`` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp{os.getpid()}{suffix}")
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{tmp}: the writer produced no file")
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def atomic_write_text(target: str | Path, content: str) -> None:
    """Write text with '\\n' line ends atomically (:func:`atomic_path`)."""
    with atomic_path(target) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(content)


def check_input_file(path: str | Path) -> Path:
    """Return ``path`` as a Path; InputError when it does not exist or is not a file."""
    p = Path(path)
    if not p.exists():
        raise InputError(p, "file not found")
    if p.is_dir():
        raise InputError(p, "is a directory, expected a file")
    if not p.is_file():
        raise InputError(p, "not a regular file")
    return p


def write_result(df: pd.DataFrame, path: str | Path) -> Path:
    """Write a stage's result table as CSV, deterministically (fixed float format) and atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.15g", lineterminator="\n")
    return path


def read_results(
    build_dir: str | Path, stage: str, subjects: list[str], suffix: str = ""
) -> pd.DataFrame:
    """Concatenate one stage's per-subject result tables (subject IDs kept as strings)."""
    import pandas as pd

    frames = []
    for s in subjects:
        p = result_path(build_dir, stage, s, suffix)
        if not p.is_file():
            raise InputError(
                p, f"missing result of stage {stage!r} for subject {s}; run make first"
            )
        frames.append(pd.read_csv(p, dtype={"subject": str}))
    return pd.concat(frames, ignore_index=True)
