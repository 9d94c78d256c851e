"""The command's cost against the recording's length (issue 26): ``angle --imu FILE.h5`` end to
end on periodic two-sensor Opal files of 1 h, 4 h and 24 h at 128 Hz.

    .venv/bin/python bench/cost_vs_length.py [--hours 1 4 24] [--runs 3] [--out build/bench]

The files are :mod:`bench.long_recording`'s (the cohort generator's TUG trials, a sit-to-stand
test, a walk and a standing trial tiled with long sits), written into ``--out`` when absent and
never committed. Each length is run ``--runs`` times as a child process (a fresh interpreter:
imports, read, method, CSV and sidecar written); the table gives the median wall time, the
largest peak resident memory of the child (``wait4``'s ``ru_maxrss``), the wall time as a
multiple of ``../shared/tools/calib.py`` (when that file is beside the repository; run once
before and once after, the median of the two) and the ratio to the 1-h time. The slope of
``log time`` against ``log length`` (least squares over the lengths) says how the cost grows:
1 is linear. A recording longer than 2 h is read in pieces (:mod:`analysis.core.daylong`), a
shorter one whole, so the 1-h point is the whole-file path. Writes ``cost_vs_length.csv``,
``cost_vs_length.md`` and the log-log plot ``cost_vs_length.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "bench"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

CALIB = ROOT.parent / "shared" / "tools" / "calib.py"


def calib_s() -> float | None:
    """``calib.py``'s printed figure (s), or None without it."""
    if not CALIB.is_file():
        return None
    r = subprocess.run([sys.executable, str(CALIB)], capture_output=True, text=True, check=True)
    return float(r.stdout.split()[-1])


def run_once(path: Path, out: Path) -> tuple[float, float]:
    """One ``angle --imu`` child: (wall s, peak RSS MB)."""
    from long_recording import LABELS

    cmd = [sys.executable, "-m", "analysis", "angle", "--imu", str(path),
           "--thigh", LABELS["thigh"], "--shank", LABELS["shank"], "--out", str(out)]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode() if proc.stderr else ""
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {err.strip()}")
    return wall, usage.ru_maxrss / 1024.0


def bench_lengths(hours, runs: int, out_dir: Path) -> list[dict]:
    """The table's rows (module docstring)."""
    import numpy as np
    from long_recording import write_long_opal

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    for h in hours:
        f = out_dir / f"day_{h:g}h.h5"
        if not f.is_file():
            write_long_opal(f, h)
        files[h] = f
    c0 = calib_s()
    rows = []
    for h in hours:
        walls, rss = [], []
        for _ in range(runs):
            w, m = run_once(files[h], out_dir / f"knee_{h:g}h.csv")
            walls.append(w)
            rss.append(m)
        rows.append({"hours": h, "wall_s": statistics.median(walls), "walls_s": walls,
                     "peak_rss_mb": max(rss)})  # fmt: skip
    c1 = calib_s()
    calib = None if c0 is None else statistics.median([c0, c1])
    base = rows[0]["wall_s"]
    for r in rows:
        r["calib_s"] = calib
        r["x_calib"] = None if calib is None else r["wall_s"] / calib
        r["x_first"] = r["wall_s"] / base
    if len(rows) > 1:
        slope = float(np.polyfit(np.log([r["hours"] for r in rows]),
                                 np.log([r["wall_s"] for r in rows]), 1)[0])  # fmt: skip
    else:
        slope = float("nan")
    for r in rows:
        r["slope"] = slope
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| length | wall (s, median) | peak RSS (MB) | x calib | x first length |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        xc = "" if r["x_calib"] is None else f"{r['x_calib']:.1f}"
        lines.append(
            f"| {r['hours']:g} h | {r['wall_s']:.2f} | {r['peak_rss_mb']:.0f} | {xc} | "
            f"{r['x_first']:.1f} |"
        )
    calib = rows[0]["calib_s"]
    walls = "; ".join(
        "{:g} h: {}".format(r["hours"], ", ".join(f"{w:.1f}" for w in r["walls_s"])) for r in rows
    )
    lines.append("")
    lines.append(
        f"slope of log time against log length: {rows[0]['slope']:.2f} (1 = linear); calib "
        + ("not found" if calib is None else f"{calib:.3f} s")
        + f" (median of one run before and one after); every run's wall (s): {walls}"
    )
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    h = np.array([r["hours"] for r in rows], float)
    t = np.array([r["wall_s"] for r in rows], float)
    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    ax.loglog(h, t, "o-", label="angle --imu, end to end")
    ax.loglog(h, t[0] * h / h[0], ":", color="grey", label="linear from the first length")
    ax.set_xlabel("recording length (h)")
    ax.set_ylabel("wall time (s, median)")
    ax.set_title(f"cost against length: slope {rows[0]['slope']:.2f}", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, nargs="+", default=[1.0, 4.0, 24.0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "build" / "bench"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = bench_lengths(args.hours, args.runs, out)
    text = table(rows)
    import pandas as pd

    pd.DataFrame(rows).drop(columns=["walls_s"]).to_csv(out / "cost_vs_length.csv", index=False)
    (out / "cost_vs_length.md").write_text(text + "\n")
    plot(rows, out / "cost_vs_length.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
