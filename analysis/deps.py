"""Make dependencies from the import graph of ``analysis/`` (``python -m analysis.deps``).

``python -m analysis.deps --out build/make/deps.mk --modules analysis.cohort ... --runner
analysis.notebook --notebooks notebooks/*.ipynb``

Every make rule that runs Python depends on exactly the ``analysis`` source files it
imports, transitively: the module it runs, every ``analysis`` module reached through
``import`` statements (at module level or inside functions: a function-local import still
runs), and the ``__init__.py`` of every package on the way (Python executes them before the
module). The graph is read with :mod:`ast`, never by importing anything, so it is cheap and
has no side effects. Written variables (``make`` reads the file with ``include``):

``PYDEPS_<module>``
    for ``python -m <module>`` (a package's ``__main__.py`` when the module is a package);
``NBDEPS_<notebook stem>``
    for a notebook run by the papermill runner: what the notebook's code cells import plus
    what ``python -m <runner>`` imports;
``DEPS_SOURCES``
    every file read, so the Makefile can regenerate this file when one of them disappears.

Imports outside ``analysis`` (numpy, opensim, ...) are not dependencies: the pinned
environment is (the ``.venv`` stamp). Data files that a module itself reads whatever the rule
(``analysis/params.py`` reads ``params/schema/*.schema.json``) are declared by that module in a
module-level literal ``__data_files__ = ["glob", ...]`` (repository-relative globs) and become
dependencies of every rule that executes the module; data files a rule is *given*
(``params/opensim.yaml``, a subject's YAML, ``data/paper/*.csv``) stay explicit in the Makefile. An ``import analysis.x`` that names no
module is an error (the rule would fail anyway): one line naming the file and line, exit 2.
"""

from __future__ import annotations

import argparse
import ast
import functools
import json
import sys
from collections.abc import Iterable
from pathlib import Path

from analysis.errors import InputError, exit_status
from analysis.files import atomic_write_text

__all__ = [
    "PACKAGE",
    "module_file",
    "absolute_module",
    "package_exports",
    "import_nodes",
    "imported_modules",
    "module_name",
    "import_graph",
    "notebook_code",
    "closure",
    "run_module_files",
    "notebook_files",
    "declared_data_files",
    "deps_makefile",
    "main",
]

PACKAGE = "analysis"


def module_file(name: str, root: str | Path) -> Path | None:
    """Source file of module ``name`` (``analysis.x.y``) under ``root``, or None.

    A package's file is its ``__init__.py``; paths are ``root``-relative.
    """
    parts = name.split(".")
    base = Path(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if (Path(root) / cand).is_file():
            return cand
    return None


def _is_package(name: str, root: Path) -> bool:
    return (root / Path(*name.split(".")) / "__init__.py").is_file()


def absolute_module(node: ast.ImportFrom, importer: str, importer_is_package: bool) -> str:
    """The absolute module name of ``from <module> import ...`` in module ``importer``
    (resolves relative dots against the importer's package)."""
    if not node.level:
        return node.module or ""
    parts = importer.split(".")
    base = parts if importer_is_package else parts[:-1]
    base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
    return ".".join([*base, node.module] if node.module else base)


def _import_targets(
    node: ast.Import | ast.ImportFrom, importer: str, importer_is_package: bool
) -> list[tuple[str, bool]]:
    """``(module name, must exist)`` pairs that one import statement may name."""
    if isinstance(node, ast.Import):
        return [(alias.name, True) for alias in node.names]
    base = absolute_module(node, importer, importer_is_package)
    return [(base, True)] + [(f"{base}.{a.name}", False) for a in node.names if a.name != "*"]


def package_exports(name: str, root: str | Path) -> dict[str, str]:
    """The literal ``__exports__ = {public name: submodule}`` of package ``name``'s
    ``__init__.py`` (``analysis/exports.py``), as ``{public name: absolute module}``; empty
    for a module or a package without one."""
    rel = module_file(name, root)
    if rel is None or rel.name != "__init__.py":
        return {}
    tree = _source_tree(Path(root) / rel, rel.as_posix())
    for node in getattr(tree, "body", []):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__exports__" for t in node.targets
        ):
            try:
                table = ast.literal_eval(node.value)
            except ValueError:
                where = f"{rel.as_posix()}:{node.lineno}"
                raise InputError(where, "__exports__ must be a literal dict") from None
            return {k: f"{name}.{v}" for k, v in table.items()}
    return {}


def import_nodes(tree: ast.AST, module_level: bool = False) -> list[ast.Import | ast.ImportFrom]:
    """The import statements of ``tree``: all of them, or only those that run at import time
    (``module_level``: not inside a function body; class bodies and ``if``/``try`` blocks
    count)."""
    if not module_level:
        return [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import | ast.ImportFrom):
                out.append(child)
            elif not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                todo.append(child)
    return sorted(out, key=lambda n: (n.lineno, n.col_offset))


def imported_modules(
    tree: ast.AST,
    importer: str,
    root: str | Path,
    where: str,
    importer_is_package: bool = False,
    module_level: bool = False,
) -> set[str]:
    """Names of the ``analysis`` modules that the code in ``tree`` imports.

    Any nesting, or only imports run at import time (``module_level``). ``from pkg import
    name`` counts ``pkg.name`` when that is a module, else ``pkg`` (the name is an attribute
    of ``pkg``), and the module that ``pkg``'s ``__exports__`` names for it. ``where`` names
    the file in errors (:class:`InputError` for an import of a
    module that does not exist under ``root``).
    """
    root = Path(root)
    found: set[str] = set()
    for node in import_nodes(tree, module_level):
        for name, required in _import_targets(node, importer, importer_is_package):
            if name.split(".")[0] != PACKAGE:
                continue
            if module_file(name, root) is not None:
                found.add(name)
            elif required:
                raise InputError(f"{where}:{node.lineno}", f"imports {name}, which is not a module")
        if isinstance(node, ast.ImportFrom):
            # a package's lazily exported name: the module that defines it
            exports = package_exports(absolute_module(node, importer, importer_is_package), root)
            names = [a.name for a in node.names]
            found.update(v for k, v in exports.items() if k in names or "*" in names)
    return found


def module_name(rel: str | Path) -> str:
    """``analysis/io/c3d.py`` -> ``analysis.io.c3d``; a package's ``__init__.py`` -> the package."""
    parts = list(Path(rel).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: str | Path = ".", module_level: bool = True) -> dict[str, set[str]]:
    """Every module of ``analysis/`` under ``root`` -> the ``analysis`` modules it imports.

    ``module_level`` (default): only the imports that run when the module is imported, the
    edges along which an import cycle can occur.
    """
    root = Path(root)
    graph = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        rel = path.relative_to(root)
        name = module_name(rel)
        tree = _parse(path, path.read_text(encoding="utf-8"), rel.as_posix())
        is_pkg = path.name == "__init__.py"
        graph[name] = imported_modules(tree, name, root, rel.as_posix(), is_pkg, module_level)
    return graph


def _source_tree(path: Path, where: str) -> ast.AST:
    """The parsed source of a module file, parsed once per process and file version: one
    ``deps.mk`` takes some 40 closures over the same ~100 files (a file edited meanwhile has
    another modification time or size, so it is parsed again)."""
    st = path.stat()
    return _cached_tree(str(path), st.st_mtime_ns, st.st_size, where)


def _module_imports(root: Path, rel: Path, name: str, is_pkg: bool) -> frozenset[str]:
    """:func:`imported_modules` of a module file (any nesting), once per process and file
    version, like :func:`_source_tree`."""
    st = (root / rel).stat()
    return _cached_imports(str(root), rel.as_posix(), st.st_mtime_ns, st.st_size, name, is_pkg)


@functools.lru_cache(maxsize=4096)
def _cached_imports(
    root: str, rel: str, _mtime_ns: int, _size: int, name: str, is_pkg: bool
) -> frozenset[str]:
    tree = _source_tree(Path(root) / rel, rel)
    return frozenset(imported_modules(tree, name, root, rel, is_pkg))


@functools.lru_cache(maxsize=4096)
def _cached_tree(path: str, _mtime_ns: int, _size: int, where: str) -> ast.AST:
    return _parse(Path(path), Path(path).read_text(encoding="utf-8"), where)


def _parse(path: Path, text: str, where: str, first_line: int = 1) -> ast.AST:
    try:
        return ast.parse(text, filename=str(path))
    except SyntaxError as exc:
        line = (exc.lineno or 1) + first_line - 1
        raise InputError(f"{where}:{line}", f"cannot parse: {exc.msg}") from None


def notebook_code(path: str | Path) -> list[str]:
    """Source of each code cell of a notebook, IPython magics and shell lines blanked."""
    path = Path(path)
    try:
        nb = json.loads(path.read_text(encoding="utf-8"))
        cells = nb["cells"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(path, f"not a readable notebook ({type(exc).__name__})") from None
    out = []
    for cell in cells:
        if cell.get("cell_type") != "code":
            continue
        src = cell.get("source", "")
        src = "".join(src) if isinstance(src, list) else str(src)
        lines = ["" if ln.lstrip().startswith(("%", "!")) else ln for ln in src.splitlines()]
        out.append("\n".join(lines))
    return out


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def closure(entries: Iterable[str], root: str | Path) -> set[str]:
    """Every ``analysis`` module that importing ``entries`` executes (entries included).

    Each module brings its parent packages (their ``__init__``) and what it imports, to any
    depth. Raises :class:`InputError` for an entry that is not a module.
    """
    root = Path(root)
    seen: set[str] = set()
    todo = list(entries)
    for name in todo:
        if module_file(name, root) is None:
            raise InputError(name, "not a module under " + PACKAGE + "/")
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        rel = module_file(name, root)
        if rel is None:  # a parent of a checked module always exists
            continue
        is_pkg = rel.name == "__init__.py"
        todo.extend(_ancestors(name))
        todo.extend(_module_imports(root, rel, name, is_pkg) - seen)
    return seen


def run_module_files(module: str, root: str | Path) -> list[str]:
    """Files ``python -m <module>`` executes from ``analysis/`` (sorted, ``root``-relative).

    For a package that is its ``__init__.py`` and its ``__main__.py`` and what they import.
    """
    root = Path(root)
    entries = [module]
    if _is_package(module, root):
        if module_file(f"{module}.__main__", root) is None:
            raise InputError(module, "is a package without __main__.py")
        entries.append(f"{module}.__main__")
    return _files(closure(entries, root), root)


def notebook_files(notebook: str | Path, root: str | Path) -> list[str]:
    """``analysis`` files executed by the code cells of ``notebook`` (sorted, relative)."""
    root = Path(root)
    where = Path(notebook).as_posix()
    mods: set[str] = set()
    for i, src in enumerate(notebook_code(notebook), start=1):
        tree = _parse(Path(notebook), src, f"{where}:cell {i}")
        mods |= imported_modules(tree, "__notebook__", root, f"{where}:cell {i}")
    return _files(closure(sorted(mods), root), root) if mods else []


def declared_data_files(tree: ast.AST) -> list[str]:
    """The globs of a module-level ``__data_files__ = [...]`` literal (empty when absent)."""
    for node in getattr(tree, "body", []):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__data_files__" for t in node.targets
        ):
            value = ast.literal_eval(node.value)
            return [str(v) for v in value]
    return []


def _files(modules: set[str], root: Path) -> list[str]:
    """The modules' source files and the data files they declare (sorted, relative)."""
    out = set()
    for m in modules:
        rel = module_file(m, root)
        out.add(rel.as_posix())
        tree = _source_tree(root / rel, rel.as_posix())
        for pattern in declared_data_files(tree):
            out |= {q.relative_to(root).as_posix() for q in root.glob(pattern) if q.is_file()}
    return sorted(out)


def _var(name: str, files: list[str]) -> str:
    body = "".join(f" \\\n  {f}" for f in files)
    return f"{name} :={body}\n"


def deps_makefile(
    modules: Iterable[str],
    notebooks: Iterable[str | Path],
    runner: str | None,
    root: str | Path = ".",
) -> str:
    """Text of ``deps.mk``: ``PYDEPS_<module>``, ``NBDEPS_<stem>`` and ``DEPS_SOURCES``."""
    root = Path(root)
    out = [
        "# Generated by `python -m analysis.deps` from the import graph of analysis/ (ast).\n"
        "# Do not edit: the Makefile regenerates it when a source file changes.\n"
    ]
    read: set[str] = set()
    runner_files = run_module_files(runner, root) if runner else []
    for mod in sorted(set(modules) | ({runner} if runner else set())):
        files = run_module_files(mod, root)
        read |= set(files)
        out.append(_var(f"PYDEPS_{mod}", files))
    for nb in sorted(Path(n) for n in notebooks):
        files = sorted(set(notebook_files(nb, root)) | set(runner_files))
        read |= set(files) | {nb.as_posix()}
        out.append(_var(f"NBDEPS_{nb.stem}", files))
    out.append(_var("DEPS_SOURCES", sorted(read)))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.deps", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", type=Path, required=True, help="the deps.mk to write")
    ap.add_argument("--modules", nargs="*", default=[], help="modules run as python -m")
    ap.add_argument("--runner", help="the notebook runner module (python -m)")
    ap.add_argument("--notebooks", nargs="*", default=[], help="notebooks run by the runner")
    args = ap.parse_args(argv)

    def body() -> None:
        atomic_write_text(
            args.out, deps_makefile(args.modules, args.notebooks, args.runner, Path.cwd())
        )

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
