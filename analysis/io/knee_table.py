"""The knee angle as a table: the CSV ``time_s,flexion_deg`` and the same columns in Parquet.

* :func:`write_knee_csv` - one row per sample, both numbers with six decimals (``%.6f``), the
  angle empty where it cannot be computed. Formatted column-wise (integer arithmetic on the
  values scaled by 10^6, written as ASCII digit columns of a byte array), so a day of 128-Hz
  samples (11 million rows) takes seconds, not the minutes of a per-row loop. The text is
  that of Python's ``f"{x:.6f}"`` (correctly rounded, ties to even): a product ``x * 10^6``
  that rounded onto a half is decided by its exact value (an error-free product).
* :func:`write_knee_parquet` - ``time_s`` and ``flexion_deg`` as float64 columns (null where
  the angle cannot be computed), zstd-compressed, with the sidecar's path in the schema
  metadata; read it with ``pandas.read_parquet`` or ``pyarrow.parquet.read_table``.

Both write atomically (:func:`analysis.files.atomic_path`). The OpenSim Storage form is
:func:`analysis.io.mot.write_knee_mot`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.files import atomic_path

__all__ = [
    "format_fixed6",
    "write_knee_csv",
    "write_knee_parquet",
    "PARQUET_SUFFIXES",
    "CSV_ROWS_PER_PIECE",
]

#: file suffixes written as Parquet
PARQUET_SUFFIXES = (".parquet", ".pq")


#: digits of the integer part formatted column-wise (larger values: Python formats the piece)
_WHOLE_DIGITS = 12
_POW10 = 10 ** np.arange(_WHOLE_DIGITS - 1, -1, -1, dtype=np.int64)


def _scaled_int(a: np.ndarray) -> np.ndarray:
    """``round(a * 10^6)`` for ``a >= 0`` as Python's ``.6f`` rounds the exact binary value
    (ties to even): a product that rounded onto a half is decided by its exact value (an
    error-free product: Veltkamp's split, 10^6 has 20 significant bits)."""
    p = a * 1e6
    r = np.rint(p)
    tie = (p - np.floor(p)) == 0.5
    if tie.any():
        at, pt = a[tie], p[tie]
        c = 134217729.0 * at
        hi = c - (c - at)
        err = (hi * 1e6 - pt) + (at - hi) * 1e6
        fl = np.floor(pt)
        r[tie] = np.where(err > 0, fl + 1, np.where(err < 0, fl, r[tie]))
    return r.astype(np.int64)


def format_fixed6(x: np.ndarray) -> np.ndarray | None:
    """``f"{v:.6f}"`` of every value of ``x`` (N,) as an (N, k) uint8 array of ASCII codes,
    0 where a row's text is shorter (leading zeros of the integer part) and the whole row 0
    where ``x`` is not finite; None when a value needs more than 12 integer digits."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    a = np.where(ok, np.abs(x), 0.0)
    if (a >= 10.0**_WHOLE_DIGITS).any():
        return None
    r = _scaled_int(a)
    whole, frac = np.divmod(r, 1_000_000)
    nd = len(str(int(whole.max()))) if whole.size else 1  # integer digits of this piece
    p10 = _POW10[-nd:]
    out = np.zeros((x.shape[0], nd + 8), np.uint8)
    out[:, 0] = np.where(np.signbit(x), ord("-"), 0)
    digits = (whole[:, None] // p10) % 10
    keep = whole[:, None] >= p10
    keep[:, -1] = True
    out[:, 1 : nd + 1] = np.where(keep, digits + ord("0"), 0)
    out[:, nd + 1] = ord(".")
    out[:, nd + 2 :] = (frac[:, None] // _POW10[-6:]) % 10 + ord("0")
    out[~ok] = 0
    return out


#: rows formatted at a time (bounded memory for a day-long output)
CSV_ROWS_PER_PIECE = 1 << 20


def _lines_python(t: np.ndarray, v: np.ndarray) -> bytes:
    rows = [
        f"{a:.6f}," + (f"{b:.6f}" if np.isfinite(b) else "")
        for a, b in zip(t.tolist(), v.tolist(), strict=True)
    ]
    return ("\n".join(rows) + "\n").encode("ascii")


def _lines(t: np.ndarray, v: np.ndarray) -> bytes:
    """The CSV lines of one piece: the two columns' texts side by side with the comma and
    the line end, every 0 byte (padding) dropped."""
    ft, fv = format_fixed6(t), format_fixed6(v)
    if ft is None or fv is None:
        return _lines_python(t, v)
    sep = np.full((t.shape[0], 1), ord(","), np.uint8)
    end = np.full((t.shape[0], 1), ord("\n"), np.uint8)
    buf = np.concatenate([ft, sep, fv, end], axis=1).ravel()
    return buf[buf != 0].tobytes()


def write_knee_csv(path: str | Path, time_s: np.ndarray, flexion_deg: np.ndarray) -> None:
    """``path``: the header ``time_s,flexion_deg`` and one line per sample (module docstring),
    formatted :data:`CSV_ROWS_PER_PIECE` rows at a time."""
    t_all = np.asarray(time_s, dtype=np.float64)
    v_all = np.asarray(flexion_deg, dtype=np.float64)
    if t_all.shape != v_all.shape or t_all.ndim != 1:
        raise ValueError(f"time_s {t_all.shape} and flexion_deg {v_all.shape} must be (N,)")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(b"time_s,flexion_deg\n")
            for i in range(0, t_all.shape[0], CSV_ROWS_PER_PIECE):
                j = i + CSV_ROWS_PER_PIECE
                f.write(_lines(t_all[i:j], v_all[i:j]))


def write_knee_parquet(
    path: str | Path, time_s: np.ndarray, flexion_deg: np.ndarray, *, sidecar: str | None = None
) -> None:
    """``path``: a Parquet table ``time_s`` (s), ``flexion_deg`` (deg, null where not computable)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    v = np.asarray(flexion_deg, dtype=np.float64)
    table = pa.table(
        {
            "time_s": pa.array(np.asarray(time_s, dtype=np.float64)),
            "flexion_deg": pa.array(v, mask=~np.isfinite(v)),
        }
    )
    meta = {b"units": b"time_s: s; flexion_deg: deg (positive in flexion)"}
    if sidecar is not None:
        meta[b"sidecar"] = str(sidecar).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
