"""Explanatory random-intercept model of the per-trial RMSE (paper sections 3.5 and 4.2).

The paper models the zero-mean RMSE of the simulated-IMU knee angle per trial as a linear
function of the section 3.4 placement measures -- circumferential angle mean and SD of the
thigh and shank IMU (alpha_T, sigma_alpha_T, alpha_S, sigma_alpha_S, degrees), the thigh
width-to-length ratio W/L (dimensionless) and the median axis error e_axis (degrees) -- "along
with relevant interaction effects", with subject as a random intercept; terms are removed
when not significant at alpha = 0.1 and interpreted at alpha = 0.05 (Table 2, Figure 6).

Implementation (statsmodels ``MixedLM`` through the formula API,
``smf.mixedlm(formula, data, groups=data[subject])``, random intercept only):

* **Relevant two-way interactions** (default :data:`DEFAULT_INTERACTIONS`, our choice -- the
  paper does not list them): IMU motion x axis quality (sigma_alpha_T:e_axis,
  sigma_alpha_S:e_axis), placement x motion on the same segment (alpha_T:sigma_alpha_T,
  alpha_S:sigma_alpha_S) and soft tissue x motion (W/L:sigma_alpha_T, W/L:sigma_alpha_S).
* **Backward elimination** (:func:`backward_eliminate`) at ``alpha_remove = 0.1`` with
  marginality: a main effect is not eligible for removal while an interaction containing it
  remains; at each step the eligible term with the largest p-value is dropped if that p-value
  exceeds ``alpha_remove``. p-values are the Wald tests of REML fits.
* **REML vs ML:** coefficient estimates, standard errors and the elimination's Wald tests
  come from REML fits (``reml=True``, the usual choice for reported estimates and variance
  components). Likelihoods are only comparable between models with different fixed effects
  under ML, so the likelihood-ratio test against the intercept-only model and AIC/BIC use ML
  refits (``reml=False``) of the same rows.
* **z, not t:** statsmodels' MixedLM reports Wald statistics referred to the standard normal
  distribution; the table column is therefore ``z`` (the paper's Table 2 says t with
  F(3, 139), which suggests a different package; those df-based statistics have no direct
  MixedLM counterpart and are not reported).
* **R^2:** marginal and conditional R^2 of Nakagawa & Schielzeth (2013, Methods Ecol Evol
  4:133): ``var_f = Var(X beta)`` (variance of the fixed-effect predictions over the rows
  used, ddof = 0), ``var_a`` = random-intercept variance, ``var_e`` = residual variance (REML
  fit); ``R2m = var_f / (var_f + var_a + var_e)``, ``R2c = (var_f + var_a) / (...)``.
  The paper's "adjusted R^2 = 0.85" is not defined for a mixed model in a standard way and
  is not reproduced.

Robustness: rows with a missing value in any used column are dropped and counted; subjects
with a single trial are allowed and listed; perfectly collinear predictors raise
:class:`analysis.errors.InputError` naming the columns (before statsmodels would fail with a
LinAlgError); statsmodels warnings (e.g. ConvergenceWarning) are captured into the result,
never printed.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from scipy import stats as sps

from analysis.errors import InputError

__all__ = [
    "DEFAULT_MAIN_EFFECTS",
    "DEFAULT_INTERACTIONS",
    "DEFAULT_RESPONSE",
    "MixedModelResult",
    "fit_random_intercept",
    "backward_eliminate",
    "nakagawa_r2",
    "predict_fixed",
    "subject_adjusted",
]

DEFAULT_RESPONSE = "rmse0_simimu_deg"
DEFAULT_MAIN_EFFECTS = (
    "alpha_T_mean",
    "alpha_T_sd",
    "alpha_S_mean",
    "alpha_S_sd",
    "wl_thigh",
    "e_axis",
)
DEFAULT_INTERACTIONS = (
    ("alpha_T_sd", "e_axis"),
    ("alpha_S_sd", "e_axis"),
    ("alpha_T_mean", "alpha_T_sd"),
    ("alpha_S_mean", "alpha_S_sd"),
    ("wl_thigh", "alpha_T_sd"),
    ("wl_thigh", "alpha_S_sd"),
)


@dataclass
class MixedModelResult:
    """Result of :func:`backward_eliminate` (also used for a single fit).

    Attributes
    ----------
    table : DataFrame ``term, estimate, se, z, p`` of the reduced model's fixed effects (REML);
        units: response unit per predictor unit (the constant in the response unit).
    path : DataFrame of the elimination steps ``step, dropped, estimate, p, n_terms_left``
        (empty when nothing was dropped).
    terms : the fixed-effect terms kept (``"a"`` or ``"a:b"``), without the intercept.
    formula : the reduced model's formula.
    fit : statsmodels ``MixedLMResults`` of the reduced model, REML.
    ml_fit, null_ml_fit : ML fits of the reduced and intercept-only models (same rows).
    var_random_intercept, var_residual : REML variance components (response unit squared).
    r2_marginal, r2_conditional : Nakagawa & Schielzeth (2013).
    lrt_chi2, lrt_df, lrt_p : likelihood-ratio test reduced vs intercept-only (ML).
    aic, bic : of the reduced ML fit (k = fixed effects + 2 variance parameters);
        aic_null, bic_null likewise for the intercept-only model.
    n_obs, n_groups, n_dropped : rows used, subjects, rows dropped for missing values.
    single_trial_subjects : subjects with one row only (allowed, reported).
    converged : whether every REML/ML fit of the final models converged.
    warnings : captured warning messages, ``"<context>: <category>: <message>"``.
    response, group : column names used.
    """

    table: pd.DataFrame
    path: pd.DataFrame
    terms: list[str]
    formula: str
    fit: object
    ml_fit: object
    null_ml_fit: object
    var_random_intercept: float
    var_residual: float
    r2_marginal: float
    r2_conditional: float
    lrt_chi2: float
    lrt_df: int
    lrt_p: float
    aic: float
    bic: float
    aic_null: float
    bic_null: float
    n_obs: int
    n_groups: int
    n_dropped: int
    single_trial_subjects: list[str]
    converged: bool
    response: str
    group: str
    warnings: list[str] = field(default_factory=list)


def _term_name(t) -> str:
    if isinstance(t, str):
        return t
    return ":".join(t)


def _term_columns(term: str) -> list[str]:
    return term.split(":")


def _design(data: pd.DataFrame, terms: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Fixed-effect design matrix: intercept, then each term (product of its columns)."""
    cols = [np.ones(len(data))]
    names = ["Intercept"]
    for t in terms:
        v = np.ones(len(data))
        for c in _term_columns(t):
            v = v * data[c].to_numpy(dtype=float)
        cols.append(v)
        names.append(t)
    return np.column_stack(cols), names


def _check_rank(x: np.ndarray, names: list[str], where: str) -> None:
    """Raise InputError naming the collinear columns when ``x`` is rank deficient."""
    if x.shape[0] < x.shape[1]:
        raise InputError(where, f"{x.shape[0]} rows for {x.shape[1]} fixed-effect parameters")
    # scale columns so that the rank test is unit-independent
    norms = np.linalg.norm(x, axis=0)
    if np.any(norms == 0):
        zero = [n for n, v in zip(names, norms, strict=True) if v == 0]
        raise InputError(where, f"all-zero predictor column(s): {', '.join(zero)}")
    xs = x / norms
    _, s, vt = np.linalg.svd(xs, full_matrices=False)
    tol = s.max() * max(xs.shape) * np.finfo(float).eps * 1e3
    null = vt[s <= tol]
    if null.size:
        involved = [n for n, w in zip(names, np.abs(null).max(axis=0), strict=True) if w > 1e-6]
        raise InputError(
            where, f"perfectly collinear predictors (singular design): {', '.join(involved)}"
        )


def _prepare(data: pd.DataFrame, response: str, terms: Sequence[str], group: str):
    if not isinstance(data, pd.DataFrame):
        raise InputError("mixed_model:data", "expected a pandas DataFrame")
    needed = [response, group] + sorted({c for t in terms for c in _term_columns(t)})
    missing = [c for c in needed if c not in data.columns]
    if missing:
        raise InputError(f"mixed_model:{missing[0]}", f"column(s) missing: {', '.join(missing)}")
    d = data[needed].copy()
    num = [c for c in needed if c != group]
    for c in num:
        d[c] = pd.to_numeric(d[c], errors="coerce")
    ok = d[num].notna().all(axis=1) & np.isfinite(d[num].to_numpy(dtype=float)).all(axis=1)
    ok &= d[group].notna()
    d = d.loc[ok].reset_index(drop=True)
    d[group] = d[group].astype(str)
    return d, int((~ok).sum())


def _formula(response: str, terms: Sequence[str]) -> str:
    return f"{response} ~ " + (" + ".join(terms) if terms else "1")


def _fit(d: pd.DataFrame, response: str, terms: Sequence[str], group: str, reml: bool, ctx, log):
    """Fit with each optimiser of _FIT_METHODS in turn; keep the first converged finite fit.

    statsmodels' optimisers occasionally step into a degenerate variance (infinite
    likelihood, or a LinAlgError inside the score); such attempts are logged and the next
    optimiser is tried. If none converges, the finite fit with the highest likelihood is
    returned (``converged`` False, and the warnings say why).
    """
    best = None
    for method in _FIT_METHODS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                model = smf.mixedlm(_formula(response, terms), d, groups=d[group])
                res = model.fit(reml=reml, method=method)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
                res = None
                log.append(f"{ctx} [{method}]: {type(exc).__name__}: {exc}")
        for w in caught:
            log.append(
                f"{ctx} [{method}]: {w.category.__name__}: {' '.join(str(w.message).split())}"
            )
        if res is None or not np.isfinite(res.llf) or not np.all(np.isfinite(res.bse_fe)):
            if res is not None:
                log.append(f"{ctx} [{method}]: non-finite likelihood or standard errors, discarded")
            continue
        if res.converged:
            return res
        if best is None or res.llf > best.llf:
            best = res
    if best is None:
        raise InputError(f"mixed_model:{ctx}", "the model could not be fitted by any optimiser")
    return best


_FIT_METHODS = ("bfgs", "lbfgs", "powell", "nm")


def fit_random_intercept(
    data: pd.DataFrame,
    response: str = DEFAULT_RESPONSE,
    terms: Sequence = ("alpha_T_sd", "e_axis", ("alpha_T_sd", "e_axis")),
    *,
    group: str = "subject",
) -> MixedModelResult:
    """Fit one random-intercept model without elimination (paper 3.5; e.g. Table 2's model).

    Same inputs and result as :func:`backward_eliminate` with ``alpha_remove=None`` (nothing
    is dropped): ``terms`` are column names or ``(a, b)`` / ``"a:b"`` interactions.
    """
    return backward_eliminate(
        data,
        response,
        main_effects=(),
        interactions=(),
        group=group,
        alpha_remove=None,
        _terms=[_term_name(t) for t in terms],
    )


def nakagawa_r2(fit) -> tuple[float, float]:
    """Marginal and conditional R^2 (Nakagawa & Schielzeth 2013) of a random-intercept MixedLM fit.

    ``fit`` is a statsmodels MixedLMResults; returns (R2m, R2c) (dimensionless).
    """
    pred = np.asarray(fit.model.exog) @ np.asarray(fit.fe_params)
    var_f = float(np.var(pred))
    var_a = float(np.asarray(fit.cov_re)[0, 0])
    var_e = float(fit.scale)
    tot = var_f + var_a + var_e
    return var_f / tot, (var_f + var_a) / tot


def backward_eliminate(
    data: pd.DataFrame,
    response: str = DEFAULT_RESPONSE,
    *,
    main_effects: Sequence[str] = DEFAULT_MAIN_EFFECTS,
    interactions: Sequence = DEFAULT_INTERACTIONS,
    group: str = "subject",
    alpha_remove: float | None = 0.1,
    _terms: list[str] | None = None,
) -> MixedModelResult:
    """Random-intercept model of per-trial RMSE with backward elimination (paper 3.5, 4.2).

    Parameters
    ----------
    data : one row per trial: ``response`` (e.g. zero-mean RMSE, deg), the predictor columns
        (alpha_T_mean/sd, alpha_S_mean/sd in deg, wl_thigh dimensionless, e_axis in deg), and
        ``group`` (subject id).
    response : response column.
    main_effects : main-effect columns of the full model.
    interactions : two-way interactions, ``(a, b)`` tuples or ``"a:b"`` strings; their columns
        are added to the main effects if missing (marginality).
    group : random-intercept grouping column (subject).
    alpha_remove : removal threshold (paper: 0.1); None fits the full model without
        elimination. Interpret the final table at 0.05.

    Returns
    -------
    :class:`MixedModelResult`.

    Raises
    ------
    InputError : missing columns, too few rows or subjects, singular design (names the
    collinear columns).
    """
    terms = list(_terms) if _terms is not None else full_terms(main_effects, interactions)
    d, n_dropped = _prepare(data, response, terms, group)
    n_groups = int(d[group].nunique())
    if n_groups < 2:
        raise InputError(f"mixed_model:{group}", f"need at least 2 subjects, got {n_groups}")
    x, names = _design(d, terms)
    _check_rank(x, names, "mixed_model:design")
    counts = d[group].value_counts()
    log: list[str] = []
    fit, terms, path = _eliminate(d, response, terms, group, alpha_remove, log)
    table = pd.DataFrame(
        {
            "term": list(fit.fe_params.index),
            "estimate": fit.fe_params.to_numpy(),
            "se": fit.bse_fe.to_numpy(),
            "z": fit.tvalues[fit.fe_params.index].to_numpy(),
            "p": fit.pvalues[fit.fe_params.index].to_numpy(),
        }
    )
    ml = _fit(d, response, terms, group, False, "ML reduced", log)
    ml0 = _fit(d, response, [], group, False, "ML intercept-only", log)
    r2m, r2c = nakagawa_r2(fit)
    return MixedModelResult(
        table=table,
        path=pd.DataFrame(path, columns=["step", "dropped", "estimate", "p", "n_terms_left"]),
        terms=terms,
        formula=_formula(response, terms),
        fit=fit,
        ml_fit=ml,
        null_ml_fit=ml0,
        var_random_intercept=float(np.asarray(fit.cov_re)[0, 0]),
        var_residual=float(fit.scale),
        r2_marginal=r2m,
        r2_conditional=r2c,
        **_fit_statistics(ml, ml0, len(terms) + 1, len(d)),
        n_obs=len(d),
        n_groups=n_groups,
        n_dropped=n_dropped,
        single_trial_subjects=sorted(counts.index[counts == 1].tolist()),
        converged=bool(fit.converged and ml.converged and ml0.converged),
        response=response,
        group=group,
        warnings=log,
    )


def full_terms(main_effects: Sequence[str], interactions: Sequence) -> list[str]:
    """The full model's terms (section 3.5): main effects, plus the columns of every
    interaction (marginality), then the interactions."""
    inter = [_term_name(t) for t in interactions]
    mains = list(main_effects)
    for t in inter:
        mains += [c for c in _term_columns(t) if c not in mains]
    return mains + inter


def _eliminate(d, response, terms, group, alpha_remove, log) -> tuple:
    """Backward elimination at ``alpha_remove`` with marginality (section 4.2): refit by REML,
    drop the least significant eligible term (an interaction, or a main effect in no remaining
    interaction) while its p exceeds the threshold. Returns (final fit, terms, path rows)."""
    path, step = [], 0
    while True:
        fit = _fit(d, response, terms, group, True, f"REML step {step}", log)
        inter_now = [t for t in terms if ":" in t]
        eligible = [
            t for t in terms if ":" in t or not any(t in _term_columns(i) for i in inter_now)
        ]
        if alpha_remove is None or not eligible:
            return fit, terms, path
        pv = fit.pvalues[eligible]
        worst = str(pv.idxmax())
        if not pv[worst] > alpha_remove:
            return fit, terms, path
        step += 1
        terms = [t for t in terms if t != worst]
        path.append(
            {
                "step": step,
                "dropped": worst,
                "estimate": float(fit.fe_params[worst]),
                "p": float(pv[worst]),
                "n_terms_left": len(terms),
            }
        )


def _fit_statistics(ml, ml0, k_fe: int, n: int) -> dict:
    """Likelihood-ratio test of the reduced model against the intercept-only one (both by
    ML, ``k_fe`` fixed effects), and AIC/BIC of both (+2 variance parameters)."""
    lrt_df = k_fe - 1
    lrt = max(0.0, 2.0 * (float(ml.llf) - float(ml0.llf)))
    lrt_p = float(sps.chi2.sf(lrt, lrt_df)) if lrt_df > 0 else float("nan")

    def ic(llf, k):
        return -2.0 * llf + 2.0 * k, -2.0 * llf + k * np.log(n)

    aic, bic = ic(float(ml.llf), k_fe + 2)
    aic0, bic0 = ic(float(ml0.llf), 3)
    return {
        "lrt_chi2": lrt,
        "lrt_df": lrt_df,
        "lrt_p": lrt_p,
        "aic": aic,
        "bic": bic,
        "aic_null": aic0,
        "bic_null": bic0,
    }


def _fe_params(model) -> pd.Series:
    if isinstance(model, MixedModelResult):
        return model.fit.fe_params
    return model.fe_params


def predict_fixed(model, grid: pd.DataFrame) -> np.ndarray:
    """Fixed-effect (population) prediction of the response on a grid (paper Figure 6 lines).

    model : :class:`MixedModelResult` or a statsmodels MixedLMResults whose fixed-effect names
    are ``Intercept``, ``a`` and ``a:b``. grid : DataFrame with the predictor columns the model
    uses (same units as the fit). Returns (len(grid),) predictions in the response unit; the
    random intercepts are not included (they average to zero).
    """
    fe = _fe_params(model)
    terms = [t for t in fe.index if t != "Intercept"]
    missing = sorted({c for t in terms for c in _term_columns(t)} - set(grid.columns))
    if missing:
        raise InputError(f"predict_fixed:{missing[0]}", "column missing from the grid")
    x, _ = _design(grid, terms)
    return x @ fe.reindex(["Intercept", *terms]).to_numpy()


def subject_adjusted(data: pd.DataFrame, model: MixedModelResult) -> pd.DataFrame:
    """Response adjusted by each subject's estimated random intercept (paper Figure 6 points).

    Returns a copy of ``data`` with ``random_intercept`` (the subject's BLUP from the REML fit,
    response unit) and ``<response>_adjusted = response - random_intercept``. Subjects the model
    did not see (e.g. all their rows had missing values) get NaN.
    """
    if model.response not in data.columns or model.group not in data.columns:
        raise InputError("subject_adjusted", f"data needs {model.response} and {model.group}")
    re = {str(k): float(np.asarray(v)[0]) for k, v in model.fit.random_effects.items()}
    out = data.copy()
    out["random_intercept"] = out[model.group].astype(str).map(re).astype(float)
    out[f"{model.response}_adjusted"] = (
        pd.to_numeric(out[model.response], errors="coerce") - out["random_intercept"]
    )
    return out
