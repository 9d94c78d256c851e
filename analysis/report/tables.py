"""Published tables: ``<stem>.csv`` and a GitHub Markdown ``<stem>.md``, written atomically."""

from __future__ import annotations

from pathlib import Path

from analysis.files import atomic_path, atomic_write_text

__all__ = ["write_table"]


def write_table(
    df, stem: str | Path, *, float_format: str = "%.3f", index: bool = False
) -> list[Path]:
    """Write a DataFrame as ``<stem>.csv`` and ``<stem>.md`` (GitHub Markdown) atomically."""
    stem = Path(stem)
    csv_path, md_path = stem.with_suffix(".csv"), stem.with_suffix(".md")
    with atomic_path(csv_path) as tmp:
        df.to_csv(tmp, index=index, float_format=float_format, lineterminator="\n")
    atomic_write_text(md_path, _markdown(df, float_format, index) + "\n")
    return [csv_path, md_path]


def _markdown(df, float_format: str, index: bool) -> str:
    """Plain pipe table without the optional ``tabulate`` dependency."""
    frame = df.reset_index() if index else df

    def fmt(v):
        if isinstance(v, float):
            return "" if v != v else float_format % v
        return str(v)

    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "| " + " | ".join("---" for _ in frame.columns) + " |"
    rows = ["| " + " | ".join(fmt(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows])
