"""A package's public names, imported on first use (PEP 562 module ``__getattr__``).

A package ``__init__`` states its public names as a literal ``__exports__ = {name:
submodule}`` and calls :func:`lazy_exports`; ``from analysis.core import knee_flexion`` then
imports ``analysis.core.flexion`` only, not the whole package. ``analysis/deps.py`` reads the
same literal, so a make rule depends on exactly the module that defines the name.

>>> import analysis.core.axis as axis
>>> axis.pca_axes.__module__
'analysis.core.axis.pca'
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, exports: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` whose public ``name`` lives in
    ``package.<exports[name]>`` (a dotted path below the package). The value is cached in the
    package's namespace, so each name is looked up once."""

    def __getattr__(name: str) -> object:
        sub = exports.get(name)
        if sub is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{sub}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
