"""The method on every real leg-trial of ``../shared/realdata/addbiomechanics-*``, both paths.

    .venv/bin/python bench/realdata_eval.py [--shared ../shared/realdata] [--out build/bench/realdata_eval]
    .venv/bin/python bench/realdata_eval.py --annotate   # rewrite data/realdata/annotation.csv

One row per leg-trial (``data/realdata/leg_trials.csv``) and path (``markers``: the file as a
user gives it to ``angle --markers``; ``imu``: its triads as virtual IMUs through
``flexion_from_imus``), default options, against the expert's OpenSim IK: the sign, the
zero-mean and absolute RMSE, the datum's rule, stated uncertainty (one sigma), confidence and
error, and the motion classes' agreement with the annotation (``analysis/evaluate.py``). Written
as ``<out>.csv`` and ``<out>.md``; the last lines count what the bounds of
``tests/test_realdata_motion.py`` count. The same for the other triads of the same clusters
(``data/realdata/other_triads.csv``, thigh and shank markers in two more columns), written
as ``<out>_other_triads.csv`` and ``.md``. ``--annotate`` rewrites the committed reference
timeline from the ``.mot`` files (``analysis/opensim/annotation.py``). Not a published
table: a clone without ``../shared`` cannot rebuild it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from analysis.errors import InputError, exit_status  # noqa: E402
from analysis.evaluate import (  # noqa: E402
    ANNOTATION_CSV,
    LEG_TRIALS_CSV,
    OTHER_TRIADS_CSV,
    annotation_table,
    evaluate_leg_trial,
    read_leg_trials,
)
from analysis.files import atomic_write_text  # noqa: E402
from analysis.report.tables import write_table  # noqa: E402

COLUMNS = [
    "trial", "leg", "path", "sign_right", "zero_mean_rmse_deg", "abs_rmse_deg", "datum_rule",
    "datum_uncertainty_deg", "datum_confident", "datum_error_deg", "label_agreement", "motion",
]  # fmt: skip


def evaluate_all(
    shared: Path,
    trials: pd.DataFrame,
    windows: pd.DataFrame,
    paths=("markers", "imu"),
    **transforms,
) -> pd.DataFrame:
    """One record per leg-trial of ``trials`` and path (:func:`evaluate_record`; ``transforms``,
    ``evaluate_leg_trial``'s ``markers_transform`` / ``imu_transform``, as
    bench/realdata_robustness.py passes them)."""
    rows = []
    for row in trials.itertuples(index=False):
        w = windows[(windows.folder == row.folder) & (windows.trial == row.trial)]
        rows.extend(evaluate_record(shared, row, path, w, **transforms) for path in paths)
    return pd.DataFrame(rows)


def evaluate_record(shared: Path, row, path: str, w: pd.DataFrame, **transforms) -> dict:
    """``evaluate_leg_trial`` as one table row: an input error recorded in the row (never
    silent), the confusion matrix left out, the triads' markers added."""
    try:
        rec = evaluate_leg_trial(shared, row, path, w, **transforms)
    except InputError as exc:
        rec = {"trial": row.trial, "leg": row.leg, "path": path, "motion": f"error: {exc}"}
    rec.pop("label_confusion", None)
    rec["thigh"], rec["shank"] = row.thigh, row.shank
    return rec


def summary(df: pd.DataFrame) -> list[str]:
    """The bounds of issue 23 counted over the table."""
    err, unc = df["datum_error_deg"].abs(), df["datum_uncertainty_deg"]
    ok_abs = (df["abs_rmse_deg"] <= 5.0) | (~df["datum_confident"] & (err <= unc))
    lines = [
        f"leg-trials x paths: {len(df)}; sign right: {int(df['sign_right'].sum())}",
        f"absolute RMSE <= 5 deg or flagged with the error covered: {int(ok_abs.sum())}",
        f"datum off by more than twice its stated uncertainty: {int((err > 2 * unc).sum())}",
        f"confident datums off by more than 5 deg: {int((df['datum_confident'] & (err > 5)).sum())}",
        f"label agreement >= 90 %: {int((df['label_agreement'] >= 0.9).sum())} of "
        f"{int(df['label_agreement'].notna().sum())}; median {df['label_agreement'].median():.2f}",
        f"absolute RMSE median {df['abs_rmse_deg'].median():.1f} deg, max {df['abs_rmse_deg'].max():.1f} deg",
    ]  # fmt: skip
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared" / "realdata")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "bench" / "realdata_eval")
    ap.add_argument("--annotate", action="store_true", help="rewrite data/realdata/annotation.csv")
    args = ap.parse_args(argv)

    def body() -> None:
        if not args.shared.is_dir():
            raise InputError(str(args.shared), "real-data folder not found (../shared/realdata)")
        trials = read_leg_trials(ROOT / LEG_TRIALS_CSV)
        if args.annotate:
            table = annotation_table(args.shared, trials)
            atomic_write_text(ROOT / ANNOTATION_CSV, table.to_csv(index=False, lineterminator="\n"))
            print(f"wrote {ANNOTATION_CSV}: {len(table)} windows")
            return
        windows = pd.read_csv(ROOT / ANNOTATION_CSV)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        other = args.out.with_name(args.out.name + "_other_triads")
        # the first table keeps its columns (its triads are in leg_trials.csv)
        for table, out, keep_triads in (
            (trials, args.out, False),
            (read_leg_trials(ROOT / OTHER_TRIADS_CSV), other, True),
        ):
            df = evaluate_all(args.shared, table, windows)
            if not keep_triads:
                df = df.drop(columns=["thigh", "shank"])
            lines = summary(df)
            write_table(df, out, float_format="%.4f")
            with open(out.with_suffix(".md"), "a", encoding="utf-8") as f:
                f.write("\n" + "\n".join(f"- {ln}" for ln in lines) + "\n")
            with pd.option_context("display.width", 250, "display.max_columns", 30):
                cols = [c for c in COLUMNS if c in df and c != "motion"]
                print(df[cols].round(2).to_string(index=False))
            print(f"{out.name}:")
            print("\n".join(lines))

    return exit_status(body)


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
