"""Stage 08, the explanatory mixed model (sections 3.5, 4.2): backward elimination of the
random-intercept model of :mod:`analysis.stats.mixed_model`, or a one-row table saying why it
cannot be estimated.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.stats.mixed_model import backward_eliminate

__all__ = ["fit_mixed_model"]


# ------------------------------------------------------------------------------ pooled: mixed model
def fit_mixed_model(data: pd.DataFrame, response: str, alpha_remove: float):
    """Backward-eliminated random-intercept model (section 4.2), or why it cannot be fitted.

    Returns ``(model, table2, fit, reason)``: ``model`` is None and ``reason`` says why when the
    design cannot be estimated (too few trials or subjects for the full model's parameters,
    a singular design); Table 2 then holds one row naming the reason, so the published table
    never silently disappears.
    """

    try:
        model = backward_eliminate(data, response, alpha_remove=alpha_remove)
    except InputError as exc:
        reason = str(exc)
        table = pd.DataFrame(
            [
                {
                    "term": f"not estimable: {reason}",
                    "estimate": np.nan,
                    "se": np.nan,
                    "z": np.nan,
                    "p": np.nan,
                }
            ]
        )
        fit = pd.DataFrame(
            [{"n_obs": len(data), "n_groups": data["subject"].nunique(), "reason": reason}]
        )
        return None, table, fit, reason
    fit = pd.DataFrame(
        [
            {
                "n_obs": model.n_obs,
                "n_groups": model.n_groups,
                "r2_marginal": model.r2_marginal,
                "r2_conditional": model.r2_conditional,
                "lrt_chi2": model.lrt_chi2,
                "lrt_df": model.lrt_df,
                "lrt_p": model.lrt_p,
                "aic": model.aic,
                "bic": model.bic,
                "var_random_intercept": model.var_random_intercept,
                "var_residual": model.var_residual,
                "converged": model.converged,
                "reason": "",
            }
        ]
    )
    return model, model.table.copy(), fit, ""
