"""analysis.deps: make dependencies from the import graph, on a small package made here and on
the compendium's own entry points."""

from __future__ import annotations

import json
import textwrap

import pytest

from analysis import deps
from analysis.errors import InputError
from analysis.layout import ROOT


def _tree(root, files: dict[str, str]):
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text), encoding="utf-8")


@pytest.fixture
def pkg(tmp_path):
    _tree(
        tmp_path,
        {
            "analysis/__init__.py": "",
            "analysis/errors.py": "",
            "analysis/a/__init__.py": "",
            "analysis/a/x.py": "from analysis.a import y\nfrom analysis.errors import InputError\n",
            "analysis/a/y.py": "def f():\n    import analysis.b.z  # function-local: still runs\n",
            "analysis/a/rel.py": "from . import y\nfrom ..b import z\n",
            "analysis/b/__init__.py": "from analysis.b.w import thing\n",
            "analysis/b/w.py": "thing = 1\n",
            "analysis/b/z.py": "import numpy\n",
            "analysis/b/__main__.py": "from analysis.a.x import *\n",
            "analysis/unused.py": "",
            "nb.ipynb": json.dumps(
                {
                    "cells": [
                        {"cell_type": "markdown", "source": ["import analysis.unused"]},
                        {
                            "cell_type": "code",
                            "source": ["%matplotlib inline\n", "from analysis.a import x\n"],
                        },
                        {"cell_type": "code", "source": "!ls\nimport numpy as np"},
                    ]
                }
            ),
        },
    )
    return tmp_path


def test_closure_follows_imports_packages_and_function_local_imports(pkg):
    assert deps.run_module_files("analysis.a.x", pkg) == [
        "analysis/__init__.py",
        "analysis/a/__init__.py",
        "analysis/a/x.py",
        "analysis/a/y.py",
        "analysis/b/__init__.py",  # the package of z runs first, and imports w
        "analysis/b/w.py",
        "analysis/b/z.py",
        "analysis/errors.py",
    ]


def test_an_edited_module_is_read_again_in_the_same_process(pkg):
    """Parses are kept per file version (modification time and size), so an edit between two
    closures of one process is seen."""
    before = deps.run_module_files("analysis.a.x", pkg)
    assert "analysis/unused.py" not in before
    (pkg / "analysis/a/y.py").write_text("import analysis.unused\n", encoding="utf-8")
    after = deps.run_module_files("analysis.a.x", pkg)
    assert "analysis/unused.py" in after and "analysis/b/z.py" not in after


def test_relative_imports_resolve(pkg):
    files = deps.run_module_files("analysis.a.rel", pkg)
    assert "analysis/a/y.py" in files and "analysis/b/z.py" in files


def test_python_m_package_runs_its_main(pkg):
    files = deps.run_module_files("analysis.b", pkg)
    assert "analysis/b/__main__.py" in files and "analysis/a/x.py" in files
    assert "analysis/unused.py" not in files


def test_notebook_code_cells_only_magics_ignored(pkg):
    files = deps.notebook_files(pkg / "nb.ipynb", pkg)
    assert "analysis/a/x.py" in files and "analysis/unused.py" not in files


def test_import_of_a_missing_module_names_file_and_line(pkg):
    (pkg / "analysis" / "bad.py").write_text("import os\nfrom analysis.nothere import q\n")
    with pytest.raises(InputError) as exc:
        deps.run_module_files("analysis.bad", pkg)
    assert exc.value.where == "analysis/bad.py:2" and "analysis.nothere" in exc.value.what


def test_module_level_graph_skips_function_bodies(pkg):
    g = deps.import_graph(pkg, module_level=True)
    assert g["analysis.a.y"] == set()
    assert deps.import_graph(pkg, module_level=False)["analysis.a.y"] == {"analysis.b.z"}
    assert g["analysis.b"] == {"analysis.b.w"}


def test_deps_makefile_variables(pkg, tmp_path, monkeypatch):
    text = deps.deps_makefile(["analysis.b"], [pkg / "nb.ipynb"], "analysis.a.y", pkg)
    assert "PYDEPS_analysis.b :=" in text and "NBDEPS_nb :=" in text
    nb_block = text.split("NBDEPS_nb :=")[1].split("\n\n")[0]
    # the notebook rule depends on what the notebook imports and on the runner
    assert "analysis/a/x.py" in nb_block and "analysis/a/y.py" in nb_block
    sources = text.split("DEPS_SOURCES :=")[1]
    assert "nb.ipynb" in sources and "analysis/unused.py" not in sources
    out = tmp_path / "out" / "deps.mk"
    monkeypatch.chdir(pkg)  # main() reads the tree it runs in
    assert deps.main(["--out", str(out), "--modules", "analysis.b"]) == 0
    assert "PYDEPS_analysis.b :=" in out.read_text()
    assert deps.main(["--out", str(out), "--modules", "analysis.nothere"]) == 2


def test_opensim_rules_depend_on_their_own_step_only():
    """The IK rule does not run the scaling code, and the scaling rule not the IK code."""
    ik = deps.run_module_files("analysis.opensim.stage_ik", ROOT)
    scale = deps.run_module_files("analysis.opensim.stage_scale", ROOT)
    assert "analysis/opensim/ik.py" in ik and "analysis/opensim/scale.py" not in ik
    assert "analysis/opensim/scale.py" in scale
    assert "analysis/opensim/ik.py" not in scale, (
        "analysis/opensim/scale.py imports analysis/opensim/ik.py: editing the IK reruns scaling"
    )


def test_cohort_rule_runs_the_generator():
    files = deps.run_module_files("analysis.cohort", ROOT)
    assert {"analysis/cohort/__main__.py", "analysis/cohort/tug.py"} <= set(files)
    assert not any(f.startswith(("analysis/stages/", "analysis/opensim/")) for f in files)


def test_a_module_declares_the_data_files_it_reads(tmp_path):
    _tree(
        tmp_path,
        {
            "analysis/__init__.py": "",
            "analysis/reader.py": '__data_files__ = ["conf/*.json"]\n',
            "analysis/user.py": "from analysis import reader\n",
            "conf/a.json": "{}",
            "conf/b.json": "{}",
            "conf/ignored.txt": "",
        },
    )
    files = deps.run_module_files("analysis.user", tmp_path)
    assert "conf/a.json" in files and "conf/b.json" in files
    assert "conf/ignored.txt" not in files
    # the compendium's own parameters module: every rule that validates a file depends on
    # the schemas it validates against
    own = deps.run_module_files("analysis.params", ROOT)
    assert "params/schema/subject.schema.json" in own
