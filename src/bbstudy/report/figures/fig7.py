"""Fig. 7: stability region of the Matsuoka loop, and its comparison with Fig. 8.

Drawn from cached tables only: the Matsuoka ``highest`` and success-fraction tables
(:func:`bbstudy.studies.montecarlo.stability_region`), its comparison with the simplified
model's (:func:`bbstudy.studies.region_summaries.compare_regions`) and the Floquet multipliers
(:func:`bbstudy.studies.floquet.floquet_table`).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend
from bbstudy.report.figures.fig8 import draw_stability_region


def draw_fig7(highest, success, confidence=0.95, definition="paper", grid_top=None):
    """Fig. 7: success fraction and highest reachable target height of the Matsuoka loop
    against ball mass (:func:`bbstudy.report.figures.fig8.draw_stability_region`)."""
    return draw_stability_region(
        highest, success, "Fig. 7: stability region of the Matsuoka loop", confidence, definition, grid_top
    )


def draw_comparison(joined):
    """Fig. 7 beside Fig. 8: both models, both stiffnesses, on one axis."""
    fig, ax = new_figure()
    for model, mk in (("low", "o"), ("high", "D")):
        g = joined[joined.stiffness_level == model]
        col = STIFFNESS_COLOURS[model]
        ax.plot(g.ball_mass, g.highest_matsuoka, mk, color=col, mfc="none", label=f"Matsuoka, {model} stiffness")
        ax.plot(
            g.ball_mass,
            g.highest_simplified,
            "-" if model == "low" else "--",
            color=col,
            label=f"simplified, {model} stiffness",
        )
    ax.set_xlabel("ball mass $m_b$ [kg]")
    ax.set_ylabel("highest reachable target height $h_p$ [m]")
    ax.set_title("Fig. 7 against Fig. 8: Matsuoka loop (markers), simplified model (lines)")
    ax.set_ylim(bottom=0)
    outside_legend(ax, fontsize=7)
    return fig


def draw_floquet(eigen, summary):
    """Floquet multipliers of the Matsuoka loop beside the simplified map's eigenvalues.

    Left: the multipliers in the complex plane at the default target height. Right: the
    spectral radius against target height, Matsuoka (markers; orbits not found are not
    drawn, they are rows with a reason in the table) and simplified (lines).

    ``eigen``, ``summary``: the tables of :func:`bbstudy.studies.floquet.floquet_table`.
    """

    fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained")
    default = summary.loc[summary.default_target, "target_height"]
    h0 = float(default.iloc[0]) if len(default) else float(eigen.target_height.min())
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle")
    at_default = eigen[np.isclose(eigen.target_height, h0)]
    for (model, level), g in at_default.groupby(["model", "stiffness_level"]):
        col = STIFFNESS_COLOURS.get(level, "grey")
        mk = "o" if model == "matsuoka" else "x"
        ax.plot(
            g.re, g.im, mk, color=col, mfc="none" if mk == "o" else None, ls="none", label=f"{model}, {level} stiffness"
        )
    ax.set_aspect("equal")
    ax.set_xlabel("Re [-]")
    ax.set_ylabel("Im [-]")
    ax.set_title(f"multipliers at $h_p$ = {h0:g} m")
    outside_legend(ax, fontsize=7)
    for level, grp in summary.groupby("stiffness_level"):
        col = STIFFNESS_COLOURS.get(level, "grey")
        g = grp.sort_values("target_height")
        ok = g[g.found]
        ax_r.plot(
            ok.target_height, ok.spectral_radius, "o", color=col, mfc="none", label=f"Matsuoka (Floquet), {level}"
        )
        ax_r.plot(g.target_height, g.simplified_spectral_radius, "-", color=col, label=f"simplified map, {level}")
    ax_r.axhline(1.0, color="k", lw=0.8, ls=":")
    ax_r.set_xlabel("target height $h_p$ [m]")
    ax_r.set_ylabel("spectral radius [-]")
    ax_r.set_title("largest multiplier modulus against target height")
    outside_legend(ax_r, fontsize=7)
    fig.suptitle("Floquet multipliers (Matsuoka, apex section) and simplified-map eigenvalues")
    return fig
