"""Published numbers carry the precision they have: a rounding residual prints as its bound,
an axis angle is accurate near 0° (analysis/report/numbers.py); a figure draws, and records,
its data at DRAWN_DIGITS significant digits, so last-digit differences draw the same bytes
(analysis/report/figures.py: round_drawn, save_figure)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.report import figures  # noqa: E402
from analysis.report.numbers import ROUNDING_FLOOR_DEG, angle_deg_text, axis_angle_deg  # noqa: E402


def test_a_rounding_residual_prints_as_its_bound_and_a_measured_value_as_itself():
    assert angle_deg_text(8.0e-15) == angle_deg_text(8.1e-15) == "< 1e-12°"
    assert angle_deg_text(-3e-13) == "< 1e-12°"
    assert angle_deg_text(0.5234) == "= 0.52°"
    assert angle_deg_text(8.4213, ".3f") == "= 8.421°"
    assert angle_deg_text(2 * ROUNDING_FLOOR_DEG) == "= 2e-12°"
    assert angle_deg_text(float("nan")) == "= n/a"


def test_axis_angle_is_accurate_near_zero_where_arccos_is_not():
    a = np.array([0.8707, -0.4475, 0.2039])
    a /= np.linalg.norm(a)
    perp = np.cross(a, [0.0, 0.0, 1.0])
    perp /= np.linalg.norm(perp)
    for angle_rad in (1e-15, 1e-9, 1e-3, 0.5):
        b = math.cos(angle_rad) * a + math.sin(angle_rad) * perp
        got = math.radians(axis_angle_deg(a, b))
        assert abs(got - angle_rad) <= 1e-15 + 1e-12 * angle_rad, (angle_rad, got)
        assert axis_angle_deg(a, -b) == axis_angle_deg(a, b)  # lines, not directions
    # arccos of the dot product: one rounding step of the dot below 1 is 8.5e-7 deg
    assert np.degrees(np.arccos(np.nextafter(1.0, 0.0))) > 8e-7


def test_round_sig_is_the_nearest_decimal():
    v = np.array([[3.0592683216908156, -0.00038829152800806416], [np.nan, np.inf]])
    r = figures.round_sig(v, 6)
    assert r[0, 0] == 3.05927 and r[0, 1] == -0.000388292
    assert np.isnan(r[1, 0]) and r[1, 1] == np.inf


def _figure(y, scatter_y, ci):
    fig, (ax, ax_b) = plt.subplots(1, 2, figsize=(6, 3))
    x = np.linspace(0.0, 1.0, 50)
    ax.plot(x, y, label="fit")
    ax.scatter(x[:10], scatter_y, s=8)
    ax.fill_between(x, y - 0.1, y + 0.1, alpha=0.2)
    ax.text(x[3], y[3], "point")
    ax_b.hlines([0, 1], ci[:, 0], ci[:, 1])
    ax.legend()
    fig.tight_layout()
    return fig


def test_last_digit_differences_draw_the_same_bytes(tmp_path):
    """Two figures of data that differ in the last digits only (1e-14 relative, as the mixed
    model's fit between BLAS kernels) give the same PNG, PDF and record; a change in the 4th
    digit does not."""
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(size=50))
    s = rng.normal(size=10)
    ci = rng.normal(size=(2, 2))
    noise = 1 + 1e-14 * rng.choice([-1.0, 1.0], size=50)
    stems = {}
    for name, yy, ss, cc in (
        ("a", y, s, ci),
        ("b", y * noise, s * noise[:10], ci * noise[:2, None]),
        ("c", y * (1 + 1e-3), s, ci),
    ):
        fig = _figure(yy, ss, cc)
        figures.save_figure(fig, tmp_path / name)
        plt.close(fig)
        stems[name] = {
            ext: (tmp_path / f"{name}.{ext}").read_bytes() for ext in ("png", "pdf", "data.json")
        }
    assert stems["a"] == stems["b"]
    assert (
        stems["a"]["png"] != stems["c"]["png"]
        and stems["a"]["data.json"] != stems["c"]["data.json"]
    )


def test_what_is_drawn_is_rounded_and_the_view_follows():
    fig, ax = plt.subplots()
    ax.plot([0.0, 1.0], [1.0000001234, 2.0000004321])
    figures.round_drawn(fig)
    assert list(ax.get_lines()[0].get_ydata()) == [1.0, 2.0]
    assert tuple(ax.dataLim.intervaly) == (1.0, 2.0)
    assert ax.get_ylim() == (0.95, 2.05)  # matplotlib's 5 % margins of the rounded data
    plt.close(fig)
