"""What the two manifest-driven OpenSim make rules share (paper section 3.3).

The rules themselves are :mod:`analysis.opensim.stage_scale` (scale the generic model to a
subject's static trial) and :mod:`analysis.opensim.stage_ik` (inverse kinematics of the
subject's trials). They are two modules, not two sub-commands of one, so that each make rule
depends on exactly the code it runs (:mod:`analysis.deps`): editing the IK reruns the IK
rules only, editing the scaling reruns the scaling and what follows from it. This module
imports neither.

Both rules look their inputs up in the data manifest, so they run on a user's own data as
on the embedded cohort. Bad input: one line on stderr naming the file or field, exit status
2; an OpenSim failure: one line, exit status 1.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from analysis.errors import InputError, exit_status
from analysis.io.manifest import manifest_file, subject_info

__all__ = ["subject_mass_kg", "ik_window", "parse_trials", "run_rule"]


def subject_mass_kg(man: pd.DataFrame, subject: str) -> float | None:
    """Body mass (kg) from the manifest's subjects table (None when it has no ``mass_kg``)."""
    if manifest_file(man, "subjects") is None:
        return None
    info, path = subject_info(man, subject)
    value = info.get("mass_kg", "")
    if not value:
        return None
    try:
        return float(value)
    except ValueError:
        raise InputError(f"{path}:mass_kg", f"not a number for {subject}: {value!r}") from None


def ik_window(
    inventory: str | Path | None, trial: int, margin_s: float
) -> tuple[float | None, float | None]:
    """IK window (s, C3D clock) of ``trial``: its ingest bounds ± ``margin_s``, start ≥ 0.

    ``inventory`` is the ingest stage's table (``start_s``, ``end_s`` per trial); without it,
    or for a trial it has no bounds for, ``(None, None)`` = the whole trial.
    """
    if inventory is None:
        return None, None
    inv = pd.read_csv(inventory, dtype={"subject": str})
    row = inv[inv["trial"] == int(trial)]
    if row.empty or not (pd.notna(row.iloc[0]["start_s"]) and pd.notna(row.iloc[0]["end_s"])):
        return None, None
    start, end = float(row.iloc[0]["start_s"]) - margin_s, float(row.iloc[0]["end_s"]) + margin_s
    return max(start, 0.0), end


def parse_trials(text: str) -> list[int]:
    """``"6,7,8"`` -> ``[6, 7, 8]``; InputError naming ``--trials`` otherwise."""
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise InputError("--trials", f"not a list of integers: {text!r}") from None


def run_rule(what: str, subject: str, rule: Callable[[], Path]) -> int:
    """Run one rule for ``subject`` and turn its failure into one line on stderr.

    Prints ``<subject>: <output>`` and returns 0; InputError -> ``error: where: what``, 2;
    an OpenSim C++ exception (it arrives as RuntimeError) -> its first line, 1.
    """

    def body() -> int:
        try:
            out = rule()
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            print(f"error: {subject}: OpenSim {what} failed: {first}", file=sys.stderr)
            return 1
        print(f"{subject}: {out}")
        return 0

    return exit_status(body)
