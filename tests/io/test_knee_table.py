"""The knee table writers (analysis/io/knee_table.py): the column-wise CSV is Python's ``.6f``
text, byte for byte, and the Parquet table holds the same numbers."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq

from analysis.io import knee_table
from analysis.io.knee_table import write_knee_csv, write_knee_parquet


def _reference_csv(t, v) -> str:
    rows = ["time_s,flexion_deg"]
    for a, b in zip(t.tolist(), v.tolist(), strict=True):
        rows.append(f"{a:.6f}," + (f"{b:.6f}" if np.isfinite(b) else ""))
    return "\n".join(rows) + "\n"


def _values(n=20_000, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 128.0  # every odd sample's time is an exact tie at the 6th decimal
    v = rng.normal(0.0, 60.0, n)
    v[::37] = np.nan
    v[1:9] = [-0.0, 0.0, -1e-9, 5e-7, -2.5e-7, 1.0000005, 179.9999995, -180.0]
    # decimal halves that binary cannot hold exactly: the product x * 1e6 may round onto .5
    v[10:2010] = np.round(rng.normal(0, 60, 2000), 6) + 5e-7
    v[2010:2020] = [0.1234565, 2.0000025, 1e6 + 0.5e-6, 123456.7890125, 1e-300, 7e5, 3e8,
                    -1e9 + 0.25, 5e9, np.inf]  # fmt: skip
    return t, v


def test_csv_is_python_formatting_byte_for_byte(tmp_path, monkeypatch):
    t, v = _values()
    monkeypatch.setattr(knee_table, "CSV_ROWS_PER_PIECE", 4096)  # several pieces
    out = tmp_path / "k.csv"
    write_knee_csv(out, t, v)
    assert out.read_text() == _reference_csv(t, v)


def test_csv_of_no_rows_and_of_huge_values(tmp_path):
    write_knee_csv(tmp_path / "e.csv", np.zeros(0), np.zeros(0))
    assert (tmp_path / "e.csv").read_text() == "time_s,flexion_deg\n"
    t, v = np.array([0.0, 1.5e13]), np.array([2e12, np.nan])  # beyond the column-wise digits
    write_knee_csv(tmp_path / "h.csv", t, v)
    assert (tmp_path / "h.csv").read_text() == _reference_csv(t, v)


def test_parquet_holds_the_numbers_with_nulls(tmp_path):
    t, v = _values()
    out = tmp_path / "k.parquet"
    write_knee_parquet(out, t, v, sidecar="k.json")
    table = pq.read_table(out)
    assert table.column_names == ["time_s", "flexion_deg"]
    assert np.array_equal(table["time_s"].to_numpy(), t)
    got = table["flexion_deg"].to_numpy(zero_copy_only=False)
    finite = np.isfinite(v)
    assert np.array_equal(got[finite], v[finite])
    assert table["flexion_deg"].null_count == int((~finite).sum())
    assert table.schema.metadata[b"sidecar"] == b"k.json"
