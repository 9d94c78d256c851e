"""The front page of a run and the published rendered notebooks.

``python -m analysis.report.index --nb build/nb --build build --tables tables --figures figures
--rendered rendered --subjects "Y1 Y2 ..." [--pooled-nb DIR] [--truth opensim]
[--fig2-subject S --fig2-trial T]``

* ``build/nb/index.html`` (:func:`write_index`): one page that links everything ``make all``
  made: a stage x subject grid of the executed per-subject notebooks (01-05), the pooled
  notebooks (00, 06-09), every table and figure (with thumbnails), and the paper-versus-
  reproduction table inline. Links are relative, so the page works from any checkout.
* ``rendered/`` (:func:`publish_rendered`): the notebooks a reader of the repository sees
  without running anything (GitHub and nbviewer render ``.ipynb`` with their plots): the pooled
  stages and one subject's full chain — the subject of Figure 2
  (:func:`analysis.report.examples.figure2_trial`) — each as ``.ipynb`` and ``.html``, with a
  ``README.md`` that lists them. Copies are made machine-independent (the repository's
  absolute path is removed from every output), and files of an earlier choice are removed.

Stages are discovered from the notebook folder (sub-folders = per-subject stages, top-level
notebooks = pooled stages), so a new stage appears without editing this module. Deterministic:
no dates, sorted listings.
"""

from __future__ import annotations

import argparse
import html
import os
import sys
from pathlib import Path

import nbformat
import pandas as pd

from analysis.errors import InputError, exit_status
from analysis.files import atomic_path, atomic_write_text, read_results
from analysis.layout import ROOT
from analysis.notebook import count_images
from analysis.params import natural_key
from analysis.report.examples import figure2_trial

__all__ = [
    "CITATION",
    "notebook_title",
    "discover",
    "write_index",
    "publish_notebook",
    "publish_rendered",
    "publish_one",
    "main",
]

CITATION = (
    "McGrath T., Fineman R., Stirling L. (2018). An Auto-Calibrating Knee Flexion-Extension "
    "Axis Estimator Using Principal Component Analysis with Inertial Sensors. "
    "Sensors 18(6):1882. doi:10.3390/s18061882"
)
_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:.25em .5em;
font-size:90%;vertical-align:top}th{background:#f3f3f3}a{color:#0645ad}.missing{color:#aaa}
.thumbs{display:flex;flex-wrap:wrap;gap:1em}.thumbs figure{margin:0;width:280px}
.thumbs img{width:280px;border:1px solid #ddd}figcaption{font-size:85%}code{background:#f6f6f6}
"""


# ------------------------------------------------------------------------------ discovery
def notebook_title(path: Path) -> str:
    """First heading of a notebook's first markdown cell (``# Stage 3 — ...`` -> ``Stage 3 — ...``)."""
    try:
        nb = nbformat.read(path, as_version=4)
    except (OSError, ValueError):
        return path.stem
    for cell in nb.cells:
        if cell.cell_type == "markdown" and cell.source.strip():
            return cell.source.strip().splitlines()[0].lstrip("# ").strip()
    return path.stem


def discover(nb_dir: Path, pooled_dir: Path) -> tuple[list[str], list[Path]]:
    """Per-subject stage names (sub-folders of ``nb_dir``) and pooled notebooks, sorted."""
    stages = sorted(p.name for p in nb_dir.iterdir() if p.is_dir()) if nb_dir.is_dir() else []
    pooled = sorted(
        p
        for p in pooled_dir.glob("*.ipynb")
        if not p.name.endswith((".partial.ipynb", ".failed.ipynb"))
    )
    return stages, pooled


def _rel(target: Path, start: Path) -> str:
    return Path(os.path.relpath(Path(target).resolve(), Path(start).resolve())).as_posix()


def _link(target: Path, start: Path, text: str) -> str:
    if not Path(target).exists():
        return f'<span class="missing">{html.escape(text)}</span>'
    return f'<a href="{html.escape(_rel(target, start))}">{html.escape(text)}</a>'


# ------------------------------------------------------------------------------ front page
def _grid(nb_dir: Path, stages: list[str], subjects: list[str], here: Path) -> list[str]:
    rows = ["<table><tr><th>subject</th>" + "".join(f"<th>{s}</th>" for s in stages) + "</tr>"]
    for subj in subjects:
        cells = [
            _link(nb_dir / st / f"{subj}.html", here, "html")
            + " · "
            + _link(nb_dir / st / f"{subj}.ipynb", here, "ipynb")
            for st in stages
        ]
        rows.append(
            f"<tr><th>{html.escape(subj)}</th><td>" + "</td><td>".join(cells) + "</td></tr>"
        )
    return rows + ["</table>"]


def _tables_and_figures(tables: Path, figures: Path, here: Path) -> list[str]:
    out = ["<h2>Tables</h2><ul>"]
    for md in sorted(tables.glob("*.md")):
        csv = md.with_suffix(".csv")
        out.append(
            f"<li>{_link(md, here, md.stem)} ({_link(csv, here, 'csv')})</li>"
            if csv.exists()
            else f"<li>{_link(md, here, md.stem)}</li>"
        )
    out += ["</ul><h2>Figures</h2><div class='thumbs'>"]
    for png in sorted(figures.glob("*.png")):
        rel = html.escape(_rel(png, here))
        pdf = png.with_suffix(".pdf")
        out.append(
            f"<figure><a href='{rel}'><img src='{rel}' alt='{png.stem}'></a>"
            f"<figcaption>{png.stem} ({_link(pdf, here, 'pdf')})</figcaption></figure>"
        )
    return out + ["</div>"]


def _paper_table(tables: Path) -> list[str]:
    csv = tables / "paper_vs_reproduction.csv"
    if not csv.exists():
        return ["<p class='missing'>paper_vs_reproduction: not made in this run</p>"]
    df = pd.read_csv(csv, dtype=str, keep_default_na=False)
    return [df.to_html(index=False, escape=True, border=0)]


def write_index(
    out: Path,
    nb_dir: Path,
    pooled_dir: Path,
    tables: Path,
    figures: Path,
    rendered: Path,
    subjects: list[str],
    chain: tuple[str, int, str] | None = None,
) -> Path:
    """Write the front page ``out`` (HTML) linking every output of the run; return ``out``."""
    here = out.parent
    stages, pooled = discover(nb_dir, pooled_dir)
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>Knee flexion by PCA: results</title><style>{_CSS}</style></head><body>",
        "<h1>Knee flexion from two IMUs by PCA — a reproduction</h1>",
        f"<p>Reproduces {html.escape(CITATION)}. Everything below was made by <code>make all"
        "</code>; start with the pooled notebooks, then one subject's chain.</p>",
        "<h2>Pooled stages</h2><ul>",
    ]
    for p in pooled:
        title = html.escape(notebook_title(p))
        parts.append(
            f"<li>{_link(p.with_suffix('.html'), here, p.stem)} — {title} "
            f"({_link(p, here, 'ipynb')})</li>"
        )
    parts += ["</ul><h2>Per-subject stages</h2>"]
    if chain:
        parts.append(
            f"<p>Figure 2 shows subject {html.escape(chain[0])}, trial {chain[1]} "
            f"({html.escape(chain[2])}); its chain is also published in "
            f"{_link(rendered, here, rendered.name + '/')} (README.md lists it).</p>"
        )
    parts += _grid(nb_dir, stages, subjects, here)
    parts += _tables_and_figures(tables, figures, here)
    parts += ["<h2>Paper versus reproduction</h2>", *_paper_table(tables), "</body></html>"]
    atomic_write_text(out, "\n".join(parts) + "\n")
    return out


# ------------------------------------------------------------------------------ rendered/
def _scrub(nb, out_name: str) -> None:
    """Remove the repository's absolute path from every output; point metadata at the copy."""
    root = str(ROOT) + os.sep
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if "text" in o:
                o["text"] = o["text"].replace(root, "")
            for key, value in o.get("data", {}).items():
                if key.startswith("text/") and isinstance(value, str):
                    o["data"][key] = value.replace(root, "")
    pm = nb.metadata.get("papermill", {})
    pm["output_path"] = out_name
    for key in ("input_path",):
        if key in pm:
            pm[key] = str(pm[key]).replace(root, "")


def publish_notebook(src: Path, dst: Path) -> Path:
    """Copy an executed notebook to ``dst`` (``.ipynb``) and render ``dst`` with ``.html``."""
    from nbconvert import HTMLExporter

    nb = nbformat.read(src, as_version=4)
    _scrub(nb, dst.as_posix() if not dst.is_absolute() else dst.name)
    body, _ = HTMLExporter().from_notebook_node(nb)
    with atomic_path(dst) as tmp:
        nbformat.write(nb, tmp)
    atomic_write_text(dst.with_suffix(".html"), body)
    return dst


def publish_rendered(
    nb_dir: Path,
    pooled_dir: Path,
    rendered: Path,
    chain: tuple[str, int, str],
    only: list[str] | None = None,
) -> list[Path]:
    """Publish the pooled notebooks and the chain of subject ``chain[0]`` into ``rendered``.

    Names: ``<stage>.ipynb`` for pooled stages (those named in ``only``, default all),
    ``<stage>_<subject>.ipynb`` for the chain; ``.html`` beside each; ``README.md`` lists them.
    Notebooks of an earlier choice (another subject) are removed. Returns the published
    ``.ipynb`` paths.
    """
    subject = chain[0]
    stages, pooled = discover(nb_dir, pooled_dir)
    plan = [(p, rendered / p.name) for p in pooled if only is None or p.stem in only]
    plan += [
        (nb_dir / st / f"{subject}.ipynb", rendered / f"{st}_{subject}.ipynb")
        for st in stages
        if (nb_dir / st / f"{subject}.ipynb").exists()
    ]
    keep = {n for _, dst in plan for n in (dst.name, dst.with_suffix(".html").name)}
    if rendered.is_dir():  # another subject's chain of an earlier run; nothing else is removed
        for old in rendered.glob("*"):
            chain_file = any(old.name.startswith(f"{st}_") for st in stages)
            if chain_file and old.suffix in (".ipynb", ".html") and old.name not in keep:
                old.unlink()
    done = [publish_notebook(src, dst) for src, dst in sorted(plan, key=lambda sd: sd[1].name)]
    atomic_write_text(rendered / "README.md", _rendered_readme(rendered, _chain_text(chain)))
    return done


def publish_one(src: Path, rendered: Path) -> Path:
    """Publish one more executed notebook (``make methods``, ``make factorial``) into ``rendered``.

    The notebook keeps its name; ``README.md`` is rewritten to list every published notebook,
    keeping the per-subject paragraph that :func:`publish_rendered` wrote.
    """
    if not src.is_file():
        raise InputError(src, "no executed notebook to publish")
    rendered.mkdir(parents=True, exist_ok=True)
    dst = publish_notebook(src, rendered / src.name)
    readme = rendered / "README.md"
    old = readme.read_text(encoding="utf-8") if readme.is_file() else ""
    chain = old.split(_TABLE_HEAD)[0].split(_INTRO)[-1].strip() if _INTRO in old else ""
    atomic_write_text(readme, _rendered_readme(rendered, chain))
    return dst


_INTRO = (
    "Executed by `make all` (`make methods`, `make factorial` for notebooks 10 and 11) and "
    "committed with their plots, so they can be read here (GitHub and nbviewer render the "
    "`.ipynb` files) or offline (`.html`) without running anything. Rerunning those targets "
    "regenerates them; `make check` compares them with the committed ones."
)
_TABLE_HEAD = "| notebook | what | images |"


def _chain_text(chain: tuple[str, int, str]) -> str:
    return (
        f"The per-subject chain is subject **{chain[0]}**, the subject of Figure 2 (trial "
        f"{chain[1]}: {chain[2]}). The other subjects' notebooks are made by `make all` under "
        "`build/nb/` and linked from `build/nb/index.html`."
    )


def _rendered_readme(rendered: Path, chain_text: str) -> str:
    """README.md of ``rendered``: every ``.ipynb`` there, sorted, with its title and images."""
    lines = ["# Rendered notebooks", "", _INTRO, ""]
    lines += [chain_text, ""] if chain_text else []
    lines += [_TABLE_HEAD, "| --- | --- | --- |"]
    for p in sorted(rendered.glob("*.ipynb")):
        nb = nbformat.read(p, as_version=4)
        lines.append(
            f"| [{p.stem}]({p.name}) ([html]({p.with_suffix('.html').name})) | "
            f"{notebook_title(p)} | {count_images(nb)} |"
        )
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ command line
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m analysis.report.index", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--nb", type=Path, required=True, help="executed notebooks (build/nb)")
    ap.add_argument("--pooled-nb", type=Path, default=None, help="pooled notebooks (default --nb)")
    ap.add_argument("--build", type=Path, required=True, help="build folder (results)")
    ap.add_argument("--tables", type=Path, required=True)
    ap.add_argument("--figures", type=Path, required=True)
    ap.add_argument("--rendered", type=Path, required=True)
    ap.add_argument("--subjects", required=True, help="space-separated subject IDs")
    ap.add_argument("--truth", default="opensim")
    ap.add_argument("--fig2-subject", default="")
    ap.add_argument("--fig2-trial", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="default: <nb>/index.html")
    ap.add_argument("--publish", default=None, help="pooled stages to publish (default: all)")
    args = ap.parse_args(argv)
    subjects = sorted(args.subjects.split(), key=natural_key)

    def body() -> None:
        pca = read_results(args.build, "pca", subjects)
        chain = figure2_trial(pca, args.truth, args.fig2_subject, args.fig2_trial)
        pooled = args.pooled_nb or args.nb
        only = args.publish.split() if args.publish is not None else None
        publish_rendered(args.nb, pooled, args.rendered, chain, only)
        write_index(
            args.out or args.nb / "index.html",
            args.nb,
            pooled,
            args.tables,
            args.figures,
            args.rendered,
            subjects,
            chain,
        )

    return exit_status(body)


if __name__ == "__main__":
    sys.exit(main())
