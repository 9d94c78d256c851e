"""Analysis of the factorial study (paper sec. 3.5 and 4.2, refitted on designed data).

* :func:`anova` - per block, the designed factors' main effects and two-way interactions on a
  response (ordinary least squares with every factor categorical, the simulated subject as a
  blocking factor, type II sums of squares: statsmodels ``anova_lm(typ=2)``), with partial
  eta^2 = SS_effect / (SS_effect + SS_residual) and its 95 % interval from the noncentral F
  distribution (Steiger 2004, Psychol Methods 9:164: the noncentrality interval of the
  observed F, mapped by eta^2 = lambda / (lambda + df1 + df2 + 1)).
* :func:`contrasts` - effect sizes in degrees: for every factor, the difference between the
  marginal means of its highest and lowest level (the design is balanced within a block, so
  the other factors and the subjects average out) with a 95 % t interval from the residual
  mean square of the same model.
* :func:`surface` - the mean response over two factors (the error surfaces).
* :func:`mixed_model_refit` - the paper's explanatory model form (random intercept per
  subject; measured predictors alpha_T/alpha_S mean and SD, W/L, e_axis; backward elimination
  at 0.1, :func:`analysis.stats.mixed_model.backward_eliminate`) and Table 2's reduced form
  (:func:`analysis.stats.mixed_model.fit_random_intercept`) on the designed cells.
* :func:`imu_excess` - per cell and orientation source, the measured-IMU zero-mean RMSE minus
  the simulated IMU's (the part of the error the orientation filter adds).

Responses are per cell and estimator (:data:`analysis.factorial.cell.COLUMNS`), degrees: the
analyses use the zero-mean RMSE with the flexion sign fixed to the truth's (the waveform
error; how often the truth-free sign rule is right is reported separately, per block, task,
estimator and orientation source, in the ``summary`` table).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from scipy import optimize, stats
from statsmodels.stats.anova import anova_lm

from analysis.errors import InputError
from analysis.stats.mixed_model import backward_eliminate, fit_random_intercept

__all__ = [
    "block_rows",
    "varied_factors",
    "anova",
    "contrasts",
    "surface",
    "imu_excess",
    "mixed_model_refit",
    "partial_eta2_interval",
]


def block_rows(df: pd.DataFrame, block: str, estimator: str, orientation: str = "") -> pd.DataFrame:
    """The rows of one block and estimator ("simIMU", or "IMU" with an orientation source)
    that have a finite zero-mean RMSE (a method failure is in ``error``)."""
    sel = (df["block"] == block) & (df["estimator"] == estimator)
    if estimator == "IMU":
        sel &= df["orientation"] == orientation
    out = df[sel & np.isfinite(df["rmse0_fixed_deg"])].copy()
    return out.reset_index(drop=True)


def varied_factors(design, block: str) -> list[str]:
    """The factors a block varies (in the parameters file's order)."""
    for name, factors in design.blocks:
        if name == block:
            return [f for f, levels in factors if len(levels) > 1]
    raise InputError("factorial", f"no block {block!r} in design {design.name!r}")


def _formula(response: str, factors: list[str], subject: bool) -> str:
    terms = " + ".join(f"C({f})" for f in factors)
    rhs = f"({terms})**2" if len(factors) > 1 else terms
    return f"{response} ~ {rhs}" + (" + C(subject)" if subject else "")


def partial_eta2_interval(f_value: float, df1: float, df2: float, level: float = 0.95):
    """95 % interval of partial eta^2 from an observed F (noncentral F inversion, Steiger 2004)."""
    if not np.isfinite(f_value):
        return np.nan, np.nan
    a = (1.0 - level) / 2.0

    def lam(target):  # noncentrality whose F cdf at f_value equals target
        g = lambda x: stats.ncf.cdf(f_value, df1, df2, x) - target  # noqa: E731
        if g(0.0) < 0:
            return 0.0
        hi = max(10.0, 4.0 * f_value * df1)
        while g(hi) > 0:
            hi *= 2.0
        return optimize.brentq(g, 0.0, hi, xtol=1e-8)

    to_eta = lambda x: x / (x + df1 + df2 + 1.0)  # noqa: E731
    return to_eta(lam(1.0 - a)), to_eta(lam(a))


def _fit(data: pd.DataFrame, response: str, factors: list[str]):
    if data.empty:
        raise InputError("factorial", "no finite rows to fit")
    subject = data["subject"].nunique() > 1
    return smf.ols(_formula(response, factors, subject), data=data).fit()


def anova(data: pd.DataFrame, response: str, factors: list[str]) -> pd.DataFrame:
    """Type II ANOVA of ``response`` on the designed ``factors`` (all pairs interacting) with
    the subject as a block (module docstring). Columns: term, df, sum_sq, F, p, partial_eta2,
    partial_eta2_lo, partial_eta2_hi (95 %)."""
    fit = _fit(data, response, factors)
    tab = anova_lm(fit, typ=2)
    ss_res = float(tab.loc["Residual", "sum_sq"])
    df_res = float(tab.loc["Residual", "df"])
    rows = []
    for term, r in tab.iterrows():
        if term == "Residual":
            continue
        eta = r["sum_sq"] / (r["sum_sq"] + ss_res)
        lo, hi = partial_eta2_interval(float(r["F"]), float(r["df"]), df_res)
        name = term.replace("C(", "").replace(")", "")
        rows.append(
            {
                "term": name,
                "df": int(r["df"]),
                "sum_sq": r["sum_sq"],
                "F": r["F"],
                "p": r["PR(>F)"],
                "partial_eta2": eta,
                "partial_eta2_lo": lo,
                "partial_eta2_hi": hi,
            }
        )
    rows.append(
        {
            "term": "Residual",
            "df": int(df_res),
            "sum_sq": ss_res,
            "F": np.nan,
            "p": np.nan,
            "partial_eta2": np.nan,
            "partial_eta2_lo": np.nan,
            "partial_eta2_hi": np.nan,
        }
    )
    return pd.DataFrame(rows)


def contrasts(data: pd.DataFrame, response: str, factors: list[str]) -> pd.DataFrame:
    """Effect sizes (deg): highest minus lowest level's marginal mean of each factor, with a
    95 % t interval from the residual mean square of the :func:`anova` model. Columns: factor,
    low, high, mean_low, mean_high, difference, ci_lo, ci_hi, n_per_level."""
    fit = _fit(data, response, factors)
    mse, dfr = float(fit.mse_resid), float(fit.df_resid)
    t = stats.t.ppf(0.975, dfr)
    rows = []
    for f in factors:
        means = data.groupby(f)[response].agg(["mean", "size"])
        lo, hi = means.index.min(), means.index.max()
        if means.index.dtype == object:  # categorical: first and last level in the data order
            order = list(dict.fromkeys(data[f]))
            lo, hi = order[0], order[-1]
        d = float(means.loc[hi, "mean"] - means.loc[lo, "mean"])
        se = float(np.sqrt(mse * (1.0 / means.loc[lo, "size"] + 1.0 / means.loc[hi, "size"])))
        rows.append(
            {
                "factor": f,
                "low": lo,
                "high": hi,
                "mean_low": means.loc[lo, "mean"],
                "mean_high": means.loc[hi, "mean"],
                "difference": d,
                "ci_lo": d - t * se,
                "ci_hi": d + t * se,
                "n_per_level": int(means.loc[lo, "size"]),
            }
        )
    return pd.DataFrame(rows)


def surface(data: pd.DataFrame, response: str, rows: str, cols: str) -> pd.DataFrame:
    """Mean ``response`` over the levels of two factors (index ``rows``, columns ``cols``)."""
    return data.pivot_table(index=rows, columns=cols, values=response, aggfunc="mean", sort=True)


def imu_excess(df: pd.DataFrame, response: str = "rmse0_fixed_deg") -> pd.DataFrame:
    """Per cell and orientation source: IMU zero-mean RMSE minus the simulated IMU's (deg),
    with the cell's factor levels (``excess_deg``; NaN where either failed). The default
    response has the flexion sign fixed, so the excess is the orientation filter's and the
    gyroscope's share of the waveform error, not a sign decision's."""
    sim = df[df["estimator"] == "simIMU"].set_index("cell_index")[response]
    imu = df[df["estimator"] == "IMU"].copy()
    imu["rmse0_simimu_deg"] = imu["cell_index"].map(sim)
    imu["excess_deg"] = imu[response] - imu["rmse0_simimu_deg"]
    return imu.reset_index(drop=True)


def mixed_model_refit(data: pd.DataFrame):
    """The paper's mixed-model form on designed cells (rows of one estimator): returns
    ``(eliminated, table2_form)`` :class:`analysis.stats.mixed_model.MixedModelResult` s, the
    first from the full sec. 3.5 model by backward elimination at 0.1, the second Table 2's
    reduced model (sigma_alpha_T, e_axis and their interaction)."""
    d = data.drop(columns=["wl_thigh"]).rename(
        columns={
            "rmse0_fixed_deg": "rmse0_simimu_deg",
            "wl_thigh_actual": "wl_thigh",
            "e_axis_deg": "e_axis",
        }
    )
    d = d[
        [
            "subject",
            "rmse0_simimu_deg",
            "alpha_T_mean",
            "alpha_T_sd",
            "alpha_S_mean",
            "alpha_S_sd",
            "wl_thigh",
            "e_axis",
        ]
    ]
    elim = backward_eliminate(d, "rmse0_simimu_deg", alpha_remove=0.1)
    t2 = fit_random_intercept(
        d, "rmse0_simimu_deg", ("alpha_T_sd", "e_axis", ("alpha_T_sd", "e_axis"))
    )
    return elim, t2


#: the analyses of every block: (label, estimator, response); the measured IMU's are over
#: every orientation source of the block, the source being itself a factor
ANALYSES = (
    ("simIMU RMSE0", "simIMU", "rmse0_fixed_deg"),
    ("IMU RMSE0", "IMU", "rmse0_fixed_deg"),
    ("IMU - simIMU", "IMU", "excess_deg"),
)
_ANOVA_COLUMNS = [
    "analysis",
    "term",
    "df",
    "sum_sq",
    "F",
    "p",
    "partial_eta2",
    "partial_eta2_lo",
    "partial_eta2_hi",
    "n_rows",
]
_EFFECT_COLUMNS = [
    "analysis",
    "factor",
    "low",
    "high",
    "mean_low",
    "mean_high",
    "difference",
    "ci_lo",
    "ci_hi",
    "n_per_level",
    "n_rows",
]


def analysis_rows(df: pd.DataFrame, block: str, estimator: str, orientation: str = "*"):
    """Rows of one block and estimator with a finite response; for the IMU with
    ``excess_deg`` (:func:`imu_excess`), of one orientation source or all ("*")."""
    if estimator != "IMU":
        return block_rows(df, block, estimator)
    ex = imu_excess(df)
    ex = ex[(ex["block"] == block) & np.isfinite(ex["rmse0_fixed_deg"])]
    if orientation != "*":
        ex = ex[ex["orientation"] == orientation]
    return ex.reset_index(drop=True)


def study_tables(df: pd.DataFrame, design) -> dict[str, pd.DataFrame]:
    """ANOVA and effect-size tables of every block and analysis of :data:`ANALYSES`
    (``anova``, ``effects``; label ``"<block>: <analysis>"``), and per block and estimator the
    cells, failures, median RMSE0 and the share of correct flexion signs (``summary``)."""
    aov, eff = [], []
    for block, _ in design.blocks:
        fs0 = varied_factors(design, block)
        for label, est, resp in ANALYSES:
            data = analysis_rows(df, block, est)
            data = data[np.isfinite(data[resp])]
            fs = list(fs0) + (
                ["orientation"] if est == "IMU" and data["orientation"].nunique() > 1 else []
            )
            if len(data) <= 2 * len(fs) + 2 or not fs:
                continue
            name = f"{block}: {label}"
            aov.append(anova(data, resp, fs).assign(analysis=name, n_rows=len(data)))
            eff.append(contrasts(data, resp, fs).assign(analysis=name, n_rows=len(data)))
    summary = (
        df.assign(failed=df["error"] != "")
        .groupby(["block", "motion", "estimator", "orientation"], sort=False)
        .agg(
            cells=("cell_index", "nunique"),
            failed=("failed", "sum"),
            rmse0_median_deg=("rmse0_deg", "median"),
            rmse0_fixed_median_deg=("rmse0_fixed_deg", "median"),
            sign_correct_share=("sign_correct", "mean"),
        )
        .reset_index()
    )

    def cat(parts, cols):
        return pd.concat(parts, ignore_index=True)[cols] if parts else pd.DataFrame(columns=cols)

    return {
        "anova": cat(aov, _ANOVA_COLUMNS),
        "effects": cat(eff, _EFFECT_COLUMNS),
        "summary": summary,
    }


def mixed_model_table(elim, table2_form, paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """The refitted models next to the paper's Table 2 (``paper``: term, estimate, se, p)."""
    rows = []
    for label, m in (
        ("designed, backward-eliminated", elim),
        ("designed, Table 2 form", table2_form),
    ):
        for r in m.table.itertuples():
            rows.append(
                {
                    "model": label,
                    "term": r.term,
                    "estimate": r.estimate,
                    "se": r.se,
                    "z": r.z,
                    "p": r.p,
                    "r2_marginal": m.r2_marginal,
                    "r2_conditional": m.r2_conditional,
                    "n_obs": m.n_obs,
                }
            )
    names = {
        "Constant": "Intercept",
        "sigma_alpha_T": "alpha_T_sd",
        "sigma_alpha_T:e_axis": "alpha_T_sd:e_axis",
    }
    if paper is not None:  # its p-values are text ("<0.001"): the bound is kept
        for r in paper.itertuples():
            p = float(str(r.p).lstrip("<"))
            rows.append(
                {
                    "model": "paper Table 2 (t, not z)",
                    "term": names.get(r.term, r.term),
                    "estimate": float(r.estimate),
                    "se": float(r.se),
                    "z": float(r.t),
                    "p": p,
                    "r2_marginal": np.nan,
                    "r2_conditional": np.nan,
                    "n_obs": 143,
                }
            )
    return pd.DataFrame(rows)


def _effect(effects: pd.DataFrame, aov: pd.DataFrame, analysis: str, factor: str) -> str:
    e = effects[(effects["analysis"] == analysis) & (effects["factor"] == factor)]
    a = aov[(aov["analysis"] == analysis) & (aov["term"] == factor)]
    if e.empty or a.empty:
        return f"{factor}: not in the design"
    e, a = e.iloc[0], a.iloc[0]
    lo, hi = (f"{v:g}" if isinstance(v, float) else str(v) for v in (e["low"], e["high"]))
    return (
        f"{factor} {lo} -> {hi}: {e['difference']:+.2f} deg [{e['ci_lo']:+.2f}, {e['ci_hi']:+.2f}],"
        f" partial eta^2 {a['partial_eta2']:.2f} [{a['partial_eta2_lo']:.2f}, "
        f"{a['partial_eta2_hi']:.2f}], p = {a['p']:.2g}"
    )


def hypothesis2_answer(tables: dict) -> list[str]:
    """The numbers that answer the paper's hypothesis 2 (IMU location and soft tissue affect
    the accuracy) and its conclusion (orientation estimation matters more): one line per
    designed factor, effect in degrees of RMSE0 with 95 % intervals (:func:`contrasts`) and
    partial eta^2 with its interval (:func:`anova`)."""
    eff, aov = tables["effects"], tables["anova"]
    lines = []
    for name, factors in (
        ("placement_sta: simIMU RMSE0", ("alpha_T_deg", "alpha_S_deg", "sta_scale", "wl_thigh")),
        ("placement_sta: IMU RMSE0", ("alpha_T_deg", "sta_scale")),
        ("room_filter: IMU - simIMU", ("mag_scale", "orientation", "tau_acc_s", "motion")),
        ("sensor_state: IMU - simIMU", ("gyro_bias_sd_deg_s", "bias_scope", "warmup_s")),
        ("sta_axes: simIMU RMSE0", ("thigh_ml_rot_deg", "shank_sta_gain", "thigh_anterior_gain")),
        (
            "full: simIMU RMSE0",
            ("alpha_T_deg", "alpha_S_deg", "sta_scale", "wl_thigh", "mag_scale", "motion"),
        ),
        ("full: IMU - simIMU", ("mag_scale", "orientation", "motion")),
    ):
        if (eff["analysis"] == name).any():
            lines.append(f"{name}:")
            lines += [f"  {_effect(eff, aov, name, f)}" for f in factors]
    return lines
