"""Flexion sign rule on several synthetic cohorts: right / wrong / abstained, per rule and path.

    .venv/bin/python bench/sign_seeds.py --seeds 20180619 1 2 3 [--cache DIR]
        [--subjects Y1 Y2] [--trials 6 7] [--out table.csv] [--generate-only]
        [--true-geometry]

For each seed, the synthetic TUG cohort (:func:`analysis.cohort.generate.generate_cohort`, the
parameters of ``params/cohort.yaml`` with ``seed`` replaced) is generated and ingested
(:func:`analysis.ingest.trial.ingest_subject`, each subject's ``params/subjects/<S>.yaml``)
into ``--cache`` (default: ``sign_seeds`` in the system's temporary folder), once per
generator version: the cache folder is keyed by a hash of the cohort parameters and of the
generator's source (``analysis/cohort/*.py``), so a changed generator is regenerated, never
mixed with an old one. Then every analysed trial that the ingest kept is estimated on both
paths of the paper (section 3.3) exactly as the PCA stage does
(:func:`analysis.stages.pca.estimate_simimu` = markers, :func:`analysis.stages.pca.estimate_imu`
= measured IMUs), and the flexion sign is compared with the generator's truth
(``*_truth.mot``, column ``knee_flexion``) by the sign of the correlation.

Printed (and written to ``--out``): per seed, path and rule (``sign_evidence`` of
:class:`analysis.core.flexion.FlexionResult`) the number of trials on which the rule was
decisive and right, decisive and wrong, or abstained (not decisive); and per seed and path the
final decision: right and confident, right but flagged (``sign_confident`` false), wrong but
flagged, and **wrong and confident** (must be 0). Then, per path, the distribution of the
straight-leg reference's effective bias toward flexion (sensor placement plus the geometry
estimator's error, measured against the truth's datum) and, with ``--true-geometry`` (each
trial's world re-simulated for its true knee-centre -> sensor vectors), of the geometry
estimator's own error: the numbers behind the straight-leg bound of
:mod:`analysis.core.sign.decide`. The rule itself is documented in
``docs/sign-rule.md``; this script is the evidence behind it. One job at a time (the generator
runs single-process): about 4 s per trial to generate and ingest, 0.05 s to estimate.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.cohort import world  # noqa: E402
from analysis.cohort.generate import ANALYSED_TRIALS, GenerateRun, generate_cohort, load_params  # noqa: E402
from analysis.core.axis.pca import segment_frame  # noqa: E402
from analysis.core.kinematics.geometry import SegmentGeometry, straight_leg_angle  # noqa: E402
from analysis.core.sensors.simimu import simulated_imu  # noqa: E402
from analysis.errors import InputError  # noqa: E402
from analysis.ingest.store import read_ingested  # noqa: E402
from analysis.ingest.trial import ingest_subject  # noqa: E402
from analysis.io.manifest import read_manifest  # noqa: E402
from analysis.layout import PARAMS_DIR, ingest_path  # noqa: E402
from analysis.params import load_subject_params  # noqa: E402
from analysis.stages.common import read_truth, truth_on  # noqa: E402
from analysis.stages.ingest import ingest_options  # noqa: E402
from analysis.stages.pca import estimate_imu, estimate_simimu  # noqa: E402

#: |correlation| below this between estimate and truth: the sign is not defined by the trial
MIN_TRUTH_CORR = 0.5


def wrap_deg(x):
    """Angle(s) wrapped into [-180, 180) deg."""
    return (np.asarray(x, float) + 180.0) % 360.0 - 180.0


def generator_version(params: dict) -> str:
    """Hash of the generator: its source (``analysis/cohort/*.py``), the world parameters file
    and the cohort parameters without the seed (the same for every seed of one version)."""
    h = hashlib.sha256()
    h.update(repr(sorted((k, v) for k, v in params.items() if k != "seed")).encode())
    world_file = Path(params["world_params"])
    world_file = world_file if world_file.is_absolute() else ROOT / world_file
    h.update(world_file.read_bytes())
    for f in sorted((ROOT / "analysis" / "cohort").glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()[:12]


def generator_key(params: dict) -> str:
    """Cache key of one cohort: :func:`generator_version` and the seed."""
    return f"{generator_version(params)}_{int(params['seed'])}"


def cohort_for_seed(
    seed: int, cache: Path, subjects: list[str], trials: list[int]
) -> tuple[Path, Path, str]:
    """Generate and ingest the cohort of ``seed`` (once per generator version) into ``cache``.

    Returns ``(manifest path, build folder, generator key)``; the ingest files are at
    ``analysis.layout.ingest_path(build folder, subject, trial)``.
    """
    params = load_params(PARAMS_DIR / "cohort.yaml")
    params["seed"] = int(seed)
    key = generator_key(params)
    build = cache / f"seed{seed}_{key.split('_')[0]}"
    manifest = build / "manifest.csv"
    done = build / "done.txt"
    want = f"{','.join(subjects)} {','.join(map(str, trials))}"
    if done.is_file() and done.read_text() == want:
        return manifest, build, key
    generate_cohort(
        params,
        build / "data",
        manifest,
        subjects,
        trials,
        run=GenerateRun(jobs=1, progress=False, root=ROOT, static=False),
    )
    for s in subjects:
        p = load_subject_params(PARAMS_DIR / "subjects" / f"{s}.yaml")
        p["trials"] = [t for t in p["trials"] if t in trials]
        ingest_subject(manifest, s, ingest_options(p), out_dir=build / "ingest")
    done.write_text(want)
    return manifest, build, key


def true_knee_vectors(seed: int, subject: str, trial: int, triads: dict) -> dict:
    """The generator's true knee-centre -> sensor vectors of one trial, per path (its world
    re-simulated, :func:`analysis.cohort.world.simulate_trial`): the IMU housing frame (m) and
    the marker-triad frame of :func:`analysis.core.sensors.simimu.simulated_imu` (mm), averaged over
    the trial (the housings move on the soft tissue)."""
    params = load_params(PARAMS_DIR / "cohort.yaml")
    wp = world.load_world_params(str(ROOT / params["world_params"]))
    wp["seed"] = int(seed)
    spec = world.draw_subject(subject, world.world_rng(wp, subject), wp)
    plc = world.draw_placement(spec, trial, world.world_rng(wp, subject, trial, "placement"), wp)
    m = world.simulate_trial(spec, plc, trial, world.world_rng(wp, subject, trial, "motion"), wp)
    knee = np.asarray(m.bone_origin_m[f"shank_{m.side}"])
    imu = [
        np.mean(m.housing_R[g].inv().apply(np.asarray(m.housing_origin_m[g]) - knee), axis=0)
        for g in ("thigh", "shank")
    ]
    tri = []
    for labels in (triads["thigh"], triads["shank"]):
        si = simulated_imu(*[np.asarray(m.markers_m[lab]) * 1e3 for lab in labels], m.fs_hz)
        tri.append(np.nanmean(np.einsum("kji,kj->ki", si.d_lab_s, si.origin - knee * 1e3), 0))
    return {"IMU": imu, "markers": tri}


def _final_row(base: dict, r, flexion_deg, truth, true_u) -> tuple[dict, int]:
    """The final-decision row of one (trial, path) and the right vote in the PCA sign (0 when
    the truth does not define a sign): outcome, confidence, the straight-leg reference's
    effective bias toward flexion (placement + estimator; deg, from the truth's datum) and,
    with ``true_u``, the estimator's error against the true knee vectors (deg)."""
    ok = np.isfinite(truth) & np.isfinite(flexion_deg)
    corr = float(np.corrcoef(truth[ok], flexion_deg[ok])[0, 1])
    if abs(corr) < MIN_TRUTH_CORR:
        return {**base, "rule": "final", "outcome": "undefined", "detail": f"{corr}"}, 0
    c = int(np.sign(corr))
    offset = float(np.mean(c * flexion_deg[ok] - truth[ok]))
    row = {
        **base,
        "rule": "final",
        "outcome": "right" if c > 0 else "wrong",
        "confident": bool(r.sign_confident),
        "sign_rule": r.sign_rule,
        "straight_leg_bias_deg": float(wrap_deg(c * r.straight_leg_deg - offset)),
        "detail": " | ".join(r.warnings),
    }
    if true_u is not None:
        frames = [segment_frame(a)[0] for a in (r.axis_A, r.axis_B)]
        th0 = straight_leg_angle(SegmentGeometry(true_u[0], true_u[1], "truth", 0, 0), *frames)
        row["geometry_error_deg"] = float(wrap_deg(c * (r.straight_leg_deg - th0)))
    return row, c * r.sign_factor


def evaluate_seed(
    seed: int,
    manifest: Path,
    build: Path,
    subjects: list[str],
    trials: list[int],
    true_geometry: bool = False,
) -> pd.DataFrame:
    """One row per (trial, path, rule) plus one per (trial, path) for the final decision.

    Columns: seed, subject, trial, path ("markers" / "IMU"), rule ("final" for the decision),
    outcome ("right", "wrong", "abstained"), confident, sign_rule, straight_leg_bias_deg and,
    with ``true_geometry``, geometry_error_deg (final rows; :func:`_final_row`), detail.
    """
    man = read_manifest(manifest)
    rows = []
    for s in subjects:
        p = load_subject_params(PARAMS_DIR / "subjects" / f"{s}.yaml")
        for t in [t for t in p["trials"] if t in trials]:
            tr = read_ingested(ingest_path(build, s, t))
            if not tr.included:
                continue
            tt, td = read_truth(man, build, s, t, "generator", p["side"])
            truth = truth_on(tr.time_s, tt, td)
            triads = {"thigh": p["thigh_triad"], "shank": p["shank_triad"]}
            true_u = true_knee_vectors(seed, s, t, triads) if true_geometry else {}
            for path, est in (("markers", estimate_simimu(tr, p)), ("IMU", estimate_imu(tr, p))):
                base = {"seed": seed, "subject": s, "trial": t, "path": path}
                if est.result is None:
                    rows.append(
                        {**base, "rule": "final", "outcome": "no estimate", "detail": est.error}
                    )
                    continue
                row, right = _final_row(base, est.result, est.flexion_deg, truth, true_u.get(path))
                rows.append(row)
                for e in est.result.sign_evidence:
                    o = "abstained"
                    if e.decisive and e.vote != 0 and right != 0:
                        o = "right" if e.vote == right else "wrong"
                    rows.append({**base, "rule": e.rule, "outcome": o, "detail": e.detail})
    return pd.DataFrame(rows)


def geometry_table(df: pd.DataFrame) -> pd.DataFrame:
    """Distribution (deg) per path of the straight-leg reference's effective bias toward
    flexion and, when measured, of the geometry estimator's error, over all seeds."""
    fin = df[df["rule"] == "final"]
    cols = [c for c in ("straight_leg_bias_deg", "geometry_error_deg") if c in fin.columns]
    out = {}
    for c in cols:
        g = fin.groupby("path")[c]
        out[(c, "median")] = g.median()
        out[(c, "P90 |.|")] = g.apply(lambda x: x.abs().quantile(0.9))
        out[(c, "max |.|")] = g.apply(lambda x: x.abs().max())
        out[(c, "min")] = g.min()
        out[(c, "max")] = g.max()
    return pd.DataFrame(out).round(1)


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Counts per seed, path and rule; final decisions split by ``sign_confident``."""
    d = df.copy()
    fin = d["rule"] == "final"
    conf = d["confident"].fillna(False).astype(bool)
    d.loc[fin & conf & (d["outcome"] == "right"), "outcome"] = "right, confident"
    d.loc[fin & ~conf & (d["outcome"] == "right"), "outcome"] = "right, flagged"
    d.loc[fin & conf & (d["outcome"] == "wrong"), "outcome"] = "WRONG, CONFIDENT"
    d.loc[fin & ~conf & (d["outcome"] == "wrong"), "outcome"] = "wrong, flagged"
    tab = d.groupby(["seed", "path", "rule", "outcome"]).size().unstack(fill_value=0)
    cols = [
        c
        for c in (
            "right",
            "wrong",
            "abstained",
            "right, confident",
            "right, flagged",
            "wrong, flagged",
            "WRONG, CONFIDENT",
            "no estimate",
            "undefined",
        )
        if c in tab.columns
    ]
    return tab[cols]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "sign_seeds")
    ap.add_argument("--subjects", nargs="+", default=[f"Y{i}" for i in range(1, 16)])
    ap.add_argument("--trials", type=int, nargs="+", default=ANALYSED_TRIALS)
    ap.add_argument("--out", type=Path, default=None, help="CSV of every row (optional)")
    ap.add_argument("--generate-only", action="store_true")
    ap.add_argument(
        "--true-geometry",
        action="store_true",
        help="also re-simulate each trial's world for the true knee vectors (slower)",
    )
    args = ap.parse_args(argv)
    try:
        frames, keys = [], []
        for seed in args.seeds:
            man, build, key = cohort_for_seed(seed, args.cache, args.subjects, args.trials)
            keys.append(f"seed {seed}: generator version {key.split('_')[0]} ({build})")
            if not args.generate_only:
                frames.append(
                    evaluate_seed(seed, man, build, args.subjects, args.trials, args.true_geometry)
                )
    except InputError as e:
        print(f"error: {e.where}: {e.what}", file=sys.stderr)
        return 2
    print("\n".join(keys))
    if args.generate_only:
        return 0
    df = pd.concat(frames, ignore_index=True)
    if args.out is not None:
        df.to_csv(args.out, index=False)
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(summarise(df).to_string())
        print("\nstraight-leg reference, deg (bias toward flexion; estimator error):")
        print(geometry_table(df).to_string())
    bad = df[(df["rule"] == "final") & (df["outcome"] == "wrong") & df["confident"].eq(True)]
    for _, r in bad.iterrows():
        print(
            f"WRONG AND CONFIDENT: seed {r.seed} {r.subject} trial {r.trial} {r.path} {r.sign_rule}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
