"""Stage 09, paper versus reproduction: the 150 -> 143 trial accounting and the numbers of
Figures 2 and 4 that :func:`analysis.report.paper_comparison.compare` puts beside the paper's.
"""

from __future__ import annotations

import pandas as pd

from analysis.ingest.trial import accounting

__all__ = ["accounting_table", "accounting_dict", "fig2_numbers", "fig4_numbers"]


# ------------------------------------------------------------------------------ pooled: accounting, examples
def accounting_table(inventory: pd.DataFrame, exclusions: pd.DataFrame) -> pd.DataFrame:
    """The paper's 150 → 143 accounting (section 3.2) from the ingest inventories."""

    n_sub = inventory["subject"].nunique()
    n_tr = int(len(inventory) / max(n_sub, 1)) if n_sub else 0
    table = accounting(exclusions, n_subjects=n_sub, n_trials=n_tr)
    if int(table.iloc[0]["n_trials"]) != len(inventory):  # unequal trial counts per subject
        table.iloc[0, table.columns.get_loc("n_trials")] = len(inventory)
        table.iloc[-1, table.columns.get_loc("n_trials")] = int(inventory["included"].sum())
    return table


def accounting_dict(inventory: pd.DataFrame, exclusions: pd.DataFrame) -> dict:
    """Counts for :func:`analysis.report.paper_comparison.compare`."""
    out = {
        "n_subjects": int(inventory["subject"].nunique()),
        "recorded": int(len(inventory)),
        "analysed": int(inventory["included"].sum()),
    }
    for cat, n in exclusions["category"].value_counts().items():
        out[str(cat)] = int(n)
    return out


def fig2_numbers(pca: pd.DataFrame, subject: str, trial: int, truth: str = "opensim") -> dict:
    """Figure 2's legend numbers: estimator -> (absolute RMSE, zero-mean RMSE)."""
    r = pca[(pca.subject == subject) & (pca.trial == int(trial)) & (pca.truth == truth)]
    return {
        e: (float(g.iloc[0].rmse_abs_deg), float(g.iloc[0].rmse0_deg))
        for e, g in r.groupby("estimator")
    }


def fig4_numbers(circ: pd.DataFrame, subject: str, trial: int) -> dict:
    """Figure 4's legend numbers (circumferential angle means and SDs, deg)."""
    r = circ[(circ.subject == subject) & (circ.trial == int(trial))]
    if r.empty:
        return {}
    r = r.iloc[0]
    return {
        k: float(r[k])
        for k in ("alpha_T_mean", "alpha_T_sd", "alpha_S_mean", "alpha_S_sd")
        if k in r
    }
