"""The factorial design: factors, levels, blocks and cells (``params/factorial.yaml``).

Paper sec. 4.3: "the predictors of the linear model were not varied as factors in the
observational experiment ... follow-on factorial studies could explore error dependence over a
wider parameter space". Here they are varied, in the generator that owns them.

A *design* (``designs.<name>`` of the parameters file) is a list of *blocks*; each block is a
full factorial over the factors it lists (``block: {factor: [levels], ...}``, or
``block: {factors: {...}, orientations: [...]}`` to estimate that block with fewer orientation
sources), every other factor at its default level, crossed with ``replicates`` simulated
subjects. The design as a whole is therefore a fractional
factorial: main effects and two-way interactions are estimable within a block, not across
blocks (documented in the file). Cells are numbered in file order (block, then the factors'
product in the listed order, the last factor fastest, then the replicate): ``cell_index``.

Seeds: cell ``i`` draws every trial-level random number (placement slippage, motion,
instruments, filter) from ``SeedSequence(design_seed, spawn_key=(i,))``; replicate ``r`` is
subject ``Y<r>`` of the cohort drawn with the world seed ``design_seed`` (the same simulated
person in every cell, a random block factor, so the paper's random-intercept model can be
refitted). The same design therefore gives the same bytes, whatever runs it.

The orientation sources are not simulation factors: every cell's recording is estimated with
each name of :data:`analysis.core.sensors.orientation.ORIENTATIONS` listed in ``orientations`` ("all" =
every option the estimation path offers, so a new option is picked up without code changes).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import InputError
from analysis.params import check as check_params

__all__ = [
    "FACTORS",
    "MOTIONS",
    "Cell",
    "Design",
    "load_design",
    "cells",
    "cell_seed",
    "fingerprint",
]

MOTIONS = ("tug", "walk", "sts")

#: every factor: (description with unit, default level; None = as drawn for the subject)
FACTORS: dict[str, tuple[str, object]] = {
    "alpha_T_deg": ("thigh circumferential placement, deg (0 lateral, 90 anterior; eq. 5)", None),
    "alpha_S_deg": ("shank circumferential placement, deg (0 lateral, 90 anterior)", None),
    "sta_scale": ("x the soft-tissue artefact of both housings (1 = literature values)", 1.0),
    "wl_thigh": ("thigh width-to-length ratio W/L (sec. 3.4)", None),
    "mag_scale": ("x every magnetic disturbance of the room (0 = Earth field only)", 1.0),
    "motion": ("the task: tug (Timed Up and Go), walk (level walking), sts (sit-to-stand)", "tug"),
    "tau_acc_s": ("onboard filter accelerometer time constant tauAcc, s (None: VQF's 3 s)", None),
    "gyro_bias_sd_deg_s": ("turn-on gyroscope bias SD per axis, deg/s", None),
    "bias_scope": ("turn-on bias drawn per session or per trial", None),
    "warmup_s": ("onboard filter lead-in before the recording, s", None),
    "shank_sta_gain": ("x the shank housing's soft-tissue artefact", 1.0),
    "thigh_ml_rot_deg": (
        "thigh housing rotation about the medio-lateral axis at 60 deg of "
        "knee flexion, deg (None: the cohort's)",
        None,
    ),
    "thigh_anterior_gain": ("thigh STA site gain g: x (1 + g sin^2 alpha_T)", None),
}


@dataclass(frozen=True)
class Cell:
    """One cell: its index, block, replicate (subject ``Y<replicate>``) and factor levels."""

    index: int
    block: str
    replicate: int
    levels: tuple  # ((factor, level), ...) of every factor, in FACTORS order

    def level(self, name: str):
        """The level of factor ``name`` in this cell."""
        return dict(self.levels)[name]


@dataclass(frozen=True)
class Design:
    """A design of ``params/factorial.yaml``: name, seed, trial, orientations, replicates,
    blocks ``((block, ((factor, (level, ...)), ...)), ...)`` and the orientation sources of
    each block that names its own (``block_orientations``, ``((block, (name, ...)), ...)``)."""

    name: str
    design_seed: int
    trial: int
    orientations: tuple
    replicates: int
    blocks: tuple
    description: str = ""
    block_orientations: tuple = ()

    def orientations_of(self, block: str) -> tuple:
        """The orientation sources a block's cells are estimated with."""
        return dict(self.block_orientations).get(block, self.orientations)


def _check_levels(name: str, levels, where: str) -> tuple:
    if name not in FACTORS:
        raise InputError(where, f"unknown factor {name!r} (known: {', '.join(FACTORS)})")
    if not isinstance(levels, list) or not levels:
        raise InputError(where, "expected a non-empty list of levels")
    for v in levels:
        ok = (
            v in MOTIONS
            if name == "motion"
            else v in ("session", "trial")
            if name == "bias_scope"
            else (
                isinstance(v, int | float)
                and not isinstance(v, bool)
                and v >= (-1.0 if "gain" in name else 0.0)
            )
        )
        if not ok:
            raise InputError(where, f"bad level {v!r}")
    return tuple(levels)


def _orientations(value, where: str) -> tuple:
    if value == "all":
        return tuple(ORIENTATIONS)
    if not isinstance(value, list) or not value or any(v not in ORIENTATIONS for v in value):
        raise InputError(where, f"expected 'all' or a list of {', '.join(ORIENTATIONS)}")
    return tuple(value)


def _read(path: Path) -> dict:
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise InputError(path, f"not valid YAML: {str(exc).splitlines()[0]}") from exc
    # the one validation mechanism of the parameters files: params/schema/factorial.schema.json
    return check_params(raw, "factorial", path)


def _block(b: str, spec, where: str):
    """One block: ``(name, ((factor, levels), ...))`` and its own orientations or None."""
    if not isinstance(spec, dict) or not spec:
        raise InputError(where, "expected {factor: [levels]} or {factors: ..., orientations: ...}")
    own = None
    if "factors" in spec:
        if set(spec) - {"factors", "orientations"}:
            raise InputError(where, "a block with 'factors' takes only 'orientations' besides")
        own = _orientations(spec.get("orientations", "all"), f"{where}.orientations")
        spec = spec["factors"]
    factors = tuple((f, _check_levels(f, lv, f"{where}.{f}")) for f, lv in spec.items())
    return (str(b), factors), own


def load_design(path: str | Path, name: str = "default") -> Design:
    """Read design ``name`` of a factorial parameters file (see the module docstring).

    Raises a one-line :class:`InputError` naming ``file:key`` for a missing design, an unknown
    factor, a bad level, too many replicates (at most 15: subjects Y1..Y15 of the cohort).
    """
    path = Path(path)
    raw = _read(path)
    designs = raw["designs"]
    if not isinstance(designs, dict) or name not in designs:
        raise InputError(f"{path}:designs.{name}", f"no such design (have: {', '.join(designs)})")
    d = designs[name]
    where = f"{path}:designs.{name}"
    reps = d.get("replicates")
    if not isinstance(reps, int) or not 1 <= reps <= 15:
        raise InputError(f"{where}.replicates", "expected an integer 1..15 (subjects Y1..Y15)")
    if not isinstance(d.get("blocks"), dict) or not d["blocks"]:
        raise InputError(f"{where}.blocks", "expected a mapping block -> {factor: [levels]}")
    blocks, own = [], []
    for b, spec in d["blocks"].items():
        block, orient = _block(b, spec, f"{where}.blocks.{b}")
        blocks.append(block)
        if orient is not None:
            own.append((block[0], orient))
    return Design(
        name,
        int(raw["design_seed"]),
        int(raw["trial"]),
        _orientations(raw["orientations"], f"{path}:orientations"),
        reps,
        tuple(blocks),
        str(d.get("description", "")),
        tuple(own),
    )


def cells(design: Design) -> list[Cell]:
    """All cells of a design, in ``cell_index`` order (module docstring)."""
    out: list[Cell] = []
    for block, factors in design.blocks:
        names = [f for f, _ in factors]
        for combo in itertools.product(*(lv for _, lv in factors)):
            chosen = dict(zip(names, combo, strict=True))
            levels = tuple((f, chosen.get(f, FACTORS[f][1])) for f in FACTORS)
            for r in range(1, design.replicates + 1):
                out.append(Cell(len(out), block, r, levels))
    return out


def cell_seed(design: Design, index: int) -> int:
    """The integer seed of cell ``index``: ``SeedSequence(design_seed, spawn_key=(index,))``."""
    ss = np.random.SeedSequence(design.design_seed, spawn_key=(int(index),))
    return int(ss.generate_state(1, np.uint64)[0])


def fingerprint(design: Design, cohort_params: dict, world_params: dict, sources: list) -> str:
    """sha256 of everything a cell's numbers depend on: the design, both cohort parameter
    sets and the source files of the code that computes a cell (``sources``: paths)."""
    h = hashlib.sha256()
    h.update(json.dumps(asdict(design), sort_keys=True, default=str).encode())
    h.update(json.dumps(cohort_params, sort_keys=True, default=str).encode())
    h.update(json.dumps(world_params, sort_keys=True, default=str).encode())
    for p in sorted(str(s) for s in sources):
        h.update(Path(p).read_bytes())
    return h.hexdigest()
