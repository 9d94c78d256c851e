"""Stage 07, overall performance: Table 1 (section 4.1) from the PCA and Seel stages' results.

Figure 2 is :func:`analysis.report.figures.figure2`; the Bland-Altman statistics and Figure 5
are :mod:`analysis.stats.bland_altman`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.stages.common import TRUTH_SOURCES

__all__ = ["TABLE1_COLUMNS", "TABLE1_N", "per_trial_wide", "table1"]

# ------------------------------------------------------------------------------ pooled: Table 1, Figure 2
TABLE1_COLUMNS = {
    "rmse0_simimu_deg": "RMSE0 (simIMU)",
    "rmse0_imu_deg": "RMSE0 (IMU)",
    "rmse0_simseel_deg": "RMSE0 (simSeel)",
    "rmse_abs_simimu_deg": "Absolute RMSE (simIMU)",
    # beside the paper's datum (eq. 3 as published): the auto and static datums
    # (analysis.core.datum.resolve); the paper reports none of these
    "rmse_abs_auto_simimu_deg": "Absolute RMSE (simIMU, auto datum)",
    "rmse_abs_static_simimu_deg": "Absolute RMSE (simIMU, static datum)",
    "rmse_abs_auto_imu_deg": "Absolute RMSE (IMU, auto datum)",
    "rmse_abs_static_imu_deg": "Absolute RMSE (IMU, static datum)",
}
#: the sample count each Table 1 column is pooled with
TABLE1_N = {
    "rmse0_simimu_deg": "n_simimu",
    "rmse_abs_simimu_deg": "n_simimu",
    "rmse0_imu_deg": "n_imu",
    "rmse0_simseel_deg": "n_simseel",
    "rmse_abs_auto_simimu_deg": "n_simimu",
    "rmse_abs_static_simimu_deg": "n_simimu",
    "rmse_abs_auto_imu_deg": "n_imu",
    "rmse_abs_static_imu_deg": "n_imu",
}


def per_trial_wide(pca: pd.DataFrame, seel: pd.DataFrame, truth: str) -> pd.DataFrame:
    """One row per analysed trial with Table 1's RMSEs against ``truth`` and each N: the
    paper's four, then the absolute RMSE with the ``auto`` and ``static`` datums (simIMU, IMU;
    NaN where the PCA stage's results have no such column or no static recording)."""
    p = pca[(pca["truth"] == truth) & pca["included"]]
    sim = p[p.estimator == "simIMU"].set_index(["subject", "trial"])
    imu = p[p.estimator == "IMU"].set_index(["subject", "trial"])
    s = seel[seel["included"]].set_index(["subject", "trial"])
    out = pd.DataFrame(index=sim.index)
    out["rmse0_simimu_deg"] = sim["rmse0_deg"]
    out["rmse_abs_simimu_deg"] = sim["rmse_abs_deg"]
    out["n_simimu"] = sim["n"]
    out["rmse0_imu_deg"] = imu["rmse0_deg"].reindex(out.index)
    out["n_imu"] = imu["n"].reindex(out.index)
    out["rmse0_simseel_deg"] = s[f"rmse0_{truth}_deg"].reindex(out.index)
    out["n_simseel"] = s[f"n_{truth}"].reindex(out.index)
    for datum in ("auto", "static"):
        for est, tab in (("simimu", sim), ("imu", imu)):
            col = f"rmse_abs_{datum}_deg"
            v = tab[col].reindex(out.index) if col in tab else np.nan
            out[f"rmse_abs_{datum}_{est}_deg"] = v
    return out.reset_index()


def _pool_rmse(df: pd.DataFrame, col: str, ncol: str, how: str) -> float:
    v, n = df[col].to_numpy(float), df[ncol].to_numpy(float)
    ok = np.isfinite(v) & np.isfinite(n) & (n > 0)
    if not ok.any():
        return np.nan
    if how == "samples":
        return float(np.sqrt(np.sum(n[ok] * v[ok] ** 2) / n[ok].sum()))
    return float(v[ok].mean())


def table1(pca: pd.DataFrame, seel: pd.DataFrame, truth: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table 1 (section 4.1) against ``truth``, and the long version against both truths.

    Per subject and Total, each column pooled over that subject's (or all) analysed trials by
    samples, ``sqrt(sum n_i RMSE_i^2 / sum n_i)`` (:func:`analysis.stats.bland_altman.rmse_table`'s
    ``"samples"``); the long table adds the unweighted trial means (``_trialmean``).
    """
    ncol = TABLE1_N

    def build(tr: str) -> pd.DataFrame:
        w = per_trial_wide(pca, seel, tr)
        rows = []
        order = sorted(w["subject"].unique(), key=lambda s: (len(s), s))
        for label, g in [*((s, w[w.subject == s]) for s in order), ("Total", w)]:
            row = {"subject": label, "n_trials": int(len(g))}
            for c in TABLE1_COLUMNS:
                row[c] = _pool_rmse(g, c, ncol[c], "samples")
                row[c + "_trialmean"] = _pool_rmse(g, c, ncol[c], "trials")
            rows.append(row)
        out = pd.DataFrame(rows)
        out.insert(0, "truth", tr)
        return out

    both = pd.concat([build(t) for t in TRUTH_SOURCES], ignore_index=True)
    main = both[both.truth == truth]
    table = main[["subject", "n_trials", *TABLE1_COLUMNS]].rename(
        columns={"subject": "Subject", **TABLE1_COLUMNS}
    )
    return table.reset_index(drop=True), both
