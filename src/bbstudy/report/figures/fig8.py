"""Fig. 8 (and Fig. 7): highest reachable target height against ball mass."""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend


def draw_stability_region(highest, title):
    """Highest target height with at least one successful start, per stiffness.

    Parameters
    ----------
    highest : DataFrame
        ``ball_mass, stiffness_level, stiffness, highest_height, reached_grid_top``
        (:func:`bbstudy.studies.montecarlo.highest_heights`).
    """
    fig, ax = new_figure()
    style = {"low": ("o", STIFFNESS_COLOURS["low"]), "high": ("D", STIFFNESS_COLOURS["high"])}
    for model, grp in highest.groupby("stiffness_level"):
        if model in style:
            mk, col = style[model]
            ax.plot(
                grp.ball_mass,
                grp.highest_height,
                mk,
                color=col,
                mfc="none",
                label=f"K = {grp.stiffness.iloc[0]:g} N/m ({model})",
            )
        else:
            ax.plot(grp.ball_mass, grp.highest_height, "-", color="grey", label="instantaneous restitution")
    top = highest[highest.reached_grid_top]
    if len(top):
        ax.plot(
            top.ball_mass,
            top.highest_height,
            "^",
            color="k",
            ms=3,
            ls="none",
            label="reached the top of the height grid (limit is higher)",
        )
    ax.set_xlabel("ball mass $m_b$ [kg]")
    ax.set_ylabel("highest reachable target height $h_p$ [m]")
    ax.set_title(title)
    ax.set_ylim(bottom=0, top=np.nanmax(highest.highest_height.to_numpy(dtype=float), initial=1.0) * 1.1)
    outside_legend(ax)
    return fig
