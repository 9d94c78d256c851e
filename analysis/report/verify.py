"""Compare the regenerated tables and figures with the committed ones (``make check``).

``python -m analysis.report.verify --tables tables --figures figures [--rendered rendered]
[--ref HEAD --workdir build/check/expected | --expected DIR] [--manifest REGENERATED_MANIFEST]
[--verbose]``

**Reference.** The published outputs are what the git checkout has committed: ``git archive
<ref> tables figures data-manifest.csv`` (``--ref``, default ``HEAD``) is unpacked into
``--workdir`` and compared with the working tree's ``--tables`` and ``--figures``, which
``make all`` has just rewritten. Without a git checkout there is no trustworthy reference in
the tree (``make all`` overwrites it), so ``--expected DIR`` must name a folder holding the
published ``tables/``, ``figures/`` (and ``data-manifest.csv``), e.g. an unpacked release
archive; with neither, the command stops with exit status 2.

**What must agree.** The same files on both sides. Tables (``*.csv`` cell by cell, their
``*.md`` renderings pipe-table cell by cell): strings, integers and booleans exactly;
numbers — also numbers inside text, see :func:`compare_text` — within
:func:`number_tolerance`. Figures: the PNG's pixel size exactly, the PDF's presence,
and the figure's data record ``<stem>.data.json``
(:func:`analysis.report.figures.figure_record`) like a table, a number of an axes' data
also within a thousandth of that axis' span (:data:`AXIS_FRACTION`, about one pixel of a
published figure; measured data changes, e.g. 0.02 on Figure 5a's ~140 deg axis, are ~1e-4
of it). Image bytes are not compared: they change with the data's last digits (measured
PNG RMS up to 6 of 255, 2 % of the pixels). ``--manifest``: the
regenerated cohort's manifest must equal the committed one exactly (file hashes).
``--rendered``: each committed executed notebook (:func:`compare_notebook`) has the same
cells and code, the same number of images per cell and outputs that agree as text with
numbers; image bytes and notebook metadata are not compared.

**Tolerance** (:func:`number_tolerance`), from the differences measured between two
machines with the same pinned packages (OpenSim IK floats differ in the 4th-5th significant
digit and propagate): largest relative difference 7.1e-3 (table2_reduction_path estimate
-0.001128 -> -0.00112), others <= 3.9e-3; largest p-value change 3.6e-4 absolute (table2
p 0.09335 -> 0.09371). Hence :data:`RTOL` = 1e-2 of the published value (1.4x the largest
seen); at least one unit of the published value's last printed digit (a rounding flip,
50.66 -> 50.65); p-values (columns ``p``/``*_p``, and text ``p = x``) within
:data:`P_ATOL` = 1e-3 absolute (a probability means its distance to the significance
thresholds, and a tiny p such as 1.9e-76 moves by tens of percent when its statistic moves
in the 5th digit); :data:`ATOL` = 1e-9 for zeros.

Output: one line per difference beyond the tolerance (``FAIL``) with its size, the largest
differences within it (``ok``; ``--verbose``: all), a summary; exit status 1 when anything
is beyond tolerance or missing, 0 otherwise, 2 for unusable arguments.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import re
import subprocess
import sys
import tarfile
from dataclasses import dataclass
from pathlib import Path

from analysis.errors import InputError, exit_status
from analysis.layout import (
    BUILD_DIR,
    FIGURES_NAME,
    MANIFEST_NAME,
    PUBLISHED,
    RENDERED_NAME,
    ROOT,
    TABLES_NAME,
    check_dir,
)

__all__ = [
    "RTOL",
    "P_ATOL",
    "ATOL",
    "AXIS_FRACTION",
    "NUMBER",
    "Difference",
    "last_digit_unit",
    "number_tolerance",
    "compare_number",
    "compare_text",
    "compare_table",
    "compare_record",
    "png_size",
    "compare_markdown",
    "compare_tables",
    "compare_figures",
    "compare_notebook",
    "compare_rendered",
    "compare_manifest",
    "committed_outputs",
    "report",
    "main",
]

#: relative tolerance on a published number (largest measured cross-machine change: 7.1e-3)
RTOL = 1e-2
#: absolute tolerance on a p-value (largest measured change: 3.6e-4)
P_ATOL = 1e-3
#: absolute floor, for published zeros
ATOL = 1e-9
#: a figure's data may move by this fraction of its axis' span (about a pixel)
AXIS_FRACTION = 1e-3

# A number in running text: not glued to a preceding letter, digit or dot ("Y2", "TUG06",
# "r2" stay text), optional sign, optional exponent. "0.91x" is the number 0.91 and "x".
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
_P_BEFORE = re.compile(r"(?:^|[^\w])p\s*[=<>≤≥]\s*$")
_P_COLUMN = re.compile(r"(?:^|_)p(?:$|_)")


@dataclass(frozen=True)
class Difference:
    """One difference between a published and a regenerated output.

    ``size`` and ``tolerance`` are set for two numbers (``|actual - expected|`` and what is
    allowed); they are None for a structural difference (a missing file, a changed word, a
    different number of rows), which is always beyond tolerance.
    """

    where: str
    expected: str
    actual: str
    size: float | None = None
    tolerance: float | None = None

    @property
    def beyond(self) -> bool:
        """True when this difference fails the check."""
        return self.size is None or self.tolerance is None or not self.size <= self.tolerance

    @property
    def ratio(self) -> float:
        """Size over tolerance (inf for a structural difference)."""
        if self.size is None or self.tolerance is None:
            return math.inf
        if self.tolerance == 0:
            return 0.0 if self.size == 0 else math.inf
        return self.size / self.tolerance

    def __str__(self) -> str:
        head = f"{'FAIL' if self.beyond else 'ok  '} {self.where}: "
        pub = f"published {self.expected!r}, regenerated {self.actual!r}"
        if self.size is None:
            return head + pub
        return head + f"{pub} (|diff| = {self.size:.3g}, tolerance {self.tolerance:.3g})"


def last_digit_unit(text: str) -> float:
    """One unit of the last printed digit of a number's text (0 for an integer).

    ``"27.15"`` -> 0.01, ``"1.857e-76"`` -> 1e-79, ``"2.36e+07"`` -> 1e5, ``"15"`` -> 0.
    """
    m = re.fullmatch(r"\s*[-+]?(\d*)(?:\.(\d*))?(?:[eE]([-+]?\d+))?\s*", text)
    if m is None or ("." not in text and m.group(3) is None):
        return 0.0
    return 10.0 ** (int(m.group(3) or 0) - len(m.group(2) or ""))


def number_tolerance(
    expected: float,
    text: str | None = None,
    *,
    probability: bool = False,
    scale: float | None = None,
    rtol: float = RTOL,
) -> float:
    """How far a regenerated number may be from the published ``expected``.

    The largest of ``rtol * |expected|``, :data:`ATOL`, one unit of the last digit of
    ``text`` (the published spelling), :data:`P_ATOL` for a probability, and
    :data:`AXIS_FRACTION` ``* scale`` for a figure's data (``scale`` = the axis' span).
    """
    tol = max(rtol * abs(expected), ATOL)
    if text is not None:
        tol = max(tol, last_digit_unit(text))
    if probability:
        tol = max(tol, P_ATOL)
    if scale is not None and math.isfinite(scale):
        tol = max(tol, AXIS_FRACTION * abs(scale))
    return tol


def compare_number(
    where: str,
    expected: str,
    actual: str,
    *,
    probability: bool = False,
    scale: float | None = None,
    rtol: float = RTOL,
) -> Difference | None:
    """Two spellings of a number: None when equal, else the :class:`Difference`.

    Two integers (no point, no exponent) must be equal; otherwise the values must agree
    within :func:`number_tolerance` of the published value.
    """
    if expected.strip() == actual.strip():
        return None
    e, a = float(expected), float(actual)
    if last_digit_unit(expected) == 0 and last_digit_unit(actual) == 0:
        return Difference(where, expected, actual, abs(a - e), 0.0) if e != a else None
    tol = number_tolerance(e, expected, probability=probability, scale=scale, rtol=rtol)
    if not (math.isfinite(e) and math.isfinite(a)):
        return None if e == a else Difference(where, expected, actual)
    return Difference(where, expected, actual, abs(a - e), tol)


def _skeleton(text: str) -> tuple[str, list[re.Match]]:
    numbers = list(NUMBER.finditer(text))
    return NUMBER.sub("#", text), numbers


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def compare_text(
    expected: str, actual: str, where: str, *, probability: bool = False, rtol: float = RTOL
) -> list[Difference]:
    """Differences between two documents with numbers inside (reusable for any text).

    The texts must be equal once every number is replaced by a placeholder (else one
    structural difference naming the first line that differs); the numbers, in order, must
    agree as in :func:`compare_number`. A number right after ``p =``/``p <`` (or every number
    when ``probability``) is a p-value. Line numbers of ``expected`` are in ``where``.
    """
    if expected == actual:
        return []
    e_skel, e_nums = _skeleton(expected)
    a_skel, a_nums = _skeleton(actual)
    if e_skel != a_skel:
        e_lines, a_lines = e_skel.splitlines(), a_skel.splitlines()
        for i, (el, al) in enumerate(zip(e_lines, a_lines, strict=False)):
            if el != al:
                return [Difference(f"{where}: line {i + 1}", el.strip(), al.strip())]
        n = min(len(e_lines), len(a_lines))
        return [Difference(f"{where}: line {n + 1}", f"{len(e_lines)} lines", f"{len(a_lines)}")]
    out = []
    multiline = "\n" in expected.strip()
    for em, am in zip(e_nums, a_nums, strict=True):
        before = expected[max(0, em.start() - 8) : em.start()]
        is_p = probability or bool(_P_BEFORE.search(before))
        w = f"{where}: line {_line_of(expected, em.start())}" if multiline else where
        d = compare_number(w, em.group(), am.group(), probability=is_p, rtol=rtol)
        if d is not None:
            out.append(d)
    return out


def _read_csv(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def compare_table(expected: Path, actual: Path, rtol: float = RTOL) -> list[Difference]:
    """Cell-by-cell differences between a published and a regenerated CSV table.

    Same header and row count (else one structural difference); each cell as
    :func:`compare_text`, p-value columns (``p``, ``*_p``) as probabilities. A cell is named
    by row number, first-column value and column name.
    """
    e_rows, a_rows = _read_csv(expected), _read_csv(actual)
    name = expected.name
    if not e_rows or not a_rows or e_rows[0] != a_rows[0]:
        head_e = e_rows[0] if e_rows else []
        head_a = a_rows[0] if a_rows else []
        return [Difference(f"{name}: columns", ",".join(head_e), ",".join(head_a))]
    if len(e_rows) != len(a_rows):
        return [Difference(f"{name}: rows", str(len(e_rows) - 1), str(len(a_rows) - 1))]
    header, out = e_rows[0], []
    for i, (er, ar) in enumerate(zip(e_rows[1:], a_rows[1:], strict=True), start=1):
        if len(er) != len(ar):
            out.append(Difference(f"{name}: row {i}: cells", str(len(er)), str(len(ar))))
            continue
        for col, ev, av in zip(header, er, ar, strict=False):
            where = f"{name}: row {i} ({er[0]}), column {col!r}"
            is_p = bool(_P_COLUMN.search(col))
            out += compare_text(ev, av, where, probability=is_p, rtol=rtol)
    return out


def _axis_spans(axes: dict) -> dict[str, float | None]:
    spans: dict[str, float | None] = {}
    for k in ("x", "y"):
        lim, sc = axes.get(f"{k}lim"), axes.get(f"{k}scale", "linear")
        ok = isinstance(lim, list) and len(lim) == 2 and None not in lim and sc == "linear"
        spans[k] = abs(float(lim[1]) - float(lim[0])) if ok else None
    return spans


def compare_record(
    expected, actual, where: str, rtol: float = RTOL, spans=None, axis: str | None = None
) -> list[Difference]:
    """Differences between two figure data records (JSON of :func:`figure_record`).

    Same structure; strings as :func:`compare_text`; integers and booleans exactly; other
    numbers within :func:`number_tolerance`, where a number under an axes' ``x``/``xlim``
    (``y``/``ylim``) may also move by :data:`AXIS_FRACTION` of that axis' published span
    (``spans`` and ``axis`` carry the axes' spans and the coordinate down the structure).
    """
    if isinstance(expected, dict) and isinstance(actual, dict):
        if list(expected) != list(actual):
            return [Difference(f"{where}: keys", ", ".join(expected), ", ".join(actual))]
        if "xlim" in expected and "ylim" in expected:
            spans = _axis_spans(expected)
        out = []
        for k, ev in expected.items():
            ax = k[0] if k in ("x", "y", "xlim", "ylim") else axis
            out += compare_record(ev, actual[k], f"{where}.{k}", rtol, spans, ax)
        return out
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [Difference(f"{where}: length", str(len(expected)), str(len(actual)))]
        out = []
        for i, (ev, av) in enumerate(zip(expected, actual, strict=True)):
            out += compare_record(ev, av, f"{where}[{i}]", rtol, spans, axis)
        return out
    if isinstance(expected, str) and isinstance(actual, str):
        return compare_text(expected, actual, where, rtol=rtol)
    scale = spans.get(axis) if spans is not None and axis is not None else None
    return _compare_scalars(expected, actual, where, rtol, scale)


def _compare_scalars(expected, actual, where: str, rtol: float, scale) -> list:
    both_numbers = all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in (expected, actual)
    )
    if expected == actual and (both_numbers or type(expected) is type(actual)):
        return []
    if not both_numbers or all(isinstance(v, int) for v in (expected, actual)):
        return [Difference(where, json.dumps(expected), json.dumps(actual))]
    tol = number_tolerance(float(expected), scale=scale, rtol=rtol)
    return [Difference(where, repr(expected), repr(actual), abs(actual - expected), tol)]


def png_size(path: Path) -> tuple[int, int]:
    """Width and height (pixels) from a PNG's header."""
    head = path.read_bytes()[:24]
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise InputError(path, "not a PNG file")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _pairs(expected: Path, actual: Path, patterns: tuple[str, ...], kind: str):
    exp = {p.name: p for pat in patterns for p in expected.glob(pat)}
    act = {p.name: p for pat in patterns for p in actual.glob(pat)}
    missing = [
        Difference(f"{kind} {n}", "published", "not regenerated")
        for n in sorted(set(exp) - set(act))
    ]
    missing += [
        Difference(f"{kind} {n}", "not published", "regenerated")
        for n in sorted(set(act) - set(exp))
    ]
    return [(exp[n], act[n]) for n in sorted(set(exp) & set(act))], missing


def _pipe_cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def compare_markdown(expected: str, actual: str, name: str, rtol: float = RTOL) -> list[Difference]:
    """A Markdown document with pipe tables: table cells as in :func:`compare_table` (named by
    their column, p-value columns as probabilities), every other line as text."""
    e_lines, a_lines = expected.splitlines(), actual.splitlines()
    if len(e_lines) != len(a_lines):
        return [Difference(f"{name}: lines", str(len(e_lines)), str(len(a_lines)))]
    out: list[Difference] = []
    header: list[str] = []
    for i, (el, al) in enumerate(zip(e_lines, a_lines, strict=True), start=1):
        if not (el.startswith("|") and al.startswith("|")):
            header = []
            out += compare_text(el, al, f"{name}: line {i}", rtol=rtol)
            continue
        ec, ac = _pipe_cells(el), _pipe_cells(al)
        if not header:
            header = ec
        if len(ec) != len(ac):
            out.append(Difference(f"{name}: line {i}: cells", str(len(ec)), str(len(ac))))
            continue
        for col, ev, av in zip(header, ec, ac, strict=False):
            is_p = bool(_P_COLUMN.search(col))
            where = f"{name}: line {i}, column {col!r}"
            out += compare_text(ev, av, where, probability=is_p, rtol=rtol)
    return out


def compare_tables(expected: Path, actual: Path, rtol: float = RTOL) -> list[Difference]:
    """Every published table (``*.csv``, ``*.md``) against its regenerated twin."""
    pairs, out = _pairs(expected, actual, ("*.csv", "*.md"), "table")
    for e, a in pairs:
        if e.suffix == ".csv":
            out += compare_table(e, a, rtol)
        else:
            out += compare_markdown(e.read_text("utf-8"), a.read_text("utf-8"), e.name, rtol)
    return out


def compare_figures(expected: Path, actual: Path, rtol: float = RTOL) -> list[Difference]:
    """Every published figure against its regenerated twin: PNG size, PDF, data record."""
    pairs, out = _pairs(expected, actual, ("*.png", "*.pdf", "*.data.json"), "figure")
    stems = {p.name.split(".")[0] for d in (expected, actual) for p in d.glob("*.png")}
    for stem in sorted(stems):  # a figure without its data record cannot be compared
        if not any((d / f"{stem}.data.json").is_file() for d in (expected, actual)):
            out.append(Difference(f"figure {stem}.data.json", "absent", "absent"))
    for e, a in pairs:
        if e.suffix == ".png" and png_size(e) != png_size(a):
            out.append(Difference(f"figure {e.name}: pixels", str(png_size(e)), str(png_size(a))))
        elif e.name.endswith(".data.json"):
            out += compare_record(_load_json(e), _load_json(a), e.name, rtol)
    return out


def _cell_outputs(cell: dict) -> tuple[str, int]:
    """A code cell's outputs as one text (streams, plain-text and HTML results, errors) and its
    number of images."""
    texts, images = [], 0
    for o in cell.get("outputs", []):
        data = o.get("data", {})
        images += sum(1 for k in data if k.startswith("image/"))
        if o.get("output_type") == "stream":
            texts.append("".join(o.get("text", "")))
        for key in ("text/html", "text/plain"):
            if key in data:
                texts.append("".join(data[key]))
                break
        if o.get("output_type") == "error":
            texts.append(f"{o.get('ename')}: {o.get('evalue')}")
    return "\n".join(texts), images


def compare_notebook(expected: Path, actual: Path, rtol: float = RTOL) -> list[Difference]:
    """A published executed notebook against its regenerated twin: the same cells and code,
    the same number of images per cell, and outputs that agree as text with numbers
    (:func:`compare_text`). Metadata (papermill's, the kernel's) is not compared."""
    e, a = _load_json(expected)["cells"], _load_json(actual)["cells"]
    name = expected.name
    if [c["cell_type"] for c in e] != [c["cell_type"] for c in a]:
        return [Difference(f"notebook {name}: cells", f"{len(e)} cells", f"{len(a)} cells")]
    out = []
    for i, (ec, ac) in enumerate(zip(e, a, strict=True), start=1):
        if "".join(ec["source"]) != "".join(ac["source"]):
            out.append(Difference(f"notebook {name}: cell {i} source", "published", "changed"))
            continue
        if ec["cell_type"] != "code":
            continue
        (et, ei), (at, ai) = _cell_outputs(ec), _cell_outputs(ac)
        if ei != ai:
            out.append(Difference(f"notebook {name}: cell {i} images", str(ei), str(ai)))
        out += compare_text(et, at, f"notebook {name}: cell {i}", rtol=rtol)
    return out


def compare_rendered(expected: Path, actual: Path, rtol: float = RTOL) -> list[Difference]:
    """Every published rendered notebook (``*.ipynb``, with its ``*.html``) against its twin."""
    pairs, out = _pairs(expected, actual, ("*.ipynb", "*.html"), "rendered")
    for e, a in pairs:
        if e.suffix == ".ipynb":
            out += compare_notebook(e, a, rtol)
    return out


def _load_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise InputError(path, f"not a JSON figure record ({exc})") from None


def compare_manifest(expected: Path, actual: Path) -> list[Difference]:
    """Rows (by path) of two data manifests that differ in any field: exact comparison."""
    if not expected.is_file():
        return [Difference(f"manifest {expected.name}", "not published", str(actual))]
    e = {r[0]: r for r in _read_csv(expected)[1:]}
    a = {r[0]: r for r in _read_csv(actual)[1:]}
    out = [
        Difference(f"manifest {p}", ",".join(e[p][1:]), ",".join(a.get(p, ["absent"])[1:]))
        for p in sorted(e)
        if e[p] != a.get(p)
    ]
    out += [
        Difference(f"manifest {p}", "absent", ",".join(a[p][1:])) for p in sorted(set(a) - set(e))
    ]
    return out


def committed_outputs(ref: str, dest: Path, repo: Path = ROOT, paths=PUBLISHED) -> Path:
    """Unpack the published ``paths`` as committed at git ``ref`` into ``dest``; return it.

    A path the commit does not have is left out (the comparison reports it). InputError when
    ``repo`` is not a git checkout or ``ref`` is not a commit.
    """
    try:
        r = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "--verify", f"{ref}^{{commit}}"],
            capture_output=True,
            text=True,
        )
    except FileNotFoundError:
        r = None
    if r is None or r.returncode != 0:
        raise InputError(
            f"{repo} (git {ref})",
            "no git commit to compare with; give the published outputs as a folder: "
            "make check EXPECTED=<folder with tables/ figures/ data-manifest.csv>",
        )
    dest.mkdir(parents=True, exist_ok=True)
    for p in paths:
        arc = subprocess.run(
            ["git", "-C", str(repo), "archive", "--format=tar", ref, "--", p], capture_output=True
        )
        if arc.returncode == 0:
            with tarfile.open(fileobj=io.BytesIO(arc.stdout)) as tar:
                tar.extractall(dest, filter="data")
    return dest


def report(diffs: list[Difference], verbose: bool = False, shown_ok: int = 20) -> tuple[int, str]:
    """Print lines and a summary for ``diffs``; return (number beyond tolerance, summary)."""
    bad = [d for d in diffs if d.beyond]
    ok = sorted((d for d in diffs if not d.beyond), key=lambda d: -d.ratio)
    for d in bad:
        print(d)
    for d in ok if verbose else ok[:shown_ok]:
        print(d)
    if not verbose and len(ok) > shown_ok:
        print(f"ok   ... {len(ok) - shown_ok} more within tolerance (--verbose lists them)")
    worst = f"; largest within: {ok[0].ratio:.2f} of its tolerance" if ok else ""
    summary = f"{len(bad)} difference(s) beyond tolerance, {len(ok)} within{worst}"
    return len(bad), summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.report.verify", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--tables", type=Path, required=True, help="the regenerated tables")
    ap.add_argument("--figures", type=Path, help="the regenerated figures")
    ap.add_argument("--ref", default="HEAD", help="git commit of the published outputs")
    ap.add_argument("--repo", type=Path, default=ROOT, help="the git checkout (default: this one)")
    ap.add_argument("--workdir", type=Path, default=check_dir(BUILD_DIR) / "expected")
    ap.add_argument("--expected", type=Path, help="folder of published outputs (no git)")
    ap.add_argument("--manifest", type=Path, help="a regenerated cohort's manifest")
    ap.add_argument("--rendered", type=Path, help="the regenerated rendered notebooks")
    ap.add_argument("--rtol", type=float, default=RTOL)
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)

    def body() -> int:
        for d in (args.tables, args.figures, args.expected, args.rendered):
            if d is not None and not d.is_dir():
                raise InputError(d, "not a folder")
        ref = args.expected or committed_outputs(args.ref, args.workdir, args.repo)
        diffs = compare_tables(ref / TABLES_NAME, args.tables, args.rtol)
        if args.figures is not None:
            diffs += compare_figures(ref / FIGURES_NAME, args.figures, args.rtol)
        if args.manifest is not None:
            diffs += compare_manifest(ref / MANIFEST_NAME, args.manifest)
        if args.rendered is not None:
            diffs += compare_rendered(ref / RENDERED_NAME, args.rendered, args.rtol)
        n_bad, summary = report(diffs, args.verbose)
        source = args.expected or f"git {args.ref}"
        print(f"verify: regenerated outputs vs published ({source}): {summary}")
        return 1 if n_bad else 0

    return exit_status(body, also={OSError: str})


if __name__ == "__main__":
    sys.exit(main())
