"""The data manifest: the only way the pipeline finds its input files.

Columns (docs/architecture.md, "data-manifest.csv")::

    path,sha256,size_bytes,subject,trial,kind,rate_hz,provenance

``path`` is relative to the folder that holds the manifest (the repository root for the
compendium's ``data-manifest.csv``, a study's own folder for ``<study>/data-manifest.csv``) or
absolute, always with forward slashes. ``kind`` is one of :data:`KINDS`. ``subject`` is a
string (``"Y1"``, never a number) and empty for the ``subjects`` table; ``trial`` an integer,
required for a trial's files and empty for the ``subjects`` table and the static trial's files;
``rate_hz`` the file's sample rate or empty.

Kinds (docs/architecture.md, "data-manifest.csv", says what each file holds):

===========================  =======  =========================================================
kind                         trial    file
===========================  =======  =========================================================
``subjects``                 empty    the subjects table (``subjects.csv``)
``static_c3d``               empty    the static standing trial's markers (C3D or TRC)
``markers_c3d``              yes      a trial's markers (C3D or TRC)
``truth_mot``                yes      generator truth (synthetic data only)
``imu_h5``                   yes      the trial's IMUs, APDM Opal HDF5 (the generated cohort's)
``static_imu_h5``            empty    the static trial's IMUs, APDM Opal HDF5
``imu``                      yes      one file holding both sensors, any format
                                      :func:`analysis.io.imu.read_imu` reads (Opal ``.h5``,
                                      APDM CSV, OpenSim ``.sto``, a C3D file's analog IMU
                                      channels, a plain table with an ``imu_columns`` map)
``static_imu``               empty    the same for the static trial
``imu_thigh``, ``imu_shank`` yes      one Xsens export per sensor, the two files of one
                                      recording (:func:`analysis.io.imu.read_imu_files`)
``static_imu_thigh``,        empty    the same for the static trial
``static_imu_shank``
``imu_columns``              either   the YAML column map (docs/imu-formats.md) with which the
                                      subject's ``imu`` / ``static_imu`` files are read: a
                                      row with a trial for that trial, one without for all
                                      the subject's other files
===========================  =======  =========================================================

A trial (and the static trial) has at most one IMU form (:data:`IMU_FORMS`): ``imu_h5``, or
``imu``, or the pair ``imu_thigh`` + ``imu_shank`` (both or neither). A C3D file that holds
both the markers and the IMU channels (Delsys Trigno or Noraxon through Vicon Nexus) is listed
twice, as the trial's ``markers_c3d`` and ``imu`` (or the static trial's ``static_c3d`` and
``static_imu``), with the same path: each kind keeps one meaning, every reader of markers
finds the file as before, and the ingest knows the IMU samples are on the markers' clock
because the two rows name one file. That is the only path that may appear twice; the two rows
must agree on sha256 and size.

The semantics follow a pooch-style registry (file -> known hash): a file is usable only
when it exists and its size and SHA-256 match the manifest. :func:`verify_manifest` stops
at the first problem with a one-line :class:`InputError`; :func:`manifest_problems` lists
them all for reports. Writing is deterministic (rows sorted by path then kind, fixed number
formatting, ``\\n`` line ends) and atomic. :func:`imu_files` is the one lookup of a trial's IMU
recording, whatever its form.
"""

from __future__ import annotations

import csv
import hashlib
import io
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.files import atomic_write_text

__all__ = [
    "COLUMNS",
    "KINDS",
    "sha256_file",
    "build_manifest",
    "write_manifest",
    "read_manifest",
    "manifest_root",
    "resolve_path",
    "manifest_problems",
    "verify_manifest",
    "manifest_rows",
    "manifest_file",
    "require_file",
    "subjects_table",
    "subject_info",
    "IMU_FORMS",
    "ImuFiles",
    "imu_files",
]

COLUMNS = ["path", "sha256", "size_bytes", "subject", "trial", "kind", "rate_hz", "provenance"]
KINDS = (
    "subjects",
    "static_c3d",
    "static_imu_h5",
    "markers_c3d",
    "imu_h5",
    "truth_mot",
    "imu",
    "imu_thigh",
    "imu_shank",
    "static_imu",
    "static_imu_thigh",
    "static_imu_shank",
    "imu_columns",
)
#: the forms of one IMU recording, for a trial and for the static trial: name -> its kind(s)
IMU_FORMS = {
    "trial": {"imu_h5": ("imu_h5",), "imu": ("imu",), "imu_pair": ("imu_thigh", "imu_shank")},
    "static": {
        "imu_h5": ("static_imu_h5",),
        "imu": ("static_imu",),
        "imu_pair": ("static_imu_thigh", "static_imu_shank"),
    },
}
_NEEDS_TRIAL = {"markers_c3d", "imu_h5", "truth_mot", "imu", "imu_thigh", "imu_shank"}
_NO_TRIAL = {
    "subjects",
    "static_c3d",
    "static_imu_h5",
    "static_imu",
    "static_imu_thigh",
    "static_imu_shank",
}
#: the kinds one C3D file may be listed as together (markers and IMU channels of one recording)
_SHARED_PATH = ({"markers_c3d", "imu"}, {"static_c3d", "static_imu"})
_HEX64 = re.compile(r"^[0-9a-f]{64}$")


def sha256_file(path: str | Path, chunk_bytes: int = 1 << 20) -> str:
    """Lower-case hex SHA-256 of a file's bytes (FIPS 180-4, via hashlib), read in chunks."""
    p = Path(path)
    if not p.is_file():
        raise InputError(p, "file not found" if not p.exists() else "not a regular file")
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        while block := fh.read(chunk_bytes):
            h.update(block)
    return h.hexdigest()


def _fmt_rate(v) -> str:
    if v is None or (isinstance(v, str) and not v.strip()):
        return ""
    x = float(v)
    if np.isnan(x):
        return ""
    return format(x, ".15g")


def _fmt_trial(v) -> str:
    if (
        v is None
        or (isinstance(v, str) and not v.strip())
        or (not isinstance(v, str) and pd.isna(v))
    ):
        return ""
    x = float(v)
    if x != int(x):
        raise ValueError(f"trial {v!r} is not an integer")
    return str(int(x))


def _rel_path(p: Path, root: Path) -> str:
    ap = p if p.is_absolute() else (root / p)
    try:
        return ap.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return ap.resolve().as_posix()


def build_manifest(rows: Iterable[Mapping], root: str | Path) -> pd.DataFrame:
    """Manifest table from row dicts (keys: ``path``, ``kind`` and optionally ``subject``,
    ``trial``, ``rate_hz``, ``provenance``, ``sha256``, ``size_bytes``).

    ``path`` may be absolute or relative to ``root`` (the manifest's folder);
    it is stored relative to ``root`` when the file lies under it, absolute otherwise.
    Missing ``sha256``/``size_bytes`` are computed from the file. Returns the validated
    table sorted by path (same types as :func:`read_manifest`).
    """
    root = Path(root)
    out = []
    for i, r in enumerate(rows):
        if "path" not in r or "kind" not in r:
            raise InputError(f"manifest row {i}", "needs at least 'path' and 'kind'")
        rel = _rel_path(Path(str(r["path"])), root)
        ap = Path(rel) if Path(rel).is_absolute() else root / rel
        sha = r.get("sha256") or sha256_file(ap)  # raises InputError for an absent file
        size = r.get("size_bytes")
        if size is None or (isinstance(size, str) and not size.strip()):
            if not ap.is_file():
                raise InputError(ap, "file not found")
            size = ap.stat().st_size
        out.append(
            {
                "path": rel,
                "sha256": str(sha),
                "size_bytes": str(int(size)),
                "subject": ""
                if r.get("subject") is None or pd.isna(r.get("subject"))
                else str(r["subject"]),
                "trial": _fmt_trial(r.get("trial")),
                "kind": str(r["kind"]),
                "rate_hz": _fmt_rate(r.get("rate_hz")),
                "provenance": "" if r.get("provenance") is None else str(r["provenance"]),
            }
        )
    df = pd.DataFrame(out, columns=COLUMNS, dtype=str)
    df = _validate(df, "manifest")
    return df.sort_values(["path", "kind"], kind="stable").reset_index(drop=True)


def _check_row(r, line: str) -> None:
    """One manifest row's fields against the contract (module docstring); InputError naming
    ``<manifest>:row <n>:<field>``."""
    if not r.path:
        raise InputError(line, "empty path")
    if not _HEX64.match(r.sha256.lower()):
        raise InputError(f"{line}:sha256", f"not a 64-digit hex SHA-256: {r.sha256!r}")
    if not r.size_bytes.isdigit():
        raise InputError(f"{line}:size_bytes", f"not a non-negative integer: {r.size_bytes!r}")
    if r.kind not in KINDS:
        raise InputError(f"{line}:kind", f"{r.kind!r} is not one of {', '.join(KINDS)}")
    if r.kind == "subjects" and r.subject:
        raise InputError(f"{line}:subject", "must be empty for kind 'subjects'")
    if r.kind != "subjects" and (not r.subject or any(ch.isspace() for ch in r.subject)):
        raise InputError(f"{line}:subject", f"required (a string like 'Y1') for kind {r.kind!r}")
    _check_trial(r, line)
    if r.rate_hz:
        try:
            rate = float(r.rate_hz)
        except ValueError:
            rate = float("nan")
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"{line}:rate_hz", f"not a positive number: {r.rate_hz!r}")


def _check_trial(r, line: str) -> None:
    """``trial``: a positive integer where the kind needs one, empty where it has none."""
    if r.trial:
        if not r.trial.isdigit() or int(r.trial) < 1:
            raise InputError(f"{line}:trial", f"not a positive integer: {r.trial!r}")
        if r.kind in _NO_TRIAL:
            raise InputError(f"{line}:trial", f"must be empty for kind {r.kind!r}")
    elif r.kind in _NEEDS_TRIAL:
        raise InputError(f"{line}:trial", f"required for kind {r.kind!r}")


def _check_unique(df: pd.DataFrame, where: str) -> None:
    """No path twice (except one C3D file as the markers and the IMUs of one recording), no
    two rows of one kind for one subject and trial, one IMU form per recording."""
    _check_paths(df, where)
    key = df[df["kind"] != "subjects"][["kind", "subject", "trial"]]
    dkey = key[key.duplicated()]
    if len(dkey):
        k = dkey.iloc[0]
        raise InputError(
            where, f"two {k['kind']} rows for subject {k['subject']} trial {k['trial'] or '-'}"
        )
    _check_imu_forms(df, where)


def _check_paths(df: pd.DataFrame, where: str) -> None:
    """A path appears once, or twice as a C3D file's markers and IMU rows (:data:`_SHARED_PATH`)
    of one subject and trial, with the same sha256 and size."""
    for path, g in df[df["path"].duplicated(keep=False)].groupby("path", sort=True):
        same = (
            len(g) == 2
            and set(g["kind"]) in _SHARED_PATH
            and g["subject"].nunique() == 1
            and g["trial"].nunique() == 1
        )
        if not same:
            raise InputError(
                where,
                f"path listed twice: {path} (a path may appear twice only as the markers_c3d and "
                "imu rows of one trial, or the static_c3d and static_imu rows of one subject)",
            )
        if not path.lower().endswith(".c3d"):
            raise InputError(
                where, f"path listed twice: {path} (only a .c3d file holds markers and IMUs)"
            )
        if g["sha256"].str.lower().nunique() != 1 or g["size_bytes"].nunique() != 1:
            raise InputError(where, f"the two rows of {path} differ in sha256 or size_bytes")


def _check_imu_forms(df: pd.DataFrame, where: str) -> None:
    """At most one IMU form (:data:`IMU_FORMS`) per subject and trial; a pair complete."""
    for scope, forms in IMU_FORMS.items():
        kinds = {k for ks in forms.values() for k in ks}
        rows = df[df["kind"].isin(kinds)]
        for (subject, trial), g in rows.groupby(["subject", "trial"], sort=True):
            have = set(g["kind"])
            what = f"subject {subject} " + (f"trial {trial}" if scope == "trial" else "static")
            used = [name for name, ks in forms.items() if have & set(ks)]
            if len(used) > 1:
                raise InputError(
                    where, f"{what} has two IMU forms: {', '.join(sorted(have))} (list one)"
                )
            pair = forms["imu_pair"]
            if used == ["imu_pair"] and have != set(pair):
                missing = next(k for k in pair if k not in have)
                raise InputError(
                    where, f"{what}: no {missing} row beside {', '.join(sorted(have))}"
                )


def _validate(raw: pd.DataFrame, where: str) -> pd.DataFrame:
    """Check a table of strings and return it typed (subject str, trial Int64, ...)."""
    missing = [c for c in COLUMNS if c not in raw.columns]
    if missing:
        raise InputError(
            where, f"missing columns: {', '.join(missing)} (expected {','.join(COLUMNS)})"
        )
    df = raw.fillna("").astype(str).apply(lambda s: s.str.strip())
    for i, r in enumerate(df.itertuples(index=False)):
        _check_row(r, f"{where}:row {i + 2}")
    _check_unique(df, where)
    out = pd.DataFrame(
        {
            "path": df["path"].astype(str),
            "sha256": df["sha256"].str.lower(),
            "size_bytes": df["size_bytes"].astype(np.int64),
            "subject": df["subject"].astype(str),
            "trial": pd.array([int(t) if t else pd.NA for t in df["trial"]], dtype="Int64"),
            "kind": df["kind"].astype(str),
            "rate_hz": pd.to_numeric(df["rate_hz"].replace("", np.nan), errors="raise").astype(
                np.float64
            ),
            "provenance": df["provenance"].astype(str),
        }
    )
    for c in (c for c in raw.columns if c not in COLUMNS):  # kept, as text, after the contract's
        out[c] = df[c]
    return out


def _to_text_table(df: pd.DataFrame) -> pd.DataFrame:
    cols = COLUMNS + [c for c in df.columns if c not in COLUMNS]
    txt = pd.DataFrame(index=range(len(df)))
    for c in cols:
        s = df[c] if c in df.columns else pd.Series([""] * len(df))
        s = s.reset_index(drop=True)
        if c == "trial":
            txt[c] = [_fmt_trial(v) for v in s]
        elif c == "rate_hz":
            txt[c] = [_fmt_rate(v) for v in s]
        elif c == "size_bytes":
            txt[c] = [str(int(v)) for v in s]
        else:
            txt[c] = ["" if (not isinstance(v, str) and pd.isna(v)) else str(v) for v in s]
    return txt


def write_manifest(df, path) -> Path:
    """Write a manifest CSV deterministically (sorted by path, fixed formatting) and atomically.

    ``df`` is a manifest DataFrame (or a list of row dicts with all :data:`COLUMNS`);
    it is validated first. For convenience the two arguments may also be given in the
    order ``(path, df)``. Returns the path written.
    """
    if isinstance(df, str | os.PathLike) and not isinstance(path, str | os.PathLike):
        df, path = path, df
    target = Path(path)
    if not isinstance(df, pd.DataFrame):
        df = pd.DataFrame(list(df))
    txt = _to_text_table(df)
    _validate(txt, str(target))  # same checks as on reading
    txt = txt.sort_values(["path", "kind"], kind="stable").reset_index(drop=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n", quoting=csv.QUOTE_MINIMAL)
    w.writerow(list(txt.columns))
    w.writerows(txt.itertuples(index=False, name=None))
    atomic_write_text(target, buf.getvalue())
    return target


def read_manifest(path: str | Path) -> pd.DataFrame:
    """Read and validate a manifest CSV.

    Returns a DataFrame with columns :data:`COLUMNS`: ``path`` and ``subject`` as str
    (``"Y1"`` stays a string), ``trial`` nullable ``Int64``, ``size_bytes`` int64,
    ``rate_hz`` float64 (NaN when empty). ``df.attrs["root"]`` is the folder that relative
    paths are resolved against (the manifest's own folder, absolute) and
    ``df.attrs["manifest"]`` the manifest's own path. InputError naming
    ``manifest:row n:field`` for missing columns, unknown kinds, bad hashes/sizes/trials,
    duplicated paths or duplicated (kind, subject, trial).
    """
    p = Path(path)
    if not p.exists():
        raise InputError(p, "manifest not found")
    if not p.is_file():
        raise InputError(p, "is not a file")
    try:
        raw = pd.read_csv(p, dtype=str, keep_default_na=False, na_filter=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(p, f"not a readable CSV ({' '.join(str(exc).split())[:100]})") from None
    df = _validate(raw, str(p))
    df.attrs["root"] = str(manifest_root(p))
    df.attrs["manifest"] = str(p.resolve())
    return df


def manifest_root(manifest_path: str | Path) -> Path:
    """The folder relative manifest paths are resolved against: the manifest's own folder."""
    return Path(manifest_path).resolve().parent


def resolve_path(df: pd.DataFrame, rel: str, root: str | Path | None = None) -> Path:
    """Absolute path of a manifest ``path`` entry (absolute entries are returned as-is)."""
    p = Path(rel)
    if p.is_absolute():
        return p
    base = Path(root) if root is not None else Path(df.attrs.get("root", "."))
    return base / p


def _unique_paths(df: pd.DataFrame) -> pd.DataFrame:
    """The rows sorted by path, one per path (the rows of one path agree on hash and size)."""
    return df.sort_values("path", kind="stable").drop_duplicates("path")


def manifest_problems(df: pd.DataFrame, root: str | Path | None = None) -> list[str]:
    """Every problem of the manifest's files, as one-line strings ``"<path>: <what>"``.

    A file is missing, or its size or SHA-256 differs from the manifest (pooch-style
    registry check). ``root`` defaults to ``df.attrs["root"]``. Empty list when all is well.
    """
    problems = []
    for r in _unique_paths(df).itertuples(index=False):
        f = resolve_path(df, r.path, root)
        if not f.is_file():
            problems.append(f"{f}: missing ({'not a file' if f.exists() else 'not found'})")
            continue
        size = f.stat().st_size
        if size != int(r.size_bytes):
            problems.append(f"{f}: size {size} bytes, manifest says {int(r.size_bytes)}")
            continue
        sha = sha256_file(f)
        if sha != str(r.sha256).lower():
            problems.append(f"{f}: sha256 {sha} does not match the manifest ({r.sha256})")
    return problems


def verify_manifest(df: pd.DataFrame, root: str | Path | None = None) -> None:
    """Raise a one-line InputError naming the first file (sorted by path) that is missing or
    whose size or SHA-256 differs from the manifest; return None when all files match (a file
    listed twice, a C3D holding markers and IMUs, is checked once)."""
    for r in _unique_paths(df).itertuples(index=False):
        f = resolve_path(df, r.path, root)
        if not f.is_file():
            raise InputError(f, "listed in the manifest but missing")
        size = f.stat().st_size
        if size != int(r.size_bytes):
            raise InputError(
                f, f"size {size} bytes, manifest says {int(r.size_bytes)} (file changed?)"
            )
        sha = sha256_file(f)
        if sha != str(r.sha256).lower():
            raise InputError(
                f, f"sha256 {sha[:12]}... does not match the manifest ({str(r.sha256)[:12]}...)"
            )


def manifest_rows(
    manifest: pd.DataFrame, kind: str, subject: str | None = None, trial: int | None = None
) -> pd.DataFrame:
    """The rows of one ``kind``, optionally of one subject and one trial (the one lookup of the
    manifest; :func:`manifest_file` and :func:`require_file` build on it)."""
    sel = manifest["kind"].astype(str) == kind
    if subject is not None:
        sel &= manifest["subject"].astype(str) == subject
    if trial is not None:
        sel &= pd.to_numeric(manifest["trial"], errors="coerce") == int(trial)
    return manifest[sel]


def manifest_file(
    manifest: pd.DataFrame, kind: str, subject: str | None = None, trial: int | None = None
) -> Path | None:
    """Absolute path of the (first) row of ``kind`` for subject/trial, or None when absent."""
    rows = manifest_rows(manifest, kind, subject, trial)
    return None if rows.empty else resolve_path(manifest, str(rows.iloc[0]["path"]))


def require_file(
    manifest: pd.DataFrame, kind: str, subject: str | None = None, trial: int | None = None
) -> Path:
    """:func:`manifest_file`, or a one-line InputError naming what the manifest lacks."""
    p = manifest_file(manifest, kind, subject, trial)
    if p is None:
        what = f"trial {trial} of {subject}" if trial is not None else (subject or "the study")
        raise InputError(manifest.attrs.get("manifest", "manifest"), f"no {kind} row for {what}")
    return p


def subjects_table(manifest: pd.DataFrame) -> tuple[pd.DataFrame, Path]:
    """The study's subjects table (kind ``subjects``) with every cell a stripped string, and its
    path (docs/architecture.md, ``subjects.csv``)."""
    path = require_file(manifest, "subjects")
    try:
        tab = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(path, f"not a readable CSV ({' '.join(str(exc).split())[:80]})") from None
    if "subject" not in tab.columns:
        raise InputError(f"{path}:subject", "column missing")
    return tab.apply(lambda c: c.str.strip()), path


def subject_info(manifest: pd.DataFrame, subject: str) -> tuple[dict, Path]:
    """One subject's row of :func:`subjects_table` as a dict (InputError if not listed)."""
    tab, path = subjects_table(manifest)
    sel = tab[tab["subject"] == subject]
    if sel.empty:
        raise InputError(path, f"subject {subject} not listed")
    return sel.iloc[0].to_dict(), path


@dataclass(frozen=True)
class ImuFiles:
    """The files of one IMU recording as the manifest lists them (:func:`imu_files`).

    form : ``"imu_h5"``, ``"imu"`` or ``"imu_pair"`` (:data:`IMU_FORMS`).
    paths : ``{"": path}`` for one file holding both sensors, ``{"thigh": path, "shank": path}``
        for one Xsens export per sensor (absolute paths).
    kinds : the manifest kinds of those rows, in the order of ``paths``.
    rate_hz : the rows' ``rate_hz`` (NaN when empty).
    columns : the ``imu_columns`` map that applies (the trial's row, else the subject's row
        without a trial), or None.
    same_file : the IMU file is the recording's markers file (one C3D listed as both).
    where : the manifest, for messages.
    """

    form: str
    paths: dict
    kinds: tuple
    rate_hz: float
    columns: Path | None
    same_file: bool
    where: str


def _no_trial(rows: pd.DataFrame) -> pd.DataFrame:
    """The rows whose trial is empty."""
    return rows[pd.to_numeric(rows["trial"], errors="coerce").isna()]


def _columns_map(manifest: pd.DataFrame, subject: str, trial: int | None) -> Path | None:
    """The ``imu_columns`` row of the trial, else the subject's row without a trial."""
    rows = manifest_rows(manifest, "imu_columns", subject)
    own = manifest_rows(manifest, "imu_columns", subject, trial) if trial is not None else rows[:0]
    pick = own if not own.empty else _no_trial(rows)
    return None if pick.empty else resolve_path(manifest, str(pick.iloc[0]["path"]))


def _one_rate(rows: list[pd.DataFrame], where: str, what: str) -> float:
    """The rows' common ``rate_hz`` (NaN when none is given); InputError when two differ."""
    given = [pd.to_numeric(r.iloc[0].get("rate_hz", ""), errors="coerce") for r in rows]
    rates = sorted({float(x) for x in given if np.isfinite(x)})
    if len(rates) > 1:
        raise InputError(where, f"{what}: the rows' rate_hz differ ({rates[0]:g}, {rates[1]:g})")
    return rates[0] if rates else float("nan")


def imu_files(manifest: pd.DataFrame, subject: str, trial: int | None = None) -> ImuFiles | None:
    """The IMU recording of a trial (``trial=None``: of the subject's static trial) as the
    manifest lists it, in whichever form (:data:`IMU_FORMS`; module docstring); None when
    the manifest has no IMU row for it. The one lookup of a recording's IMU files: the ingest
    and the stages read them through :mod:`analysis.ingest.recording`."""
    scope = "static" if trial is None else "trial"
    where = str(manifest.attrs.get("manifest", "manifest"))
    what = f"subject {subject} " + ("static" if trial is None else f"trial {trial}")
    for form, kinds in IMU_FORMS[scope].items():
        rows = [manifest_rows(manifest, k, subject, trial) for k in kinds]
        if all(r.empty for r in rows):
            continue
        lacking = [k for k, r in zip(kinds, rows, strict=True) if r.empty]
        if lacking:
            raise InputError(where, f"{what}: no {lacking[0]} row beside {kinds[0]}")
        paths = [resolve_path(manifest, str(r.iloc[0]["path"])) for r in rows]
        keys = ["thigh", "shank"] if form == "imu_pair" else [""]
        markers = manifest_file(
            manifest, "static_c3d" if trial is None else "markers_c3d", subject, trial
        )
        same = markers is not None and form != "imu_pair" and _same(markers, paths[0])
        return ImuFiles(
            form,
            dict(zip(keys, paths, strict=True)),
            tuple(kinds),
            _one_rate(rows, where, what),
            _columns_map(manifest, subject, trial),
            same,
            where,
        )
    return None


def _same(a: Path, b: Path) -> bool:
    """Two manifest paths name one file."""
    return os.path.normpath(os.path.abspath(a)) == os.path.normpath(os.path.abspath(b))
