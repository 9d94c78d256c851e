"""Tests of the factorial design file and its cells (analysis/factorial/design.py)."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest

from analysis.core.sensors.orientation import ORIENTATIONS
from analysis.errors import InputError
from analysis.factorial.design import FACTORS, cell_seed, cells, fingerprint, load_design
from analysis.layout import ROOT

PARAMS = ROOT / "params" / "factorial.yaml"


def test_default_design_cells_are_the_blocks_full_factorials():
    d = load_design(PARAMS, "default")
    cs = cells(d)
    expect = sum(
        int(np.prod([len(lv) for _, lv in factors])) * d.replicates for _, factors in d.blocks
    )
    assert len(cs) == expect and [c.index for c in cs] == list(range(expect))
    assert d.orientations == tuple(ORIENTATIONS)  # "all": every option of the estimation path
    # within a block every combination appears once per replicate
    name, factors = d.blocks[0]
    names = [f for f, _ in factors]
    combos = [tuple(c.level(f) for f in names) for c in cs if c.block == name and c.replicate == 1]
    assert combos == list(itertools.product(*(lv for _, lv in factors)))
    # factors a block does not list stay at their defaults
    c0 = cs[0]
    for f, (_, default) in FACTORS.items():
        if f not in names:
            assert c0.level(f) == default


def test_full_design_is_large_and_seeds_are_distinct_and_fixed():
    d = load_design(PARAMS, "full")
    cs = cells(d)
    assert len(cs) >= 20000
    seeds = [cell_seed(d, c.index) for c in cs[:2000]]
    assert len(set(seeds)) == len(seeds)
    # the seed is SeedSequence(design_seed, spawn_key=(index,)): independent of anything else
    ss = np.random.SeedSequence(d.design_seed, spawn_key=(123,))
    assert cell_seed(d, 123) == int(ss.generate_state(1, np.uint64)[0])


def test_fingerprint_follows_design_and_parameters(tmp_path):
    d = load_design(PARAMS, "tiny")
    src = tmp_path / "x.py"
    src.write_text("a = 1\n")
    a = fingerprint(d, {"seed": 1}, {"w": 2}, [src])
    assert a == fingerprint(d, {"seed": 1}, {"w": 2}, [src])
    assert a != fingerprint(d, {"seed": 2}, {"w": 2}, [src])
    src.write_text("a = 2\n")
    assert a != fingerprint(d, {"seed": 1}, {"w": 2}, [src])


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda r: r["designs"]["tiny"]["blocks"]["tiny"].update(bogus=[1]), "blocks.tiny.bogus"),
        (lambda r: r["designs"]["tiny"]["blocks"]["tiny"].update(motion=["jog"]), "motion"),
        (lambda r: r["designs"]["tiny"].update(replicates=40), "replicates"),
        (lambda r: r.update(orientations=["compass"]), "orientations"),
        (lambda r: r.pop("design_seed"), "design_seed"),
    ],
)
def test_bad_design_one_line_error(tmp_path, edit, where):
    import yaml

    raw = yaml.safe_load(PARAMS.read_text())
    raw = copy.deepcopy(raw)
    edit(raw)
    bad = tmp_path / "f.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(InputError) as err:
        load_design(bad, "tiny")
    assert where in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(InputError, match="no such design"):
        load_design(PARAMS, "nonexistent")
