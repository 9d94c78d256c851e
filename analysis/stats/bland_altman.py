"""Agreement statistics: Bland-Altman analysis and Table 1 pooling (paper sections 3.5, 4.1).

Bland-Altman (Bland & Altman 1986, Lancet 327:307; 1999, Stat Methods Med Res 8:135), as the
paper reports it (section 4.1, Figure 5):

* a linear regression of the estimate on the truth, ``estimate = slope * truth + intercept``
  with r^2, n and the residual sum of squares SSE (the paper's "y = 1.03x - 0.03, r^2 = 0.81");
* the differences, their mean (static bias) with a one-sample t-test against zero, their
  standard deviation and the 95 % limits of agreement ``bias +- 1.96 SD``.

**Sign convention (used everywhere in this module):** ``difference = estimate - truth``
(the usual "new method minus reference" of Bland & Altman). This is the *negative* of the
paper's eq. 4a residual ``delta = theta_OpenSim - theta_estimated`` (used by
:mod:`analysis.core.kinematics.metrics` for RMSE, where the sign does not matter). A positive bias means the
IMU method reads more flexion than the truth.

Pooling (section 3.5): "All of the knee angles ... were concatenated" -- pooled statistics
are computed on the concatenation of all samples, not by averaging per-group statistics.

All angles in degrees (any consistent unit works; outputs are in the input unit).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from analysis.errors import InputError

__all__ = [
    "bland_altman",
    "bland_altman_pooled",
    "bland_altman_by_group",
    "rmse_table",
    "plot_bland_altman",
    "DIFFERENCE_CONVENTION",
]

DIFFERENCE_CONVENTION = "estimate - truth"


def _pairs(truth, estimate, where: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(truth, dtype=float).ravel()
    e = np.asarray(estimate, dtype=float).ravel()
    if t.shape != e.shape:
        raise InputError(where, f"truth and estimate differ in length ({t.size} vs {e.size})")
    ok = np.isfinite(t) & np.isfinite(e)
    return t[ok], e[ok]


def bland_altman(truth_deg, estimate_deg, *, agreement: float = 1.96) -> dict:
    """Bland-Altman statistics of paired angles (paper 3.5, 4.1; Bland & Altman 1986).

    Parameters
    ----------
    truth_deg, estimate_deg : equal-length arrays, degrees (e.g. OpenSim truth and the IMU
        method's knee flexion, one value per frame). Pairs where either is NaN/inf are dropped.
    agreement : multiple of the SD for the limits of agreement (1.96 -> 95 %).

    Returns
    -------
    dict with
      ``n`` (pairs used), ``n_dropped``;
      regression of estimate on truth (ordinary least squares, ``scipy.stats.linregress``):
      ``slope``, ``intercept`` (deg), ``r`` (Pearson), ``r2``, ``sse`` (deg^2, sum of squared
      regression residuals), ``slope_p`` (two-sided test of zero slope);
      differences ``d = estimate - truth`` (see module docstring): ``bias`` (mean d, deg),
      ``bias_t``, ``bias_p`` (two-sided one-sample t-test of mean d = 0,
      ``scipy.stats.ttest_1samp``), ``sd`` (SD of d, ddof = 1, deg), ``loa_lower``,
      ``loa_upper`` (``bias -+ agreement * sd``, deg), ``mean_of_pairs_min/max`` (range of the
      Bland-Altman x-axis), and ``convention`` = ``"estimate - truth"``.
      With fewer than 3 pairs every statistic is NaN (n is still reported). When the
      differences are constant (SD ~ 0) the t-test is degenerate: ``bias_p`` is 0 for a
      non-zero bias (``bias_t`` = +-inf) and NaN for a zero bias.
    """
    t_all = np.asarray(truth_deg, dtype=float).ravel()
    t, e = _pairs(truth_deg, estimate_deg, "bland_altman")
    n = int(t.size)
    out = {
        "n": n,
        "n_dropped": int(t_all.size - n),
        "convention": DIFFERENCE_CONVENTION,
    }
    keys = (
        "slope intercept r r2 sse slope_p bias bias_t bias_p sd loa_lower loa_upper "
        "mean_of_pairs_min mean_of_pairs_max"
    ).split()
    if n < 3:
        out.update(dict.fromkeys(keys, np.nan))
        return out
    d = e - t
    bias = float(d.mean())
    sd = float(d.std(ddof=1))
    if np.ptp(t) > 0:
        lr = sps.linregress(t, e)
        slope, intercept, r, slope_p = (
            float(lr.slope),
            float(lr.intercept),
            float(lr.rvalue),
            float(lr.pvalue),
        )
        sse = float(np.sum((e - (slope * t + intercept)) ** 2))
    else:
        slope = intercept = r = slope_p = sse = np.nan
    if sd > 1e-12 * max(1.0, abs(bias)):
        tt = sps.ttest_1samp(d, 0.0)
        bias_t, bias_p = float(tt.statistic), float(tt.pvalue)
    else:
        bias_t = np.inf * np.sign(bias) if bias != 0 else np.nan
        bias_p = 0.0 if bias != 0 else np.nan
    m = 0.5 * (t + e)
    out.update(
        slope=slope,
        intercept=intercept,
        r=r,
        r2=r * r,
        sse=sse,
        slope_p=slope_p,
        bias=bias,
        bias_t=bias_t,
        bias_p=bias_p,
        sd=sd,
        loa_lower=bias - agreement * sd,
        loa_upper=bias + agreement * sd,
        mean_of_pairs_min=float(m.min()),
        mean_of_pairs_max=float(m.max()),
    )
    return out


def bland_altman_pooled(
    pairs: Iterable[tuple[np.ndarray, np.ndarray]], *, agreement: float = 1.96
) -> dict:
    """Bland-Altman of several (truth, estimate) series pooled by concatenation (paper 3.5).

    pairs : iterable of ``(truth_deg, estimate_deg)`` array pairs (e.g. one per trial).
    Returns the :func:`bland_altman` dict of the concatenated samples.
    """
    ts, es = [], []
    for i, (t, e) in enumerate(pairs):
        t = np.asarray(t, dtype=float).ravel()
        e = np.asarray(e, dtype=float).ravel()
        if t.shape != e.shape:
            raise InputError(f"bland_altman_pooled:pair {i}", "truth and estimate differ in length")
        ts.append(t)
        es.append(e)
    if not ts:
        raise InputError("bland_altman_pooled", "no pairs given")
    return bland_altman(np.concatenate(ts), np.concatenate(es), agreement=agreement)


def bland_altman_by_group(
    data: pd.DataFrame,
    *,
    truth: str = "truth_deg",
    estimate: str = "estimate_deg",
    group: str = "subject",
    total_label: str = "Total",
) -> pd.DataFrame:
    """Bland-Altman per group (e.g. subject) plus a pooled ``Total`` row (paper 4.1, Figure 5).

    data : long table, one row per sample, with columns ``truth``, ``estimate`` (deg) and
    ``group``. Returns one row per group (in order of first appearance) and a last row
    ``total_label`` computed on all samples concatenated; columns as :func:`bland_altman`.
    """
    for c in (truth, estimate, group):
        if c not in data.columns:
            raise InputError(f"bland_altman_by_group:{c}", "column missing")
    rows = []
    for g, sub in data.groupby(group, sort=False):
        rows.append({group: g, **bland_altman(sub[truth].to_numpy(), sub[estimate].to_numpy())})
    rows.append(
        {group: total_label, **bland_altman(data[truth].to_numpy(), data[estimate].to_numpy())}
    )
    return pd.DataFrame(rows)


def rmse_table(
    per_trial: pd.DataFrame,
    *,
    rmse_columns: Sequence[str] | None = None,
    subject: str = "subject",
    n: str | Mapping[str, str] = "n",
    pooling: str = "samples",
    total_label: str = "Total",
) -> pd.DataFrame:
    """Table 1 of the paper: RMSE per subject and Total from per-trial RMSEs (section 4.1).

    Parameters
    ----------
    per_trial : one row per trial with columns ``subject``, ``trial``, the RMSE columns (deg)
        and ``n`` (number of samples the trial's RMSE was computed on, eq. 4's N). ``n`` may
        also be a mapping ``{rmse_column: n_column}`` when the analyses used different samples
        (e.g. ``{"rmse0_imu_deg": "n_imu", ...}``); every RMSE column must then be a key.
    rmse_columns : the RMSE columns to pool; default every column whose name contains
        ``"rmse"``.
    pooling :
        ``"samples"`` (default) -- sample-weighted RMS, ``sqrt(sum_i n_i RMSE_i^2 / sum_i n_i)``:
        exactly the RMSE of all the trials' residuals concatenated. For an absolute RMSE
        (eq. 4b) this equals the RMSE of the concatenation; for a zero-mean RMSE (eq. 4c) it
        is the RMS of the *per-trial* de-meaned residuals (each trial's own offset removed),
        which is what pooling trial-wise eq. 4c values can give. The paper's Total row lies
        between the mean and the RMS of its subject rows, consistent with this pooling.
        ``"trials"`` -- the unweighted mean of the trial RMSEs (subjects: mean of their
        trials; Total: mean over all trials).
        ``"both"`` -- the ``"samples"`` columns plus ``<col>_trialmean`` columns.

    Returns
    -------
    DataFrame, one row per subject (in order of first appearance) and a last ``Total`` row,
    with the pooled RMSE columns, ``n_trials`` and the summed sample-count column(s). Rows with NaN RMSE
    or n <= 0 are left out of that column's pooling (a trial can lack one analysis only).
    """
    if pooling not in ("samples", "trials", "both"):
        raise InputError("rmse_table:pooling", f"must be samples, trials or both, not {pooling!r}")
    cols, ncol = _rmse_columns(per_trial, rmse_columns, subject, n)
    rows = [
        {subject: s, **_pool_rmse(g, cols, ncol, pooling)}
        for s, g in per_trial.groupby(subject, sort=False)
    ]
    rows.append({subject: total_label, **_pool_rmse(per_trial, cols, ncol, pooling)})
    return pd.DataFrame(rows)


def _rmse_columns(
    per_trial: pd.DataFrame, rmse_columns, subject: str, n
) -> tuple[list[str], dict[str, str]]:
    """The RMSE columns to pool and each one's sample-count column, checked to exist."""
    cols = (
        list(rmse_columns)
        if rmse_columns is not None
        else [c for c in per_trial.columns if "rmse" in str(c).lower()]
    )
    if not cols:
        raise InputError("rmse_table", "no RMSE columns")
    ncol = dict(n) if isinstance(n, Mapping) else dict.fromkeys(cols, n)
    for c in [subject, *cols]:
        if c not in per_trial.columns:
            raise InputError(f"rmse_table:{c}", "column missing")
    for c in cols:
        if c not in ncol:
            raise InputError(f"rmse_table:{c}", "no sample-count column given for it")
        if ncol[c] not in per_trial.columns:
            raise InputError(f"rmse_table:{ncol[c]}", "column missing")
    return cols, ncol


def _pool_rmse(df: pd.DataFrame, cols: list[str], ncol: dict, pooling: str) -> dict:
    """One row of :func:`rmse_table`: trials, summed sample counts and each column pooled."""
    out = {"n_trials": int(len(df))}
    for nc in dict.fromkeys(ncol[c] for c in cols):
        out[nc] = int(np.nansum(df[nc].to_numpy(dtype=float)))
    for c in cols:
        v = df[c].to_numpy(dtype=float)
        w = df[ncol[c]].to_numpy(dtype=float)
        ok = np.isfinite(v) & np.isfinite(w) & (w > 0)
        rms = float(np.sqrt(np.sum(w[ok] * v[ok] ** 2) / w[ok].sum())) if ok.any() else np.nan
        mean = float(v[ok].mean()) if ok.any() else np.nan
        if pooling == "both":
            out[c], out[f"{c}_trialmean"] = rms, mean
        else:
            out[c] = rms if pooling == "samples" else mean
    return out


def plot_bland_altman(axes, truth_deg, estimate_deg, title: str = "", *, scatter_kw=None):
    """Draw the paper's two Bland-Altman panels (section 3.5, Figure 5).

    Parameters
    ----------
    axes : a pair of matplotlib Axes ``(ax_regression, ax_difference)``, or a Figure (two
        side-by-side axes are added to it).
    truth_deg, estimate_deg : paired angles, degrees; NaN pairs are dropped.
    title : figure-panel title prefix.

    Left panel: estimate vs truth, identity line, least-squares line, legend
    ``y = a x + b, r^2, SSE, n``. Right panel: ``pingouin.plot_blandaltman(estimate, truth)``,
    i.e. difference ``estimate - truth`` (this module's convention) against the mean of the
    pair, with bias and 95 % limits of agreement (pingouin 0.7 API, ``confidence=None`` so that
    no sampling bands are drawn). Deterministic (no randomness). Returns the two Axes.
    """
    import matplotlib.pyplot as plt  # noqa: F401  (backend chosen by the caller)
    import pingouin as pg
    from matplotlib.figure import Figure

    if isinstance(axes, Figure):
        ax_r, ax_d = axes.subplots(1, 2)
    else:
        ax_r, ax_d = axes
    t, e = _pairs(truth_deg, estimate_deg, "plot_bland_altman")
    if t.size < 3:
        raise InputError("plot_bland_altman", f"only {t.size} finite pairs")
    ba = bland_altman(t, e)
    kw = {"s": 2, "alpha": 0.3, "color": "tab:blue", "rasterized": True}
    kw.update(scatter_kw or {})
    ax_r.scatter(t, e, **kw)
    lo, hi = float(min(t.min(), e.min())), float(max(t.max(), e.max()))
    xx = np.array([lo, hi])
    ax_r.plot(xx, xx, color="0.6", lw=1, ls=":", label="identity")
    sign = "+" if ba["intercept"] >= 0 else "-"
    ax_r.plot(
        xx,
        ba["slope"] * xx + ba["intercept"],
        color="k",
        lw=1.5,
        label=(
            f"y = {ba['slope']:.2f}x {sign} {abs(ba['intercept']):.2f}\n"
            f"r² = {ba['r2']:.2f}, SSE = {ba['sse']:.3g}, n = {ba['n']}"
        ),
    )
    ax_r.set_xlabel("truth knee flexion (deg)")
    ax_r.set_ylabel("estimated knee flexion (deg)")
    ax_r.legend(loc="upper left", fontsize="small")
    ax_r.set_title(f"{title} regression".strip())
    pkw = {k: v for k, v in kw.items() if k in ("s", "alpha", "color", "rasterized")}
    pg.plot_blandaltman(
        pd.Series(e, name="estimate"), pd.Series(t, name="truth"), confidence=None, ax=ax_d, **pkw
    )
    ax_d.set_xlabel("mean of estimate and truth (deg)")
    ax_d.set_ylabel("estimate − truth (deg)")
    ax_d.set_title(f"{title} Bland–Altman (bias {ba['bias']:.2f}°)".strip())
    return ax_r, ax_d
