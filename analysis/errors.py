"""User-facing input errors.

Every problem with a user's input (a file, a field in it, a parameter) is raised as
:class:`InputError`, whose message is one line naming the file or field. The command-line
tools run their body through :func:`exit_status`, which prints it as ``error: <where>: <what>``
and exits with status 2; nothing else is caught, so a genuine bug still shows its traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["InputError", "AxisError", "exit_status"]


class InputError(ValueError):
    """Bad input: ``where`` names the file or field, ``what`` says what is wrong."""

    def __init__(self, where: str | Path, what: str):
        self.where = str(where)
        self.what = " ".join(str(what).split())  # always one line
        super().__init__(f"{self.where}: {self.what}")


class AxisError(ValueError):
    """The data cannot define a hinge axis (no motion, pure noise, too few samples)."""


def exit_status(
    body: Callable[[], int | None],
    *,
    also: Mapping[type[BaseException], Callable[[BaseException], str]] | None = None,
) -> int:
    """Run a command-line entry point's ``body`` and return its exit status (the one ``error:`` /
    exit-2 rule of every entry point, docs/architecture.md "Errors").

    An :class:`InputError` prints ``error: <where>: <what>`` on stderr as one line and gives 2;
    so does an exception of a type in ``also``, whose line is what its function returns. Any
    other exception propagates (a bug shows its traceback). ``body`` returning None means 0.
    """
    extra = dict(also or {})
    try:
        status = body()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except tuple(extra) as exc:  # type: ignore[misc]
        text = next(f for t, f in extra.items() if isinstance(exc, t))(exc)
        print(f"error: {' '.join(str(text).split())}", file=sys.stderr)
        return 2
    return 0 if status is None else int(status)
