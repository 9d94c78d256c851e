"""Figures: deterministic saving and the paper's figures (2, 4 and 6).

:func:`configure` fixes the style and the metadata that would make files differ between runs;
:func:`save_figure` writes ``<stem>.png`` and ``<stem>.pdf`` atomically, with
``<stem>.data.json`` (:func:`figure_record`, what ``make check`` compares). :func:`figure2`,
:func:`figure4` and :func:`figure6` draw the paper's Figures 2, 4 and 6 from the stages' result
tables (Figure 5, Bland-Altman, is :func:`analysis.stats.bland_altman.plot_bland_altman`);
:func:`figure_datum_error` the datum error per trial of the paper's, the auto and the static
absolute-angle datums (not in the paper).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd

from analysis.files import atomic_path, atomic_write_text
from analysis.stats.mixed_model import predict_fixed, subject_adjusted

__all__ = [
    "placeholder_figure",
    "figure2",
    "figure4",
    "term_effects",
    "figure6",
    "DATUM_OFFSETS",
    "figure_datum_error",
    "configure",
    "save_figure",
    "RECORD_QUANTILES",
    "figure_record",
    "record_json",
]


def placeholder_figure(text: str, size: tuple[float, float] = (10, 4)):
    """A figure that only says why it has nothing to show (e.g. a panel for a second subject
    in a one-subject study), so that every published figure file exists and explains itself."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=size)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_axis_off()
    return fig


def figure2(
    series: pd.DataFrame, pca: pd.DataFrame, subject: str, trial: int, truth: str, why: str = ""
):
    """Figure 2: knee angle of one trial, IMU, simIMU and truth, RMSEs in the legend.

    ``why`` (e.g. :data:`analysis.report.examples.RULE`) says in the title how the trial was
    chosen (:func:`analysis.report.examples.figure2_trial`).
    """
    import matplotlib.pyplot as plt

    s = series[(series.subject == subject) & (series.trial == int(trial))]
    if s.empty:
        return placeholder_figure(f"{subject} trial {trial} not in this run", (8, 3.6))
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(
        s.time_s,
        s[f"truth_{truth}"],
        color="k",
        lw=2,
        label=f"truth ({'OpenSim IK' if truth == 'opensim' else 'generator'})",
    )
    for est, color in (("IMU", "tab:orange"), ("simIMU", "tab:blue")):
        r = pca[
            (pca.subject == subject)
            & (pca.trial == int(trial))
            & (pca.estimator == est)
            & (pca.truth == truth)
        ]
        lab = est
        if len(r) and np.isfinite(r.iloc[0].rmse_abs_deg):
            lab += f" (absolute RMSE = {r.iloc[0].rmse_abs_deg:.2f}°, zero-mean RMSE = {r.iloc[0].rmse0_deg:.2f}°)"
        ax.plot(s.time_s, s[est], color=color, lw=1.2, label=lab)
    inc = pca[(pca.subject == subject) & (pca.trial == int(trial))]["included"]
    note = "" if len(inc) and bool(inc.iloc[0]) else " — excluded trial"
    ax.set(
        xlabel="time (s)",
        ylabel="knee flexion (°)",
        title=f"Subject {subject}, TUG trial {trial}{note}" + (f"\n({why})" if why else ""),
    )
    ax.legend(loc="upper center", fontsize=8)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------ pooled: Figures 4 and 6
def figure4(alpha: pd.DataFrame, circ: pd.DataFrame, subject: str, trial: int):
    """Figure 4: α_T and α_S over time for one trial, with mean and SD in the legend."""
    import matplotlib.pyplot as plt

    s = alpha[(alpha.subject == subject) & (alpha.trial == int(trial))]
    r = circ[(circ.subject == subject) & (circ.trial == int(trial))]
    if s.empty or r.empty:
        return placeholder_figure(f"{subject} trial {trial} not in this run", (8, 3.4))
    fig, ax = plt.subplots(figsize=(8, 3.4))
    r = r.iloc[0]
    ax.plot(
        s.time_s,
        s.alpha_T_deg,
        label=f"thigh α_T (mean {r.alpha_T_mean:.1f}°, σ {r.alpha_T_sd:.1f}°)",
    )
    ax.plot(
        s.time_s,
        s.alpha_S_deg,
        label=f"shank α_S (mean {r.alpha_S_mean:.1f}°, σ {r.alpha_S_sd:.1f}°)",
    )
    ax.set(
        xlabel="time (s)",
        ylabel="circumferential angle (°)",
        title=f"Subject {subject}, TUG trial {trial}",
    )
    ax.legend(loc="best")
    fig.tight_layout()
    return fig


def term_effects(data: pd.DataFrame, model, z: float = 1.96) -> pd.DataFrame:
    """The fixed-effect terms a reduced mixed model kept (section 4.2, Table 2), comparable.

    One row per kept term (not the intercept): ``estimate``, ``se``, ``p`` and the Wald
    interval ``estimate -+ z se`` (z-based, as :mod:`analysis.stats.mixed_model` reports), and
    the same per standard deviation of the term over ``data`` (``sd_term``; a product ``a:b``
    for an interaction): ``effect_per_sd``, ``ci_low_per_sd``, ``ci_high_per_sd`` in the
    response unit (degrees of RMSE0 per SD of the predictor), so that terms in different
    units share one axis.
    """
    t = model.table[model.table["term"] != "Intercept"].copy()
    sd = []
    for term in t["term"]:
        v = np.ones(len(data))
        for col in term.split(":"):
            v = v * data[col].to_numpy(float)
        sd.append(float(np.nanstd(v, ddof=1)) if np.isfinite(v).sum() > 1 else np.nan)
    t["sd_term"] = sd
    t["ci_low"] = t["estimate"] - z * t["se"]
    t["ci_high"] = t["estimate"] + z * t["se"]
    for a, b in (("effect_per_sd", "estimate"), ("ci_low_per_sd", "ci_low")):
        t[a] = t[b] * t["sd_term"]
    t["ci_high_per_sd"] = t["ci_high"] * t["sd_term"]
    return t.reset_index(drop=True)


def _kept_terms_panel(ax, data: pd.DataFrame, model, alpha: float = 0.05) -> None:
    """Figure 6b: each kept term's effect per SD with its 95 % Wald interval."""
    if model is None or len(model.terms) == 0:
        msg = "no model to show" if model is None else "the reduced model kept no term"
        ax.text(0.5, 0.5, msg, ha="center", va="center", transform=ax.transAxes)
        ax.set(title="(b) terms the reduced model kept")
        ax.set_axis_off()
        return
    t = term_effects(data, model)
    y = np.arange(len(t))[::-1]
    lo = np.minimum(t["ci_low_per_sd"], t["ci_high_per_sd"])
    hi = np.maximum(t["ci_low_per_sd"], t["ci_high_per_sd"])
    sig = (t["p"] < alpha).to_numpy()
    ax.hlines(y, lo, hi, color=np.where(sig, "k", "0.6"), lw=2)
    ax.scatter(t["effect_per_sd"], y, color=np.where(sig, "k", "0.6"), zorder=3, s=25)
    ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
    ax.set_yticks(y, [f"{term}\np = {pv:.2g}" for term, pv in zip(t["term"], t["p"], strict=True)])
    ax.tick_params(axis="y", labelsize=7)
    ax.set(
        xlabel="RMSE0 change per SD of the term (°), 95 % CI",
        title=f"(b) terms the reduced model kept (black: p < {alpha:g})",
    )


def figure6(
    data: pd.DataFrame,
    model,
    response: str,
    *,
    x: str = "alpha_T_sd",
    by: str = "e_axis",
    window: float = 2.5,
    levels: list[float] | None = None,
    note: str = "",
):
    """Figure 6 (section 4.2): (a) the paper's form, (b) the terms the reduced model kept.

    (a) response vs ``x`` with fixed-effect lines at a few ``by`` values: lines use the fixed
    effects only, every other predictor at its mean over ``data``; points are trials adjusted
    by their subject's random intercept, those within ±``window`` of each line's ``by`` value
    drawn in its colour. ``levels`` default: the 25/50/75 % quantiles of ``by`` rounded to
    0.5. When the reduced model dropped ``by`` (or ``x``), the lines coincide (or are flat) and
    the panel says so. (b) :func:`term_effects`: every kept term per SD of the term with its
    95 % confidence interval, so the panel shows what the model actually says.
    """
    import matplotlib.pyplot as plt

    fig, (ax, ax_b) = plt.subplots(
        1, 2, figsize=(11.5, 4.4), gridspec_kw={"width_ratios": [1.25, 1]}
    )
    _kept_terms_panel(ax_b, data, model)
    if model is None:  # nothing to draw but the raw points and why
        ax.scatter(data[x], data[response], s=10, color="0.5")
        ax.set(xlabel="σα_T (°)", ylabel="zero-mean RMSE (°)", title="Mixed model not estimable")
        ax.text(0.02, 0.98, note, transform=ax.transAxes, va="top", fontsize=7, wrap=True)
        fig.tight_layout()
        return fig
    adj = subject_adjusted(data, model)
    if levels is None:
        levels = sorted({float(np.round(2 * q) / 2) for q in data[by].quantile([0.25, 0.5, 0.75])})
    cols = sorted({c for t in model.terms for c in t.split(":")} | {x, by})
    xs = np.linspace(data[x].min(), data[x].max(), 50)
    ax.scatter(adj[x], adj[f"{response}_adjusted"], s=8, color="0.8", label="all trials (adjusted)")
    for i, lev in enumerate(levels):
        grid = pd.DataFrame({c: np.full(xs.size, data[c].mean()) for c in cols if c in data})
        grid[x], grid[by] = xs, lev
        color = f"C{i}"
        ax.plot(xs, predict_fixed(model, grid), color=color, lw=2, label=f"{by} = {lev:g}°")
        near = adj[(adj[by] - lev).abs() <= window]
        ax.scatter(near[x], near[f"{response}_adjusted"], s=14, color=color)
    used = {c for t in model.terms for c in t.split(":")}
    gone = [v for v in (by, x) if v not in used]
    if gone:
        ax.text(
            0.02,
            0.02,
            f"{' and '.join(gone)} not in the reduced model: "
            + ("the lines coincide" if by in gone else "the lines are flat"),
            transform=ax.transAxes,
            fontsize=8,
            color="0.3",
        )
    ax.set(
        xlabel="σα_T (°)",
        ylabel="zero-mean RMSE, subject-adjusted (°)",
        title="(a) reduced mixed model: fixed effects (paper's Figure 6)",
    )
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


#: the datums of the PCA stage's per-trial rows: label, offset column (offset = truth - estimate)
DATUM_OFFSETS = {
    "paper (eq. 3)": "offset_deg",
    "auto": "offset_auto_deg",
    "static": "offset_static_deg",
}


def figure_datum_error(pca: pd.DataFrame, truth: str):
    """Datum error per analysed trial for each datum (:mod:`analysis.core.datum.resolve`).

    One panel per estimator (simIMU, IMU); per datum the trials' mean error of the absolute
    angle, ``mean(estimate - truth)`` (deg, minus the PCA stage's ``offset_*`` columns), as
    points (spread sideways by trial order, deterministic) over a box of quartiles, with the
    median and maximum of its magnitude. Datums without a value (no static recording) say so.
    """
    import matplotlib.pyplot as plt

    p = pca[(pca["truth"] == truth) & pca["included"]]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.4), sharey=True)
    for ax, est in zip(axes, ("simIMU", "IMU"), strict=True):
        g = p[p["estimator"] == est]
        ticks = []
        for i, (label, col) in enumerate(DATUM_OFFSETS.items()):
            e = -g[col].to_numpy(float) if col in g else np.full(len(g), np.nan)
            e = e[np.isfinite(e)]
            if e.size == 0:
                ax.text(i, 0, "no static\nrecording", ha="center", va="center", fontsize=8)
                ticks.append(f"{label}\n(none)")
                continue
            ax.boxplot(e, positions=[i], widths=0.5, showfliers=False)
            x = i + 0.35 * (np.arange(e.size) % 11 / 10 - 0.5)
            ax.scatter(x, e, s=8, color=f"C{i}", alpha=0.7, zorder=3)
            ticks.append(
                f"{label}\n|e| median {np.median(np.abs(e)):.1f}°\nmax {np.max(np.abs(e)):.1f}°"
            )
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(range(len(DATUM_OFFSETS)), ticks, fontsize=8)
        ax.set_xlim(-0.6, len(DATUM_OFFSETS) - 0.4)
        ax.set_title(f"{est} ({len(g)} trials)")
    axes[0].set_ylabel(
        f"datum error: mean(estimate − truth) (°)\ntruth: {'OpenSim IK' if truth == 'opensim' else 'generator'}"
    )
    fig.suptitle("Absolute-angle datum error per trial", fontsize=10)
    fig.tight_layout()
    return fig


#: significant digits of every coordinate a figure draws and records (:func:`round_drawn`)
DRAWN_DIGITS = 6


def round_sig(values, digits: int = DRAWN_DIGITS) -> np.ndarray:
    """``values`` (floats, any shape) rounded to ``digits`` significant digits, as the nearest
    decimal (``float(f"{v:.6g}")``); NaN and inf unchanged."""
    v = np.asarray(values, dtype=float)
    return np.array([float(f"{x:.{digits}g}") for x in v.ravel()], dtype=float).reshape(v.shape)


def _round_collection(c, digits: int) -> None:
    from matplotlib.collections import LineCollection, PathCollection

    offsets = np.asarray(c.get_offsets(), dtype=float)
    if offsets.size:
        c.set_offsets(round_sig(offsets, digits))
    if isinstance(c, LineCollection):
        c.set_segments([round_sig(s, digits) for s in c.get_segments()])
    elif not isinstance(c, PathCollection):  # fill_between, violins: paths in data units
        for path in c.get_paths():
            if not path.readonly:
                path.vertices = round_sig(path.vertices, digits)
        c.stale = True


def round_drawn(fig, digits: int = DRAWN_DIGITS) -> None:
    """Round what ``fig`` draws to ``digits`` significant digits, in place (README, *Checking
    the published outputs*): every line's data, every collection's offsets and paths, every
    text's position, and each axes' data limits, so that the autoscaled view follows. Numbers
    that differ only in their last digits between CPUs or BLAS kernels then draw the same
    pixels and PDF coordinates; the record (:func:`figure_record`) uses the same digits.
    A categorical or date axis is left as it is.
    """
    for ax in fig.get_axes():
        for line in ax.get_lines():
            try:
                x = round_sig(line.get_xdata(orig=True), digits)
                y = round_sig(line.get_ydata(orig=True), digits)
            except (TypeError, ValueError):
                continue
            line.set_data(x, y)
        for c in ax.collections:
            _round_collection(c, digits)
        for t in ax.texts:
            try:
                t.set_position(tuple(round_sig(t.get_position(), digits)))
            except (TypeError, ValueError):
                continue
        if np.all(np.isfinite(ax.dataLim.get_points())):
            ax.dataLim.set_points(round_sig(ax.dataLim.get_points(), digits))
        ax.autoscale_view()  # only the axes still autoscaled (no set_xlim / set_ylim)


# Fixed metadata: no creation date, no software version drift inside the files.
_PNG_META = {"Software": None}


_PDF_META = {"Creator": None, "Producer": None, "CreationDate": None}


def configure() -> None:
    """Deterministic rcParams for every figure of the compendium."""
    matplotlib.rcParams.update(
        {
            "svg.hashsalt": "knee-pca",
            "pdf.fonttype": 42,
            "figure.dpi": 100,
            "savefig.dpi": 150,
            "font.family": "DejaVu Sans",
            "axes.grid": True,
            "grid.alpha": 0.3,
        }
    )


def save_figure(fig, stem: str | Path) -> list[Path]:
    """Save ``fig`` as ``<stem>.png``, ``<stem>.pdf`` and ``<stem>.data.json``; return the paths.

    What the figure draws is first rounded to :data:`DRAWN_DIGITS` significant digits
    (:func:`round_drawn`, in place: the notebook's inline image shows the same), so the image
    bytes do not change with the last digits of the data between machines. The JSON file is
    :func:`figure_record` of the figure: what ``make check`` (:mod:`analysis.report.verify`)
    compares. Each file is written to a temporary name in the same folder and renamed into
    place, so a half-written figure is never mistaken for a finished one.
    """
    stem = Path(stem)
    round_drawn(fig)
    written = []
    for ext, meta in (("png", _PNG_META), ("pdf", _PDF_META)):
        final = stem.with_suffix(f".{ext}")
        with atomic_path(final) as tmp:
            fig.savefig(tmp, format=ext, metadata=meta)
        written.append(final)
    final = stem.with_suffix(".data.json")
    atomic_write_text(final, record_json(figure_record(fig)) + "\n")
    written.append(final)
    return written


# ------------------------------------------------------------------------------ figure records
#: quantiles of x and y recorded for every line and collection
RECORD_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def _num(v: float) -> float | None:
    """:data:`DRAWN_DIGITS` significant digits (compact, and blind to last-bit noise); None for
    NaN/inf."""
    v = float(v)
    return float(f"{v:.{DRAWN_DIGITS}g}") if np.isfinite(v) else None


def _summary(values) -> dict:
    """Count and summary statistics of the finite values of one coordinate."""
    try:
        v = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):  # categorical axis: the values themselves
        return {"n": int(np.size(values)), "values": [str(x) for x in np.ravel(values)]}
    f = v[np.isfinite(v)]
    out: dict = {"n": int(v.size), "n_finite": int(f.size)}
    if f.size:
        out.update(min=_num(f.min()), max=_num(f.max()), mean=_num(f.mean()), std=_num(f.std()))
        qs = np.quantile(f, RECORD_QUANTILES)
        for q, x in zip(RECORD_QUANTILES, qs, strict=True):
            out[f"q{round(100 * q):02d}"] = _num(x)
    return out


def _collection_xy(c) -> np.ndarray:
    """Points a collection draws: scatter offsets, else the vertices of its paths."""
    from matplotlib.collections import PathCollection

    if isinstance(c, PathCollection) and len(c.get_offsets()):
        return np.asarray(c.get_offsets(), dtype=float).reshape(-1, 2)
    verts = [np.asarray(p.vertices, dtype=float) for p in c.get_paths()]
    return np.concatenate(verts) if verts else np.empty((0, 2))


def _axes_record(ax) -> dict:
    legend = ax.get_legend()
    rec: dict = {
        "title": ax.get_title(),
        "xlabel": ax.get_xlabel(),
        "ylabel": ax.get_ylabel(),
        "xscale": ax.get_xscale(),
        "yscale": ax.get_yscale(),
        "xlim": [_num(v) for v in ax.get_xlim()],
        "ylim": [_num(v) for v in ax.get_ylim()],
        "legend": [t.get_text() for t in legend.get_texts()] if legend else [],
        "texts": [t.get_text() for t in ax.texts],
        "lines": [],
        "collections": [],
        "n_patches": len(ax.patches),
        "n_images": len(ax.images),
    }
    for line in ax.get_lines():
        rec["lines"].append(
            {
                "label": str(line.get_label()),
                "x": _summary(line.get_xdata()),
                "y": _summary(line.get_ydata()),
            }
        )
    for c in ax.collections:
        xy = _collection_xy(c)
        rec["collections"].append(
            {
                "type": type(c).__name__,
                "label": str(c.get_label()),
                "x": _summary(xy[:, 0]),
                "y": _summary(xy[:, 1]),
            }
        )
    return rec


def figure_record(fig) -> dict:
    """What a figure shows, as numbers and texts: the record ``make check`` compares.

    Figure size (pixels at the saved resolution), suptitle and figure texts, and per axes:
    title, axis labels, scales and limits, legend and text entries, and for every line and
    collection its label, number of points and summary statistics of x and y (min, max,
    mean, std and the :data:`RECORD_QUANTILES` of the finite values, 6 significant digits).
    Deterministic: the same figure gives the same record, on any machine.
    """
    dpi = matplotlib.rcParams["savefig.dpi"]
    dpi = fig.dpi if dpi == "figure" else float(dpi)
    w, h = fig.get_size_inches()
    return {
        "size_px": [int(round(w * dpi)), int(round(h * dpi))],
        "suptitle": fig.get_suptitle(),
        "texts": [t.get_text() for t in fig.texts],
        "axes": [_axes_record(ax) for ax in fig.get_axes()],
    }


def record_json(obj, indent: int = 0) -> str:
    """JSON of a record, one line per flat dict or list (short, readable diffs)."""
    nested = isinstance(obj, dict | list) and any(
        isinstance(v, dict | list) and v for v in (obj.values() if isinstance(obj, dict) else obj)
    )
    if not nested:
        return json.dumps(obj, ensure_ascii=False, allow_nan=False)
    pad = " " * (indent + 1)
    if isinstance(obj, dict):
        items = [f"{pad}{json.dumps(k)}: {record_json(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    items = [f"{pad}{record_json(v, indent + 1)}" for v in obj]
    return "[\n" + ",\n".join(items) + "\n" + " " * indent + "]"
