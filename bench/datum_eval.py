"""Evaluation of the absolute-angle datums (analysis.core.datum.resolve) on the cohort and real data.

Figures to read, not pass/fail tests. For every analysed trial of the subjects given, the PCA
stage's own function (:func:`analysis.stages.pca.pca_subject`) computes the paper's, the auto
and the static datum for both estimators; this script summarises their absolute RMSE (eq. 4b)
and datum error (mean estimate - truth) against both truths, prints Table 1 with the new
columns, the re-strapping limit of a static trial carried to other trials (the within-subject
spread of the ideal datum), and the same datums on the real recordings of
``../shared/realdata`` (OpenSim walking trial against its IK reference; treadmill Vicon trials
against the knee angle of their virtual joint centres, see :func:`vicon_joint_centre_angle`).

    python bench/datum_eval.py --manifest MANIFEST --build BUILD --out DIR [--subjects Y1,Y2]

Writes ``DIR/datum_per_trial.csv``, ``DIR/datum_table1.csv``, ``DIR/datum_real.csv`` and
``DIR/datum_summary.md`` (the printed text).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.core.estimate import flexion_from_triads  # noqa: E402
from analysis.core.kinematics.filtering import PAPER_LOWPASS_HZ  # noqa: E402
from analysis.core.kinematics.metrics import rmse  # noqa: E402
from analysis.core.kinematics.rotations import wrap_deg  # noqa: E402
from analysis.core.options import MethodOptions  # noqa: E402
from analysis.files import read_results  # noqa: E402
from analysis.ingest.trial import ingest_markers  # noqa: E402
from analysis.io.manifest import read_manifest  # noqa: E402
from analysis.io.markers import read_markers  # noqa: E402
from analysis.layout import PARAMS_DIR  # noqa: E402
from analysis.params import load_subject_params  # noqa: E402
from analysis.stages.bland_altman import TABLE1_COLUMNS, table1  # noqa: E402
from analysis.stages.pca import pca_subject  # noqa: E402

DATUM_COLS = {"paper": "rmse_abs_deg", "auto": "rmse_abs_auto_deg", "static": "rmse_abs_static_deg"}
OFFSET_COLS = {"paper": "offset_deg", "auto": "offset_auto_deg", "static": "offset_static_deg"}


def cohort_rows(manifest: Path, build: Path, subjects: list[str]) -> pd.DataFrame:
    """The PCA stage's per-trial rows (all datums) for the subjects, analysed trials only."""
    man = read_manifest(manifest)
    out = []
    for s in subjects:
        sp = load_subject_params(PARAMS_DIR / "subjects" / f"{s}.yaml")
        rows, _ = pca_subject(man, build, sp)
        out.append(rows)
        print(f"  {s}: {len(rows) // 4} trials", flush=True)
    df = pd.concat(out, ignore_index=True)
    return df[df["included"]].reset_index(drop=True)


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Median / max over trials of the absolute RMSE and |datum error| per estimator, truth and
    datum (datum error = mean(estimate - truth) = -offset)."""
    rows = []
    for (est, truth), g in df.groupby(["estimator", "truth"]):
        for d, col in DATUM_COLS.items():
            v = g[col].dropna()
            e = g[OFFSET_COLS[d]].dropna().abs()
            rows.append(
                {
                    "estimator": est,
                    "truth": truth,
                    "datum": d,
                    "n_trials": len(v),
                    "abs_rmse_median_deg": v.median() if len(v) else np.nan,
                    "abs_rmse_max_deg": v.max() if len(v) else np.nan,
                    "datum_error_median_deg": e.median() if len(e) else np.nan,
                    "datum_error_max_deg": e.max() if len(e) else np.nan,
                    "rmse0_median_deg": g["rmse0_deg"].median(),
                }
            )
    return pd.DataFrame(rows)


def restrap_limit(df: pd.DataFrame) -> pd.DataFrame:
    """Within-subject spread of the ideal datum (the paper datum's offset from the generator
    truth) across a subject's trials: what re-strapping between trials does to any datum
    carried from one trial (e.g. the static one) to another."""
    g = df[(df.truth == "generator")]
    out = []
    for est, h in g.groupby("estimator"):
        sd = h.groupby("subject")["offset_deg"].std()
        out.append(
            {
                "estimator": est,
                "pooled_within_subject_sd_deg": float(np.sqrt((sd**2).mean())),
                "min_subject_sd_deg": float(sd.min()),
                "max_subject_sd_deg": float(sd.max()),
            }
        )
    return pd.DataFrame(out)


def _triad(pts, labels, names):
    return [pts[:, labels.index(n)] for n in names]


def _real_row(name, leg, x_deg, datums, ref_deg, note=""):
    out = {"recording": name, "leg": leg, "note": note}
    for d, dr in datums.items():
        if not np.isfinite(dr.value_deg):
            continue
        m = rmse(ref_deg, wrap_deg(x_deg - dr.value_deg))
        out[f"{d}_abs_rmse_deg"] = m.absolute
        out[f"{d}_datum_error_deg"] = -m.mean_offset
        out[f"{d}_rule"] = dr.rule
        out[f"{d}_uncertainty_deg"] = dr.uncertainty_deg
    out["rmse0_deg"] = rmse(ref_deg, x_deg).zero_mean
    return out


def opensim_walk(folder: Path) -> list[dict]:
    """The OpenSim example walking trial (markers_walk.trc, IK reference coordinates.sto)."""
    md = read_markers(folder / "markers_walk.trc")
    pts, _ = ingest_markers(md, {"lowpass_hz": PAPER_LOWPASS_HZ, "gap_fill_max_frames": 10})
    lines = (folder / "coordinates.sto").read_text().splitlines()
    end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    ref = pd.read_csv(folder / "coordinates.sto", sep="\t", skiprows=end + 1)
    t = md.start_time_s + np.arange(md.n_frames) / md.rate_hz
    rows = []
    for side, thigh, shank in (
        ("r", "R.TH1,R.TH2,R.TH3", "R.SH1,R.SH2,R.SH3"),
        ("r", "R.TH1,R.TH2,R.TH3", "R.SH2,R.SH3,R.SH4"),
        ("l", "L.TH1,L.TH2,L.TH3", "L.SH1,L.SH2,L.SH3"),
        ("l", "L.TH1,L.TH2,L.TH4", "L.SH1,L.SH2,L.SH3"),
    ):
        est = flexion_from_triads(
            _triad(pts, md.labels, thigh.split(",")),
            _triad(pts, md.labels, shank.split(",")),
            md.rate_hz,
            MethodOptions(datum="paper"),
        )
        col = f"/jointset/walker_knee_{side}/knee_angle_{side}/value"
        ref_deg = np.degrees(np.interp(t, ref["time"], ref[col], left=np.nan, right=np.nan))
        rows.append(
            _real_row("opensim-moco-walk", side, est.result.flexion_deg, est.datums, ref_deg,
                      f"{thigh} / {shank}; reference IK+RRA")
        )  # fmt: skip
    return rows


def vicon_joint_centre_angle(pts, labels, s: str) -> np.ndarray:
    """Knee angle of the virtual joint centres of a Vicon file: the angle between hip -> knee
    and knee -> ankle centres (``<s>HJC``, ``<s>KJC``, ``<s>AJC``) projected on the plane
    perpendicular to the femoral condyle line (``<s>LFC`` - ``<s>MFC``), deg (unsigned, so a
    hyperextension reads as flexion)."""
    p = {k: pts[:, labels.index(f"{s}{k}")] for k in ("HJC", "KJC", "AJC", "LFC", "MFC")}
    ax = p["LFC"] - p["MFC"]
    ax /= np.linalg.norm(ax, axis=1, keepdims=True)
    tv, sv = p["HJC"] - p["KJC"], p["KJC"] - p["AJC"]
    tv = tv - (tv * ax).sum(1, keepdims=True) * ax
    sv = sv - (sv * ax).sum(1, keepdims=True) * ax
    c = (tv * sv).sum(1) / np.linalg.norm(tv, axis=1) / np.linalg.norm(sv, axis=1)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def vicon_treadmill(folder: Path) -> list[dict]:
    """The two treadmill Vicon files against their joint-centre knee angle (gaps bridged up to
    0.1 s, frames where any of the markers is missing are left out)."""
    rows = []
    for f in ("walking2.c3d", "walking5.c3d"):
        md = read_markers(folder / f)
        pts, _ = ingest_markers(md, {"lowpass_hz": PAPER_LOWPASS_HZ, "gap_fill_max_frames": 25})
        for s in "RL":
            est = flexion_from_triads(
                _triad(pts, md.labels, [f"{s}TH{i}" for i in (1, 2, 3)]),
                _triad(pts, md.labels, [f"{s}TB{i}" for i in (1, 2, 3)]),
                md.rate_hz,
                MethodOptions(datum="paper"),
            )
            ref = vicon_joint_centre_angle(pts, md.labels, s)
            rows.append(
                _real_row(f"vicon-c3d/{f}", s.lower(), est.result.flexion_deg, est.datums, ref,
                          "reference: joint-centre angle")
            )  # fmt: skip
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--subjects", default=",".join(f"Y{i}" for i in range(1, 16)))
    ap.add_argument("--realdata", default=str(ROOT.parent / "shared" / "realdata"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    subjects = a.subjects.split(",")
    pd.set_option("display.width", 250, "display.max_columns", 40)
    lines = []

    def say(x=""):
        print(x)
        lines.append(str(x))

    df = cohort_rows(Path(a.manifest), Path(a.build), subjects)
    df.to_csv(out / "datum_per_trial.csv", index=False)
    say("## Cohort: absolute RMSE and datum error per trial (analysed trials)")
    say(summary(df).round(2).to_string(index=False))
    say("\n## Re-strapping limit of a datum carried between trials (generator truth)")
    say(restrap_limit(df).round(2).to_string(index=False))
    say("\n## auto datum: deciding rule (trials)")
    say(df[df.truth == "generator"].groupby(["estimator", "datum_auto_rule"]).size().to_string())
    seel = read_results(a.build, "seel", subjects)
    for truth in ("opensim", "generator"):
        t1, _ = table1(df, seel, truth)
        say(f"\n## Table 1 against the {truth} truth")
        say(t1.round(2).to_string(index=False))
        if truth == "opensim":
            t1.to_csv(out / "datum_table1.csv", index=False)
    real = Path(a.realdata)
    if real.is_dir():
        r = pd.DataFrame(
            opensim_walk(real / "opensim-moco-walk") + vicon_treadmill(real / "vicon-c3d")
        )
        r.to_csv(out / "datum_real.csv", index=False)
        say("\n## Real recordings")
        cols = [c for c in r.columns if c.endswith(("_deg", "_rule")) or c in ("recording", "leg")]
        say(r[cols].round(2).to_string(index=False))
    else:
        say(f"\n(real data folder absent: {real})")
    say(f"\nTable 1 columns: {', '.join(TABLE1_COLUMNS.values())}")
    (out / "datum_summary.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
