"""Architecture rules of analysis/, checked on the source with ast (docs/architecture.md):

* no import cycle (module-level imports, the ones that run when a module is imported);
* no import of another module's ``_private`` name, at any nesting, and no import of a
  package-private module (``analysis.io._common``) from outside its package;
* no function longer than MAX_FUNCTION_LINES, except the cohort's physics tables named below;
* no function with more than MAX_CORE_PARAMETERS parameters in analysis/core/, or more than
  MAX_PARAMETERS elsewhere (analysis/cli.py aside): what travels together is a record;
* every module has an ``__all__`` that names only what it defines (a package's lazy
  ``__exports__`` only what its submodules define);
* analysis/io imports, of the rest of analysis, only what its docstring says;
* the complexity and import-style checks are ruff's (C90, TID252 in pyproject.toml).
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

from analysis.deps import absolute_module, import_graph, import_nodes, module_file, module_name
from analysis.layout import ROOT

#: the longest function allowed, in lines from ``def`` to its end, its docstring not counted
MAX_FUNCTION_LINES = 80

#: the cohort's physics tables: a function longer than the limit only because it is a table of
#: physical quantities (one entry per quantity), named here with the reason. Empty since the
#: cohort's trait table (analysis/cohort/world.py) was split into its groups.
PHYSICS_TABLES: dict[tuple[str, str], str] = {}


def _sources() -> list[Path]:
    return sorted((ROOT / "analysis").rglob("*.py"))


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (module -> modules it imports), or None."""
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as exc:
        return exc.args[1]
    return None


def test_cycle_finder_finds_a_cycle():
    cycle = _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}})
    assert cycle is not None and set(cycle) == {"a", "b", "c"}
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles():
    graph = import_graph(ROOT, module_level=True)
    graph = {m: {d for d in deps if d != m} for m, deps in graph.items()}  # pkg: own names
    assert len(graph) > 50
    assert _cycle(graph) is None


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_module_owner(module: str) -> str | None:
    """For ``analysis.io._common`` the package it is private to (``analysis.io``), else None."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if _is_private(part):
            return ".".join(parts[:i])
    return None


def _private_uses(tree: ast.Module, rel: str) -> list[str]:
    """``file:line: what`` for every private name or private module the file ``rel`` uses."""
    me = module_name(rel)
    is_pkg = rel.endswith("__init__.py")
    my_pkg = me if is_pkg else me.rpartition(".")[0]
    problems, module_aliases = [], {}
    for node in import_nodes(tree):
        if isinstance(node, ast.Import):
            named = [(a.name, None, a.asname) for a in node.names]
        else:
            base = absolute_module(node, me, is_pkg)
            named = [(base, a.name, a.asname) for a in node.names]
        for module, name, asname in named:
            if not module.startswith("analysis"):
                continue
            full = f"{module}.{name}" if name else module
            is_module = module_file(full, ROOT) is not None
            if name and _is_private(name) and not is_module:
                problems.append(f"{rel}:{node.lineno}: imports private name {name} of {module}")
            used = full if is_module else module
            owner = _private_module_owner(used)
            if owner is not None and not (my_pkg == owner or my_pkg.startswith(owner + ".")):
                problems.append(f"{rel}:{node.lineno}: imports {used}, private to {owner}")
            if is_module:
                module_aliases[asname or (name or module.split(".")[0])] = full
    for node in ast.walk(tree):  # module._private attribute access
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in module_aliases
            and _is_private(node.attr)
            and module_aliases[node.value.id] != me
        ):
            problems.append(
                f"{rel}:{node.lineno}: uses private {module_aliases[node.value.id]}.{node.attr}"
            )
    return list(dict.fromkeys(problems))  # one line per statement and module


def test_private_rule_sees_violations():
    src = (
        "from analysis.io._common import MarkerData\n"
        "from analysis.core.axis.pca import _helper\n"
        "def f():\n    from analysis.io import c3d\n    return c3d._private_thing\n"
    )
    problems = _private_uses(ast.parse(src), "analysis/core/probe.py")
    assert len(problems) == 3
    assert (
        "analysis/core/probe.py:1: imports analysis.io._common, private to analysis.io" in problems
    )
    assert any("private name _helper" in p for p in problems)
    assert any(":5: uses private analysis.io.c3d._private_thing" in p for p in problems)
    # a package's own modules may use its private module
    assert _private_uses(ast.parse(src.splitlines()[0]), "analysis/io/probe.py") == []


def test_no_private_imports():
    problems = [p for path in _sources() for p in _private_uses(_tree(path), _rel(path))]
    assert problems == []


def _function_lengths():
    for path in _sources():
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                first = node.body[0]
                if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                    if isinstance(first.value.value, str):
                        n -= first.end_lineno - first.lineno + 1
                yield _rel(path), node.name, node.lineno, n


def test_functions_are_short():
    too_long = {
        (rel, name): f"{rel}:{line} {name}: {n} lines"
        for rel, name, line, n in _function_lengths()
        if n > MAX_FUNCTION_LINES
    }
    unexpected = {k: v for k, v in too_long.items() if k not in PHYSICS_TABLES}
    assert unexpected == {}, f"functions over {MAX_FUNCTION_LINES} lines"


def test_allow_lists_name_existing_long_functions():
    """An entry whose function is gone or short again must leave its list."""
    lengths = {(rel, name): n for rel, name, _, n in _function_lengths()}
    stale = {k for k in PHYSICS_TABLES if lengths.get(k, 0) <= MAX_FUNCTION_LINES}
    assert stale == set()
    assert all(len(why) > 40 for why in PHYSICS_TABLES.values())


def test_ruff_checks_complexity_and_bans_relative_imports():
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["ruff"]
    lint = cfg["lint"]
    assert {"C90", "TID252"} <= set(lint["select"])
    assert lint["mccabe"]["max-complexity"] <= 10
    assert lint["flake8-tidy-imports"]["ban-relative-imports"] == "all"


def test_no_complexity_exemptions():
    """Every analysis/ function is within ruff's complexity limit: no per-file C901 ignore."""
    import tomllib

    lint = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["ruff"][
        "lint"
    ]
    assert [f for f, rules in lint["per-file-ignores"].items() if "C901" in rules] == []


def test_test_files_named_in_the_code_and_docs_exist():
    """A module docstring or a document that points to ``tests/....py`` points to a file that
    is there (the redesign moved the tests into packages; stale pointers mislead)."""
    import re
    import subprocess

    files = subprocess.run(
        ["git", "ls-files", "analysis", "docs", "README.md", "bench", "tests"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    missing = set()
    for f in files:
        if f.endswith((".py", ".md")):
            text = (ROOT / f).read_text(encoding="utf-8")
            for ref in re.findall(r"\btests/[\w/]+\.py\b", text):
                if not (ROOT / ref).is_file():
                    missing.add(f"{f}: {ref}")
    assert not missing, sorted(missing)


def _layers() -> list[list[str]]:
    """The layer order of docs/architecture.md ("Layer order": a numbered list, lowest first,
    each item naming its packages or top-level modules in backticks)."""
    import re

    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Layer order", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        m = re.match(r"\d+\.\s+(.*)", line)
        if m:
            head = m.group(1).split(" — ", 1)[0]
            rows.append(re.findall(r"`([\w.]+)`", head))
    return rows


def _layer_of(module: str, rank: dict[str, int]) -> str:
    """The layer unit of an ``analysis`` module: its package (``analysis.io.c3d`` -> ``io``), or
    for core's sub-packages the sub-package (``analysis.core.axis.pca`` -> ``core.axis``; core's
    own modules -> ``core``), or for a top-level module its name; the package itself
    (``analysis``) -> ``analysis``."""
    parts = module.split(".")
    if parts[1:2] == ["core"] and len(parts) > 2 and (ROOT / "analysis/core" / parts[2]).is_dir():
        return "core." + parts[2]
    return parts[1] if len(parts) > 1 else "analysis"


def _upward_imports(graph: dict[str, set[str]], rank: dict[str, int]) -> list[str]:
    """``importer -> imported`` for every import of a unit on the same or a higher row."""
    problems = []
    for module, deps in sorted(graph.items()):
        mine = _layer_of(module, rank)
        for dep in sorted(deps):
            theirs = _layer_of(dep, rank)
            if theirs != mine and rank[theirs] >= rank[mine]:
                problems.append(f"{module} ({mine}, row {rank[mine] + 1}) imports {dep} "
                                f"({theirs}, row {rank[theirs] + 1})")  # fmt: skip
    return problems


def test_layer_rule_sees_violations():
    rank = {"analysis": 0, "errors": 0, "core.kinematics": 1, "core.axis": 2, "core": 3,
            "io": 4, "stages": 5, "report": 5}  # fmt: skip
    graph = {
        "analysis.core.axis.pca": {"analysis.io.c3d", "analysis.errors"},
        "analysis.io.c3d": {"analysis.core.axis.pca"},
        "analysis.stages.common": {"analysis.report.figures"},
        "analysis.core.kinematics.rotations": {"analysis.core.axis.seel"},
        "analysis.core.flexion": {"analysis.core.options", "analysis.core.axis.pca"},
    }
    problems = _upward_imports(graph, rank)
    assert len(problems) == 3, problems
    assert problems[0].startswith("analysis.core.axis.pca (core.axis, row 3) imports analysis.io")
    assert problems[1].startswith("analysis.core.kinematics.rotations (core.kinematics, row 2)")
    assert "analysis.report.figures (report, row 6)" in problems[2]


def test_imports_follow_the_layer_order():
    """Every module imports only from its own package and the rows below it in
    docs/architecture.md's "Layer order" (which names every package and top-level module)."""
    rows = _layers()
    rank = {unit: i for i, row in enumerate(rows) for unit in row}
    graph = import_graph(ROOT, module_level=False)
    units = {_layer_of(m, rank) for m in graph}
    assert units - set(rank) == set(), "units missing from docs/architecture.md's layer order"
    assert set(rank) - units == set(), "layer order names units that do not exist"
    assert _upward_imports(graph, rank) == []


# ------------------------------------------------------------------------ parameter counts
#: the most parameters a function in analysis/core/ may take, and elsewhere in analysis/
#: (analysis/cli.py, whose argparse wiring is exempt, aside): what travels together is a
#: record (analysis/core/kinematics/segments.py: PairedSegments, the thresholds records)
MAX_CORE_PARAMETERS = 7
MAX_PARAMETERS = 8
PARAMETER_EXEMPT = {"analysis/cli.py"}


def _n_parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Every argument: positional-only, positional, keyword-only, ``*args`` and ``**kwargs``
    (one each); a method's ``self`` / ``cls`` not counted."""
    a = node.args
    positional = a.posonlyargs + a.args
    n = len(positional) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
    return n - (1 if positional and positional[0].arg in ("self", "cls") else 0)


def _too_many_parameters(tree: ast.Module, rel: str) -> list[str]:
    """``file:line name: n > limit`` for every function of ``rel`` over its limit."""
    if rel in PARAMETER_EXEMPT:
        return []
    limit = MAX_CORE_PARAMETERS if rel.startswith("analysis/core/") else MAX_PARAMETERS
    return [
        f"{rel}:{node.lineno} {node.name}: {_n_parameters(node)} > {limit} parameters"
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and _n_parameters(node) > limit
    ]


def test_parameter_rule_sees_violations():
    src = (
        "def ok(a, b, c, d, e, f, g):\n    pass\n"
        "def eight(a, b, c, d, e, f, g, *, h=1):\n    pass\n"
        "def star(a, *args, **kwargs):\n    pass\n"
        "class C:\n    def m(self, a, b, c, d, e, f, g, h):\n        pass\n"
        "def nine(a, b, /, c, d, *e, f, g, h, **i):\n    pass\n"
    )
    core = _too_many_parameters(ast.parse(src), "analysis/core/probe.py")
    assert sorted(p.split(" ")[1] for p in core) == ["eight:", "m:", "nine:"]
    assert any(p.endswith("nine: 9 > 7 parameters") for p in core)
    other = _too_many_parameters(ast.parse(src), "analysis/stages/probe.py")
    assert [p.split(" ")[1] for p in other] == ["nine:"]
    assert _too_many_parameters(ast.parse(src), "analysis/cli.py") == []
    star = ast.parse(src).body[2]
    assert _n_parameters(star) == 3


def test_functions_take_few_parameters():
    problems = [p for path in _sources() for p in _too_many_parameters(_tree(path), _rel(path))]
    assert problems == [], "use a record for what travels together:\n" + "\n".join(problems)


# ------------------------------------------------------------------------------- __all__
def _top_level_names(tree: ast.Module) -> set[str]:
    """Names a module binds at its top level (definitions, assignments, imports), also inside
    top-level ``if`` / ``try`` blocks."""
    names: set[str] = set()
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                names |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.If | ast.Try):
            todo += node.body + node.orelse + getattr(node, "finalbody", [])
            todo += [s for h in getattr(node, "handlers", []) for s in h.body]
    return names


def _all_problems(tree: ast.Module, rel: str) -> list[str]:
    """What is wrong with the ``__all__`` of module ``rel``: missing, not a literal list of
    strings (or, in a package ``__init__``, ``sorted(__exports__)`` of a literal dict), or
    naming what the module does not define."""
    value = next(
        (
            n.value
            for n in tree.body
            if isinstance(n, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "__all__" for t in n.targets)
        ),
        None,
    )
    if value is None:
        return [f"{rel}: no __all__"]
    if isinstance(value, ast.Call) and ast.unparse(value) == "sorted(__exports__)":
        exports = next(
            (
                n.value
                for n in tree.body
                if isinstance(n, ast.Assign)
                and any(isinstance(t, ast.Name) and t.id == "__exports__" for t in n.targets)
            ),
            None,
        )
        if not isinstance(exports, ast.Dict):
            return [f"{rel}: __all__ = sorted(__exports__) without a literal __exports__ dict"]
        package = Path(rel).parent
        out = []
        for k, v in zip(exports.keys, exports.values, strict=True):
            name, sub = ast.literal_eval(k), ast.literal_eval(v)
            path = ROOT / package / (sub.replace(".", "/") + ".py")
            if not path.is_file():
                path = ROOT / package / sub.replace(".", "/") / "__init__.py"
            if not path.is_file() or name not in _top_level_names(_tree(path)):
                out.append(f"{rel}: __exports__ names {name!r}, not defined in {sub}")
        return out
    try:
        names = ast.literal_eval(value)
    except ValueError:
        return [f"{rel}: __all__ is not a literal list"]
    if not isinstance(names, list | tuple) or not all(isinstance(n, str) for n in names):
        return [f"{rel}: __all__ is not a list of strings"]
    defined = _top_level_names(tree)
    return [
        f"{rel}: __all__ names {n!r}, which it does not define" for n in names if n not in defined
    ]


def test_all_rule_sees_violations():
    assert _all_problems(ast.parse("x = 1\n"), "analysis/p.py") == ["analysis/p.py: no __all__"]
    src = "import numpy as np\nfrom a import b\n__all__ = ['f', 'C', 'np', 'b', 'gone']\n"
    src += "def f():\n    pass\nclass C:\n    pass\n"
    assert _all_problems(ast.parse(src), "analysis/p.py") == [
        "analysis/p.py: __all__ names 'gone', which it does not define"
    ]
    lazy = "__exports__ = {'knee_flexion': 'flexion', 'nowhere': 'flexion'}\n"
    lazy += "__all__ = sorted(__exports__)\n"
    assert _all_problems(ast.parse(lazy), "analysis/core/__init__.py") == [
        "analysis/core/__init__.py: __exports__ names 'nowhere', not defined in flexion"
    ]
    assert _all_problems(ast.parse("__all__ = names()\n"), "analysis/p.py") == [
        "analysis/p.py: __all__ is not a literal list"
    ]


def test_every_module_has_a_true_all():
    problems = [p for path in _sources() for p in _all_problems(_tree(path), _rel(path))]
    assert problems == [], "\n".join(problems)


def test_io_imports_only_what_its_docstring_says():
    """analysis/io/__init__.py: of the rest of analysis, io imports errors, files, params and
    core.sensors only."""
    allowed = ("analysis.errors", "analysis.files", "analysis.params", "analysis.core.sensors")
    seen = set()
    for path in sorted((ROOT / "analysis" / "io").rglob("*.py")):
        rel = _rel(path)
        for node in import_nodes(_tree(path)):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            else:
                mods = [absolute_module(node, module_name(rel), rel.endswith("__init__.py"))]
            seen |= {
                m for m in mods if m.startswith("analysis") and not m.startswith("analysis.io")
            }
    bad = {m for m in seen if not any(m == a or m.startswith(a + ".") for a in allowed)}
    assert seen and not bad, sorted(bad)
