"""OpenSim motion tables: ``.mot`` (version 1 / SIMM style) and ``.sto`` (OpenSim 4).

Layout: header lines up to a line ``endheader``; then one tab-separated line of column
names (first column ``time``, seconds) and the numeric rows. Header lines are either
``key=value`` (``version``, ``nRows``, ``nColumns``, ``inDegrees``, ``DataType``,
``OpenSimVersion``...), the SIMM style ``key value`` (``name x``, ``datarows 10``) or free
text (the table name on the first line, comments). OpenSim 4 tables name their columns by
component path, e.g. ``/jointset/walker_knee_r/knee_angle_r/value``; they are kept as-is.

Angles are returned in the file's unit; :attr:`MotHeader.in_degrees` says which (``None``
when the header does not say). Used for the generator truth ``*_truth.mot``
(docs/architecture.md) and the OpenSim reference ``coordinates.sto``.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.files import atomic_write_text, check_input_file
from analysis.io._common import read_note

__all__ = ["MotHeader", "read_mot", "split_sto_text", "write_knee_mot", "write_mot"]


@dataclass
class MotHeader:
    """Header of a MOT/STO file.

    ``name``: table name (first header line, or the value of a ``name`` line);
    ``in_degrees``: True/False from ``inDegrees=yes/no``, None when absent;
    ``version``: integer ``version=`` or None; ``fields``: every ``key=value`` /
    ``key value`` pair as strings, in file order; ``comments``: other free-text lines;
    ``notes``: disagreements found while reading (e.g. a wrong ``nColumns``), which are
    reported rather than silently ignored.
    """

    name: str | None = None
    in_degrees: bool | None = None
    version: int | None = None
    fields: dict[str, str] = field(default_factory=dict)
    comments: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


_SIMM_KEYS = {"name", "datacolumns", "datarows", "range", "otherdata", "units"}


def _parse_header(p: Path, lines: list[str]) -> MotHeader:
    h = MotHeader()
    for i, raw in enumerate(lines):
        line = raw.strip()
        first, _, rest = line.partition(" ")
        if not line:
            continue
        if "=" in line:
            k, v = line.split("=", 1)
            h.fields[k.strip()] = v.strip()
        elif first.lower() in _SIMM_KEYS and rest.strip():
            h.fields[first.lower()] = rest.strip()
            if first.lower() == "name":
                h.name = rest.strip()
        elif i == 0 and h.name is None:
            h.name = line
        else:
            h.comments.append(line.lstrip("#").strip())
    _header_values(p, h)
    return h


def _header_values(p: Path, h: MotHeader) -> None:
    """``inDegrees`` (yes/no, true/false, 1/0) and ``version`` (an integer) of the header."""
    deg = h.fields.get("inDegrees")
    if deg is not None:
        if deg.lower() not in _YES | _NO:
            raise InputError(f"{p}:inDegrees", f"must be yes or no, got {deg!r}")
        h.in_degrees = deg.lower() in _YES
    if "version" in h.fields:
        try:
            h.version = int(h.fields["version"])
        except ValueError:
            raise InputError(f"{p}:version", f"not an integer: {h.fields['version']!r}") from None


_YES, _NO = {"yes", "true", "1"}, {"no", "false", "0"}


def _columns(p: Path, rest: list[str]) -> tuple[list[str], list[str], str]:
    """Column names (first one ``time``, whatever its case in the file), the data lines and
    the separator (tab, or whitespace in a file whose column line has no tab)."""
    k = 0
    while k < len(rest) and not rest[k].strip():
        k += 1
    if k >= len(rest):
        raise InputError(p, "no column-name line after 'endheader'")
    colline = rest[k]
    sep = "\t" if "\t" in colline else r"\s+"
    cols = [c.strip() for c in (colline.split("\t") if sep == "\t" else colline.split())]
    while cols and cols[-1] == "":
        cols.pop()
    if not cols or cols[0].lower() != "time":
        raise InputError(p, f"first column must be 'time', got {cols[0] if cols else '(none)'!r}")
    cols[0] = "time"
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise InputError(p, f"duplicate columns: {', '.join(dup)}")
    return cols, [ln for ln in rest[k + 1 :] if ln.strip()], sep


def _table(p: Path, cols: list[str], body: list[str], sep: str) -> pd.DataFrame:
    """The numeric rows; trailing empty fields (OpenSim writes a tab at the end) are dropped."""
    if not body:
        return pd.DataFrame({c: np.zeros(0) for c in cols})
    width = max(len(cols), max(ln.count("\t") for ln in body) + 1) if sep == "\t" else len(cols)
    names = cols + [f"__extra{i}" for i in range(width - len(cols))]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            df = pd.read_csv(
                io.StringIO("\n".join(body)),
                sep=sep,
                header=None,
                names=names,
                index_col=False,
                engine="c" if sep == "\t" else "python",
                dtype=np.float64,
            )
    except (ValueError, pd.errors.ParserError, pd.errors.ParserWarning) as exc:
        raise InputError(p, f"unreadable table data ({' '.join(str(exc).split())[:120]})") from None
    extra = df[names[len(cols) :]]
    if extra.notna().to_numpy().any():
        row = int(np.argmax(extra.notna().to_numpy().any(axis=1)))
        raise InputError(p, f"unreadable table data (row {row + 1} has more values than columns)")
    return df[cols]


def _check_rows(p: Path, df: pd.DataFrame, header: MotHeader, n_cols: int) -> None:
    """Time increasing; ``nRows``/``datarows`` and ``nColumns``/``datacolumns`` compared with
    the table (a disagreement is a note: OpenSim reads such files)."""
    if df["time"].isna().any():
        raise InputError(f"{p}:time", "empty time value")
    t = df["time"].to_numpy()
    if t.size > 1 and (np.diff(t) <= 0).any():
        i = int(np.argmax(np.diff(t) <= 0)) + 1
        raise InputError(f"{p}:time", f"not increasing at row {i + 1} (t = {t[i]:g} s)")
    for key in ("nRows", "datarows"):
        if key in header.fields:
            try:
                n_hdr = int(header.fields[key])
            except ValueError:
                raise InputError(f"{p}:{key}", f"not an integer: {header.fields[key]!r}") from None
            if n_hdr != len(df):
                read_note(
                    header.notes,
                    f"{p}:{key}",
                    f"header says {n_hdr} rows, the file has {len(df)}; all rows read",
                )
    for key in ("nColumns", "datacolumns"):
        if key in header.fields and header.fields[key].strip() != str(n_cols):
            header.notes.append(f"{key}={header.fields[key]} but the table has {n_cols} columns")


def read_mot(path: str | Path) -> tuple[pd.DataFrame, MotHeader]:
    """Read an OpenSim ``.mot``/``.sto`` table (version 1 / SIMM and OpenSim 4 headers).

    Returns ``(table, header)``: a DataFrame with the file's columns (the first renamed
    ``time``, s; angles in degrees when ``header.in_degrees`` else radians, translations in
    m; empty fields and ``nan`` are NaN) and a :class:`MotHeader`. InputError (naming
    ``file`` or ``file:field``) when there is no ``endheader``, the first column is not
    ``time`` (any case), a value is not numeric, a row has more values than columns, columns
    are duplicated or time does not increase. A ``nRows``/``datarows`` that disagrees with
    the data is a note in ``header.notes`` and a ReadWarning (OpenSim reads such files); a
    wrong ``nColumns`` is a note only, because OpenSim itself writes tables whose
    ``nColumns`` differs from the data.
    """
    p = check_input_file(path)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(p, "not a MOT/STO text file (not UTF-8 text)") from None
    header, cols, body, sep = split_sto_text(p, text)
    df = _table(p, cols, body, sep)
    _check_rows(p, df, header, len(cols))
    return df, header


def split_sto_text(path: str | Path, text: str) -> tuple[MotHeader, list[str], list[str], str]:
    """An OpenSim ``.mot``/``.sto`` text split as :func:`read_mot` reads it: the parsed
    header (:class:`MotHeader`), the column names (the first one ``time``), the non-empty data
    lines and their separator (tab, or whitespace when the column line has no tab). For
    readers of tables whose cells are not single numbers (OpenSim's ``Vec3`` and
    ``Quaternion`` tables, :mod:`analysis.io.sto_imu`); ``path`` names the file in errors."""
    p = Path(path)
    lines = text.splitlines()
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise InputError(p, "no 'endheader' line: not an OpenSim MOT/STO file")
    header = _parse_header(p, lines[:end])
    cols, body, sep = _columns(p, lines[end + 1 :])
    return header, cols, body, sep


def write_mot(
    path: str | Path,
    table: pd.DataFrame,
    name: str,
    in_degrees: bool,
    comments: list[str] | tuple[str, ...] = (),
    decimals: int = 8,
) -> Path:
    """Write a version-1 OpenSim ``.mot``/``.sto`` table, deterministically and atomically.

    ``table`` must have ``time`` (s, increasing) as its first column and numeric
    columns only. Header: ``name <name>``, ``version=1``, ``nRows``, ``nColumns``,
    ``inDegrees=yes|no``, then each comment line, then ``endheader``. Values are printed
    with the fixed format ``%.<decimals>f``; line ends are ``\\n``. Returns the path.
    """
    target = Path(path)
    if (
        not isinstance(table, pd.DataFrame)
        or len(table.columns) == 0
        or str(table.columns[0]) != "time"
    ):
        raise InputError(target, "table must be a DataFrame whose first column is 'time'")
    cols = [str(c) for c in table.columns]
    if any(("\t" in c or "\n" in c or not c.strip()) for c in cols):
        raise InputError(target, "column names must be non-empty without tabs or newlines")
    if len(set(cols)) != len(cols):
        raise InputError(target, "duplicate column names")
    try:
        arr = table.to_numpy(dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(target, "all columns must be numeric") from None
    if arr.shape[0] > 1 and (np.diff(arr[:, 0]) <= 0).any():
        raise InputError(f"{target}:time", "must increase")
    for c in comments:
        if "\n" in c or "=" in c or c.strip().lower() == "endheader":
            raise InputError(target, f"comment lines may not contain '=' or newlines: {c!r}")
    head = [
        f"name {name}",
        "version=1",
        f"nRows={arr.shape[0]}",
        f"nColumns={arr.shape[1]}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        *[str(c) for c in comments],
        "endheader",
        "\t".join(cols),
    ]
    buf = io.StringIO()
    pd.DataFrame(arr).to_csv(
        buf,
        sep="\t",
        header=False,
        index=False,
        float_format=f"%.{int(decimals)}f",
        na_rep="NaN",
        lineterminator="\n",
    )
    atomic_write_text(target, "\n".join(head) + "\n" + buf.getvalue())
    return target


def write_knee_mot(
    path: str | Path, time_s: np.ndarray, flexion_deg: np.ndarray, column: str
) -> Path:
    """The knee flexion as an OpenSim Storage table (section 2's angle where OpenSim users
    look for it): columns ``time`` (s) and ``column`` (``knee_angle_r`` / ``knee_angle_l``,
    degrees, flexion positive as OpenSim's ``knee_angle``), ``inDegrees=yes``, through
    :func:`write_mot`; a sample where the angle cannot be computed is ``NaN`` (which OpenSim's
    ``TimeSeriesTable`` reads as NaN)."""
    table = pd.DataFrame(
        {"time": np.asarray(time_s, float), column: np.asarray(flexion_deg, float)}
    )
    return write_mot(
        path,
        table,
        name="knee_flexion",
        in_degrees=True,
        comments=["knee flexion from IMUs, McGrath Fineman and Stirling (2018) PCA method"],
        decimals=6,
    )
