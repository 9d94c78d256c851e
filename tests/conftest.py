"""Fixtures shared by the whole test suite, and the order in which pytest-xdist hands out files.

``make test`` runs the suite on ``JOBS`` pytest-xdist workers with ``--dist loadfile``: every
test file goes whole to one worker, so a module-scoped fixture is still built once. Session
fixtures are built once per worker (once in a plain ``pytest`` run).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from tests.synthetic import make_hinge


@pytest.fixture
def synthetic_hinge():
    """The shared exact-hinge builder, :func:`tests.synthetic.make_hinge` (call it with the
    activity, duration, rate, seed, mounts and sensor offsets a test needs)."""
    return make_hinge


@pytest.fixture(scope="session")
def synthetic_cohort(tmp_path_factory):
    """Recordings of the embedded synthetic cohort (``params/cohort.yaml``, its static trials
    included), generated once per session for each ``(subjects, trials)`` asked for:
    ``synthetic_cohort(["Y1", "Y2"], [6])`` returns the path of its ``data-manifest.csv``,
    beside the folder ``synthetic/`` that the manifest's relative paths point into.

    Shared by every test that asks for the same recordings, so they are read-only: a test that
    changes a file copies the folder (``shutil.copytree(manifest.parent, tmp_path / ...)``)
    first. The generator writes the same bytes for a trial whatever else it generates
    (tests/cohort/test_generate.py), so a subset is the full cohort's files.
    """
    from analysis.cohort.generate import GenerateRun, generate_cohort, load_params
    from analysis.layout import PARAMS_DIR, ROOT

    made: dict[tuple[tuple[str, ...], tuple[int, ...]], Path] = {}

    def recordings(subjects, trials) -> Path:
        key = (tuple(subjects), tuple(int(t) for t in trials))
        if key not in made:
            root = tmp_path_factory.mktemp("cohort")
            manifest = root / "data-manifest.csv"
            generate_cohort(
                load_params(PARAMS_DIR / "cohort.yaml"),
                root / "synthetic",
                manifest,
                list(key[0]),
                list(key[1]),
                run=GenerateRun(jobs=1, progress=False, root=ROOT),
            )
            made[key] = manifest
        return made[key]

    return recordings


def _file(item: pytest.Item) -> str:
    return item.nodeid.split("::")[0]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """The order in which pytest-xdist workers are handed the test files (``make test`` passes
    ``--no-loadscope-reorder``, so this order is kept): the files that run the notebook chain
    (marked ``smoke``, minutes each) first, so that they start at once, then the other files by
    their number of tests, most first (pytest-xdist's own order), so that no long file is left
    for the end while the other worker idles. A plain run keeps pytest's order."""
    if not hasattr(config, "workerinput"):
        return
    size = Counter(_file(item) for item in items)
    chain = {_file(item) for item in items if item.get_closest_marker("smoke") is not None}
    items.sort(key=lambda item: (_file(item) not in chain, -size[_file(item)]))
