"""The examples in the docstrings of the public API run and hold (``make test`` runs them).

Each module below carries doctests (real examples whose printed results are checked); a
module whose examples fail, or that has none left, fails here.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

#: the modules whose docstrings hold examples
DOCTEST_MODULES = (
    "analysis.exports",
    "analysis.cli",
    "analysis.core.axis.pca",
    "analysis.core.kinematics.filtering",
    "analysis.core.kinematics.geometry",
    "analysis.core.kinematics.rotations",
    "analysis.core.kinematics.segments",
    "analysis.core.kinematics.vertical",
    "analysis.core.options",
    "analysis.notebook",
)


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    result = doctest.testmod(module, optionflags=flags, verbose=False, report=True)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
