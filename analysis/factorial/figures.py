"""Figures of the factorial study (matplotlib; saved by the notebook with
:func:`analysis.report.figures.save_figure`).

* :func:`surface_figure` - the error surfaces: mean simulated-IMU RMSE0 over thigh placement
  alpha_T x soft-tissue magnitude (one panel per thigh W/L), and the measured-IMU excess over
  the simulated IMU over magnetic disturbance x orientation source (one panel per task).
* :func:`effects_figure` - every analysis' effect sizes (highest minus lowest level, deg, 95 %
  interval; :func:`analysis.factorial.analysis.contrasts`) as a forest plot.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.factorial.analysis import analysis_rows, surface

__all__ = ["surface_figure", "effects_figure"]


def _heatmap(ax, tab: pd.DataFrame, title: str, xlabel: str, ylabel: str, vmin, vmax, cmap):
    im = ax.imshow(
        tab.to_numpy(float), origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax
    )
    ax.set_xticks(
        range(tab.shape[1]), [f"{c:g}" if isinstance(c, float) else str(c) for c in tab.columns]
    )
    ax.set_yticks(
        range(tab.shape[0]), [f"{r:g}" if isinstance(r, float) else str(r) for r in tab.index]
    )
    for (i, j), v in np.ndenumerate(tab.to_numpy(float)):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return im


def surface_figure(df: pd.DataFrame):
    """Figure: (a) simIMU RMSE0 over alpha_T x STA magnitude per W/L (block placement_sta);
    (b) IMU - simIMU excess over magnetic disturbance x orientation source per task (block
    room_filter). Degrees."""
    place = analysis_rows(df, "placement_sta", "simIMU")
    room = analysis_rows(df, "room_filter", "IMU")
    wls = sorted(place["wl_thigh"].unique()) if len(place) else []
    motions = list(dict.fromkeys(room["motion"])) if len(room) else []
    ncol = max(len(wls), len(motions), 1)
    fig, axes = plt.subplots(2, ncol, figsize=(3.4 * ncol, 6.4), squeeze=False)
    if len(place):
        lo, hi = place["rmse0_fixed_deg"].min(), place["rmse0_fixed_deg"].quantile(0.98)
        for k, wl in enumerate(wls):
            sel = place[place["wl_thigh"] == wl]
            tab = surface(sel, "rmse0_fixed_deg", "alpha_T_deg", "sta_scale")
            im = _heatmap(
                axes[0, k],
                tab,
                f"(a) simIMU RMSE0, W/L {wl:g}",
                "STA x literature",
                "alpha_T (deg)",
                lo,
                hi,
                "viridis",
            )
        fig.colorbar(im, ax=axes[0, len(wls) - 1], label="RMSE0 (deg)")
    if len(room):
        lim = float(np.nanquantile(np.abs(room["excess_deg"]), 0.98))
        for k, mo in enumerate(motions):
            tab = surface(room[room["motion"] == mo], "excess_deg", "orientation", "mag_scale")
            im = _heatmap(
                axes[1, k],
                tab,
                f"(b) IMU - simIMU RMSE0, {mo}",
                "disturbance x room",
                "",
                -lim,
                lim,
                "RdBu_r",
            )
        fig.colorbar(im, ax=axes[1, len(motions) - 1], label="excess (deg)")
    for ax in axes.ravel():
        if not ax.has_data():
            ax.set_axis_off()
    fig.tight_layout()
    return fig


def effects_figure(effects: pd.DataFrame):
    """Forest plot of the effect sizes (deg) of every analysis, 95 % intervals."""
    e = effects.reset_index(drop=True)
    fig, ax = plt.subplots(figsize=(7.5, 0.32 * len(e) + 1.2))
    y = np.arange(len(e))[::-1]
    ax.errorbar(
        e["difference"],
        y,
        xerr=[e["difference"] - e["ci_lo"], e["ci_hi"] - e["difference"]],
        fmt="o",
        ms=3,
        color="k",
        ecolor="0.5",
        capsize=2,
    )
    labels = [
        f"{r.analysis}: {r.factor} {r.low:g} -> {r.high:g}"
        if isinstance(r.low, float)
        else f"{r.analysis}: {r.factor} {r.low} -> {r.high}"
        for r in e.itertuples()
    ]
    ax.set_yticks(y, labels, fontsize=7)
    ax.axvline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("effect on the response (deg): highest minus lowest level, 95 % CI")
    fig.tight_layout()
    return fig
