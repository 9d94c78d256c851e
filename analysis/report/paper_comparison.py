"""The paper-versus-reproduction table: every number the paper reports beside ours.

The paper's numbers are transcribed in ``data/paper/`` (McGrath et al. 2018, CC BY 4.0). This
module only lines them up with the values this compendium computed and says, in one line, why
they may differ. It computes nothing about the knee; and nothing anywhere reads these numbers
to tune anything.

The cohort is synthetic, so agreement is expected in *pattern* (which error is larger, what
varies across subjects), not to the digit. The ``pattern`` column states the paper's
qualitative claim that the row tests and whether our values show it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.layout import PAPER_DIR

__all__ = [
    "SYNTHETIC",
    "FILTER",
    "PAPER_TERMS",
    "TRUTH",
    "DATUM_COLUMNS",
    "NOT_IN_PAPER",
    "DATUM_REASON",
    "datum_rows",
    "load_paper",
    "TABLE1_ROWS",
    "compare",
]

SYNTHETIC = "synthetic cohort: the generator's subjects, placements and soft-tissue model, not the study's 15 people"
FILTER = "onboard orientation here is VQF (open source) in a simulated magnetic room, not APDM's proprietary UKF in the MIT lab"
#: the paper's Table 2 term names -> this compendium's column names
PAPER_TERMS = {
    "Constant": "Intercept",
    "sigma_alpha_T": "alpha_T_sd",
    "sigma_alpha_S": "alpha_S_sd",
    "alpha_T": "alpha_T_mean",
    "alpha_S": "alpha_S_mean",
    "e_axis": "e_axis",
    "WL_thigh": "wl_thigh",
}
TRUTH = "truth is OpenSim IK with this project's own model (not gait2392) on synthetic markers"


#: Table 1's absolute-RMSE columns with the auto and static datums (analysis.core.datum.resolve):
#: column -> (label, one row per subject as well as the Total)
DATUM_COLUMNS = {
    "rmse_abs_auto_simimu_deg": ("absolute RMSE simIMU, auto datum", True),
    "rmse_abs_static_simimu_deg": ("absolute RMSE simIMU, static datum", True),
    "rmse_abs_auto_imu_deg": ("absolute RMSE IMU, auto datum", False),
    "rmse_abs_static_imu_deg": ("absolute RMSE IMU, static datum", False),
}
NOT_IN_PAPER = "not reported (the paper keeps eq. 3's datum)"
DATUM_REASON = {
    "auto": "anatomical zero (straight leg) from the recording alone: quiet upright stance, "
    "else the stride-minimum extension of gait (literature value), analysis/core/datum/resolve.py",
    "static": "zero at the subject's standing trial; the housings slip on the skin from trial to "
    "trial (a random walk, params/cohort_world.yaml placement), and the standing trial's datum "
    "carries that slip to every later trial",
}


def _t1_value(t1: pd.DataFrame | None, subject: str, col: str, truth: str) -> float:
    if t1 is None or col not in t1:
        return np.nan
    r = t1[(t1["truth"] == truth) & (t1["subject"].astype(str) == subject)]
    return float(r.iloc[0][col]) if len(r) else np.nan


def datum_rows(t1: pd.DataFrame | None) -> list[dict]:
    """Rows for the absolute RMSE with the ``auto`` and ``static`` datums (not in the paper):
    per subject for simIMU and the Total for both estimators, against both truths, and the
    pattern row (auto datum against the paper's datum, simIMU Total)."""
    rows = []
    ids = [] if t1 is None else list(dict.fromkeys(t1["subject"].astype(str)))
    ids = [s for s in ids if s != "Total"] + ["Total"]
    for col, (label, per_subject) in DATUM_COLUMNS.items():
        why = DATUM_REASON["auto" if "_auto_" in col else "static"]
        subjects = ids if per_subject else ["Total"]
        for subj in subjects:
            rows.append(
                _row(
                    f"Table 1 {label}, subject {subj}",
                    "4.1 Table 1 (added)",
                    NOT_IN_PAPER,
                    _t1_value(t1, subj, col, "opensim"),
                    _t1_value(t1, subj, col, "generator"),
                    reason=why,
                )
            )
    auto = {
        t: _t1_value(t1, "Total", "rmse_abs_auto_simimu_deg", t) for t in ("opensim", "generator")
    }
    paper = {t: _t1_value(t1, "Total", "rmse_abs_simimu_deg", t) for t in ("opensim", "generator")}
    rows.append(
        _row(
            "auto datum below the paper's datum (absolute RMSE simIMU Total)",
            "3.5, 4.3",
            "9.24 with eq. 3's datum; datums named an open problem",
            f"{_fmt(auto['opensim'])} vs {_fmt(paper['opensim'])}",
            f"{_fmt(auto['generator'])} vs {_fmt(paper['generator'])}",
            pattern="yes" if auto["opensim"] < paper["opensim"] else "no",
            reason="the authors' later factor-graph method (McGrath & Stirling 2020, Sensors "
            "20:6887) estimates the segments instead; here the datum comes from the recording's "
            "own physics (analysis/core/datum/resolve.py)",
        )
    )
    return rows


def load_paper(paper_dir: str | Path = PAPER_DIR) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """The paper's numbers: ``(quantity -> value string, Table 1, Table 2)``."""
    d = Path(paper_dir)
    nums = pd.read_csv(d / "paper_numbers.csv", dtype=str)
    t1 = pd.read_csv(d / "paper_table1.csv", dtype={"subject": str})
    t2 = pd.read_csv(d / "paper_table2.csv", dtype=str)
    return dict(zip(nums["quantity"], nums["value"], strict=True)), t1, t2


def _fmt(x, digits: int = 2) -> str:
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if not np.isfinite(x):
        return "n/a"
    return f"{x:.{digits}f}"


def _fmt_p(p: float) -> str:
    """A p-value as the paper prints it: "< 0.001" below 0.001 (a float underflows to 0 for
    the largest statistics), else "= <2 significant digits>"."""
    if not np.isfinite(p):
        return "= n/a"
    return "< 0.001" if p < 1e-3 else f"= {p:.2g}"


def _row(quantity, section, paper, ours, ours_gen=None, pattern="", reason="") -> dict:
    return {
        "quantity": quantity,
        "section": section,
        "paper": paper,
        "reproduction": _fmt(ours),
        "reproduction_generator_truth": _fmt(ours_gen) if ours_gen is not None else "",
        "pattern": pattern,
        "reason": reason,
    }


def _t1(t1: pd.DataFrame | None):
    """Look-up ``(subject, column, truth) -> value`` in the long Table 1 (NaN when absent)."""

    def value(subject: str, col: str, truth: str = "opensim") -> float:
        return _t1_value(t1, subject, col, truth)

    return value


#: Table 1's columns: ours -> (label, the paper's column, why they may differ)
TABLE1_ROWS = {
    "rmse0_simimu_deg": ("RMSE0 simIMU", "rmse0_simimu_deg", SYNTHETIC),
    "rmse0_imu_deg": ("RMSE0 IMU", "rmse0_imu_deg", FILTER),
    "rmse0_simseel_deg": ("RMSE0 simSeel", "rmse0_simseel_deg", SYNTHETIC),
    "rmse_abs_simimu_deg": (
        "absolute RMSE simIMU",
        "rmse_abs_simimu_deg",
        TRUTH + "; datum offsets differ",
    ),
}


def _accounting_rows(pn: dict, acc: dict) -> list[dict]:
    """The 150 -> 143 accounting (section 3.2): design, exclusions by kind, analysed."""
    rows: list[dict] = []
    rows.append(
        _row(
            "subjects",
            "3.1",
            pn["subjects"],
            acc.get("n_subjects"),
            pattern="same design",
            reason="",
        )
    )
    rows.append(
        _row(
            "trials recorded for analysis",
            "3.2",
            pn["trials_recorded_for_analysis"],
            acc.get("recorded"),
            pattern="same design",
        )
    )
    for key, cat in (
        ("trials_excluded_missing_or_incomplete_imu", ("missing IMU data", "incomplete IMU data")),
        ("trials_excluded_diverging_orientation", ("diverging orientation",)),
    ):
        n = sum(int(acc.get(c, 0)) for c in cat)
        rows.append(
            _row(
                key.replace("_", " "),
                "3.2",
                pn[key],
                n,
                pattern="faults found by the pipeline's own checks",
                reason="the generator injects faults of these kinds; the ingest must detect them without a list",
            )
        )
    other = {
        k: v
        for k, v in acc.items()
        if k
        not in (
            "missing IMU data",
            "incomplete IMU data",
            "diverging orientation",
            "recorded",
            "analysed",
            "n_subjects",
        )
    }
    if other:
        rows.append(
            _row(
                "other exclusions",
                "3.2",
                "0",
                sum(int(v) for v in other.values()),
                reason="; ".join(f"{k}: {v}" for k, v in other.items()),
            )
        )
    rows.append(
        _row(
            "trials analysed",
            "3.2",
            pn["trials_analyzed"],
            acc.get("analysed"),
            pattern="150 → 143 accounting",
        )
    )

    return rows


def _table1_rows(pn: dict, pt1: pd.DataFrame, t1: pd.DataFrame | None) -> list[dict]:
    """Table 1 (section 4.1) cell by cell: the paper's subjects and Total, both truths."""
    rows: list[dict] = []
    t1v = _t1(t1)
    for col, (label, pcol, why) in TABLE1_ROWS.items():
        for subj in [*(str(i) for i in range(1, 16)), "Total"]:
            ours_id = subj if subj == "Total" else f"Y{subj}"
            paper = pt1.loc[pt1["subject"] == subj, pcol]
            rows.append(
                _row(
                    f"Table 1 {label}, subject {ours_id}",
                    "4.1 Table 1",
                    paper.iloc[0] if len(paper) else "",
                    t1v(ours_id, col, "opensim"),
                    t1v(ours_id, col, "generator"),
                    reason=why,
                )
            )

    return rows


def _table1_patterns(pn: dict, t1: pd.DataFrame | None) -> list[dict]:
    """The paper's qualitative claims about Table 1, and the datum rows (not in the paper)."""
    rows: list[dict] = []
    t1v = _t1(t1)

    def total(col, truth="opensim"):
        return t1v("Total", col, truth)

    sim0, imu0, seel0, abs_ = (total(c) for c in TABLE1_ROWS)
    rows.append(
        _row(
            "measured IMU worse than simulated IMU (RMSE0 Total)",
            "4.1",
            "9.69 > 3.49",
            f"{_fmt(imu0)} vs {_fmt(sim0)}",
            pattern="yes" if imu0 > sim0 else "no",
            reason="orientation-filter error dominates when it does",
        )
    )
    rows.append(
        _row(
            "absolute above zero-mean RMSE (simIMU Total)",
            "4.1",
            "9.24 > 3.49",
            f"{_fmt(abs_)} vs {_fmt(sim0)}",
            f"{_fmt(total('rmse_abs_simimu_deg', 'generator'))} vs "
            f"{_fmt(total('rmse0_simimu_deg', 'generator'))}",
            pattern="yes" if abs_ > sim0 else "no",
            reason="datum offsets between the IMU frames and the truth model",
        )
    )
    rows.extend(datum_rows(t1))
    rows.append(
        _row(
            "Seel axis vs PCA axis on simIMU (RMSE0 Total)",
            "4.1",
            "6.42 vs 3.49",
            f"{_fmt(seel0)} vs {_fmt(sim0)}",
            pattern="Seel above PCA" if seel0 > sim0 else "Seel not above PCA",
            reason="whatever the data say",
        )
    )
    if t1 is not None:
        sub = t1[(t1["truth"] == "opensim") & (t1["subject"] != "Total")]["rmse0_simimu_deg"]
        rows.append(
            _row(
                "RMSE0 simIMU range across subjects",
                "5",
                pn["rmse0_simimu_subject_range_deg"],
                f"{_fmt(sub.min())}-{_fmt(sub.max())}",
                pattern="varies across subjects",
                reason=SYNTHETIC,
            )
        )

    return rows


def _bland_altman_rows(pn: dict, ba: pd.DataFrame) -> list[dict]:
    """Figure 5 (section 4.1): the Bland-Altman fits, limits of agreement and bias."""
    rows: list[dict] = []

    def b(panel, key, truth="opensim"):
        r = ba[(ba["panel"] == panel) & (ba["truth"] == truth)]
        return float(r.iloc[0][key]) if len(r) else np.nan

    rows.append(
        _row(
            "Bland–Altman all: r²",
            "4.1 Fig 5a",
            pn["bland_altman_total_r2"],
            b("5a", "r2"),
            b("5a", "r2", "generator"),
            reason=SYNTHETIC,
        )
    )
    rows.append(
        _row(
            "Bland–Altman all: fit",
            "4.1 Fig 5a",
            pn["bland_altman_total_fit"],
            f"y = {_fmt(b('5a', 'slope'))}x {'+' if b('5a', 'intercept') >= 0 else '-'} {_fmt(abs(b('5a', 'intercept')))}",
            reason=SYNTHETIC + "; intercept carries the datum offset",
        )
    )
    rows.append(
        _row(
            "Bland–Altman all: 95% limits of agreement (deg)",
            "4.1 Fig 5a",
            pn["bland_altman_total_95ci_deg"],
            f"[{_fmt(b('5a', 'loa_upper'), 1)}; {_fmt(b('5a', 'loa_lower'), 1)}]",
            f"[{_fmt(b('5a', 'loa_upper', 'generator'), 1)}; {_fmt(b('5a', 'loa_lower', 'generator'), 1)}]",
            reason="difference = estimate − truth here; the paper does not state its sign",
        )
    )
    rows.append(
        _row(
            "Bland–Altman all: bias (deg), p",
            "4.1 Fig 5a",
            pn["bland_altman_total_bias_deg"],
            f"{_fmt(b('5a', 'bias'))} (p {_fmt_p(b('5a', 'bias_p'))})",
            f"{_fmt(b('5a', 'bias', 'generator'))} (p {_fmt_p(b('5a', 'bias_p', 'generator'))})",
            reason="bias is the datum offset, which the generator does not copy from the study",
        )
    )
    for panel, key in (("5b", "bland_altman_subject2"), ("5c", "bland_altman_subject4")):
        rows.append(
            _row(
                f"Bland–Altman panel {panel}",
                f"4.1 Fig {panel}",
                pn[key],
                f"r2 = {_fmt(b(panel, 'r2'))}; CI [{_fmt(b(panel, 'loa_upper'), 1)}, {_fmt(b(panel, 'loa_lower'), 1)}]; "
                f"offset {_fmt(b(panel, 'bias'), 1)} (p {_fmt_p(b(panel, 'bias_p'))})",
                reason=SYNTHETIC,
            )
        )

    return rows


def _example_rows(pn: dict, ours: dict) -> list[dict]:
    """Figures 2 and 4: the numbers of the single-trial examples."""
    rows: list[dict] = []
    fig2 = ours.get("fig2", {})
    if fig2:
        s2, tr2 = ours.get("fig2_trial", ("Y2", 6))
        rows.append(
            _row(
                f"Figure 2 ({s2} trial {tr2}) RMSE abs / zero-mean",
                "3.3 Fig 2",
                pn["fig2_example"],
                "; ".join(f"{k} {_fmt(v[0])} / {_fmt(v[1])}" for k, v in fig2.items()),
                reason=SYNTHETIC
                + (
                    "; another trial than the paper's (notebook 07: the analysed trial nearest "
                    "the median simIMU RMSE0, unless FIG2_SUBJECT/FIG2_TRIAL are set)"
                    if (s2, int(tr2)) != ("Y2", 6)
                    else ""
                ),
            )
        )
    fig4 = ours.get("fig4", {})
    if fig4:
        s4, t4 = ours.get("fig4_trial", ("Y1", 6))
        rows.append(
            _row(
                f"Figure 4 ({s4} trial {t4}) circumferential angles",
                "3.4 Fig 4",
                pn["fig4_example"],
                f"alpha_T mean {_fmt(fig4.get('alpha_T_mean'), 1)}, sd {_fmt(fig4.get('alpha_T_sd'), 1)}; "
                f"alpha_S mean {_fmt(fig4.get('alpha_S_mean'), 1)}, sd {_fmt(fig4.get('alpha_S_sd'), 1)}",
                reason="placements are drawn by the generator",
            )
        )
    return rows


def _table2_rows(pn: dict, pt2: pd.DataFrame, ours: dict) -> list[dict]:
    """Table 2 (section 4.2): the reduced model term by term, its terms and its fit."""
    rows: list[dict] = []
    t2 = ours.get("table2")
    if t2 is None:
        return rows
    est = {}
    for term, value in zip(t2["term"].astype(str), t2["estimate"], strict=True):
        est[term] = value
        est[":".join(reversed(term.split(":")))] = value  # a:b is b:a
    for _, r in pt2.iterrows():
        ours_term = ":".join(PAPER_TERMS.get(t, t) for t in r["term"].split(":"))
        v = est.get(ours_term, np.nan)
        rows.append(
            _row(
                f"Table 2 {r['term']} estimate",
                "4.2 Table 2",
                r["estimate"],
                v if np.isfinite(v) else "eliminated / not in reduced model",
                reason="reduced model reached by our own backward elimination on synthetic data",
            )
        )
    rows.append(
        _row(
            "Table 2 reduced-model terms",
            "4.2",
            ", ".join(pt2["term"]),
            ", ".join(map(str, t2["term"])),
            reason="whatever the data say; terms are not forced",
        )
    )
    fit = ours.get("table2_fit", {})
    rows.append(
        _row(
            "mixed model fit",
            "4.2",
            pn["mixed_model_fit"],
            "; ".join(f"{k} = {_fmt(v, 3)}" for k, v in fit.items()),
            reason="paper's adjusted R² and F come from another tool; we report Nakagawa R² and a likelihood-ratio test",
        )
    )
    return rows


def compare(ours: dict, paper_dir: str | Path = PAPER_DIR) -> pd.DataFrame:
    """Build the table from ``ours``, a dict of this compendium's results.

    Keys used (missing keys give "n/a"): ``accounting`` (dict category -> count, plus
    ``recorded``, ``analysed``, ``n_subjects``), ``table1`` (long Table 1 with a ``truth``
    column, per subject + Total), ``ba`` (Bland–Altman rows with ``panel`` and ``truth``),
    ``fig2`` (dict estimator -> (abs, zero-mean)) and ``fig2_trial`` (its subject, trial),
    ``fig4`` (dict of α means/SDs) and ``fig4_trial``, ``table2``
    (reduced model term table), ``table2_fit`` (dict), ``seel_ratio`` (optional).
    """
    pn, pt1, pt2 = load_paper(paper_dir)
    t1, ba = ours.get("table1"), ours.get("ba")
    rows = _accounting_rows(pn, ours.get("accounting", {}))
    rows += _table1_rows(pn, pt1, t1) + _table1_patterns(pn, t1)
    if ba is not None:
        rows += _bland_altman_rows(pn, ba)
    rows += _example_rows(pn, ours) + _table2_rows(pn, pt2, ours)
    if "seel_ratio" in ours:
        rows.append(
            _row(
                "PCA faster than Seel (axis time ratio)",
                "1, 5",
                "PCA 'computationally efficient'",
                ours["seel_ratio"],
                reason="measured in make bench on this machine",
            )
        )
    return pd.DataFrame(rows)
