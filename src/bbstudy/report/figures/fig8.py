"""Fig. 8 (and Fig. 7): success fraction over (ball mass, target height) and the highest
reachable target height against ball mass, with its uncertainty over the replicates."""

from __future__ import annotations

import numpy as np

from bbstudy.analysis.uncertainty import highest_summary
from bbstudy.report.figures import STIFFNESS_COLOURS, new_figure, outside_legend

_MARKERS = {"low": "o", "high": "D"}


def _edges(centres):
    """Cell edges around sorted grid centres (half a step beyond the ends)."""
    c = np.asarray(centres, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5]) * (abs(c[0]) or 1.0)
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def draw_stability_region(highest, success, title, confidence=0.95, definition="paper", grid_top=None):
    """Per compliant stiffness level, one panel: the success fraction pooled over the
    replicates as a heat map, under the highest reachable height (mean over replicates,
    Student-t ``confidence`` interval as error bars) of ``definition``.

    Parameters
    ----------
    highest : DataFrame
        :func:`bbstudy.studies.region_summaries.highest_heights` (``definition``, ``replicate``,
        ``censored``, ...); a ``restitution`` level is drawn as a grey line on every panel.
    success : DataFrame
        :func:`bbstudy.studies.region_summaries.success_fractions`.
    title : str
        The figure's title.
    confidence : float
        Level of the error bars (``uncertainty.confidence`` of the run); bars are clipped
        to the drawn height range (0 to the top of the highest cell), none with fewer
        than 2 replicates. The heat map covers the grid: the heights every ball mass
        tried, up to ``grid_top``; limits found above it (the extension) show as
        markers, on a logarithmic axis when they lie beyond 20 times the grid's top.
    definition : {"paper", "robust"}
        Which highest height the markers show.
    grid_top : float, optional
        Top of the height grid [m] (``stability_region.target_height.stop``): above it,
        only the replicates that went on were tried, so a pooled fraction there is not
        the grid's. None: every height that every mass tried.
    """
    summary = highest_summary(highest[highest.definition == definition], confidence)
    levels = [lv for lv in ("low", "high") if lv in set(summary.stiffness_level)]
    fig, axes = new_figure(1, len(levels), figsize=(4.2 * len(levels) + 2.0, 4.2), sharey=True, squeeze=False)
    axes = axes[0]
    masses = np.unique(success.ball_mass.to_numpy(float))
    heights = _grid_heights(success, levels, masses, grid_top)
    xe, ye = _edges(masses), _edges(heights)
    baseline = summary[summary.stiffness_level == "restitution"]
    # the axis holds the upper ends of the intervals, not only the means
    reached = np.nanmax(summary[["highest_height_mean", "highest_height_high"]].to_numpy(float), initial=0.0)
    bottom_edge, top_edge = 0.0, max(float(ye[-1]), 1.05 * reached)
    # limits far above the grid: a log axis keeps the grid's own range readable
    log = top_edge > 20 * float(ye[-1])
    if log:
        bottom_edge = float(heights.min()) * 0.9
        ye = np.clip(ye, bottom_edge, None)
    mesh = None
    for ax, level in zip(axes, levels, strict=True):
        frac = success[success.stiffness_level == level]
        grid = (
            frac.pivot_table(index="target_height", columns="ball_mass", values="success_fraction", aggfunc="first")
            .reindex(index=heights, columns=masses)
            .to_numpy(float)
        )
        mesh = ax.pcolormesh(xe, ye, grid, cmap="Greys", vmin=0.0, vmax=1.0, shading="flat", alpha=0.6)
        _draw_highest(ax, summary[summary.stiffness_level == level], level, baseline, (bottom_edge, top_edge))
        ax.set_xlim(xe[0], xe[-1])
        if log:
            ax.set_yscale("log")
        ax.set_ylim(bottom_edge, top_edge)
        ax.set_xlabel("ball mass $m_b$ [kg]")
        ax.set_title(f"{level} stiffness")
    axes[0].set_ylabel(f"highest reachable target height $h_p$ [m] ({definition})")
    fig.suptitle(title)
    if mesh is not None:
        cbar = fig.colorbar(mesh, ax=list(axes), location="bottom", shrink=0.6, pad=0.18)
        cbar.set_label("success fraction of the starts [1], pooled over the replicates")
    _shared_legend(axes)
    return fig


def _grid_heights(success, levels, masses, grid_top):
    """The heat map's heights: those every ball mass tried (the grid), up to
    ``grid_top``; the heights above it (stability_region.extension) differ per mass and
    replicate, and show as markers."""
    drawn = success[success.stiffness_level.isin(levels)]
    tried_by = drawn.groupby("target_height").size()
    heights = np.sort(tried_by.index[tried_by.to_numpy() == masses.size * len(levels)].to_numpy(float))
    if grid_top is not None:
        heights = heights[heights <= grid_top + 1e-9]
    return heights


def _draw_highest(ax, g, level, baseline, limits):
    """One level's highest heights with their intervals (clipped to the drawn range:
    with 2 replicates a t interval can reach far below 0), the restitution baseline and
    the censored ones."""
    y = g.highest_height_mean.to_numpy(float)
    low = np.clip(g.highest_height_low.to_numpy(float), *limits)
    high = np.clip(g.highest_height_high.to_numpy(float), *limits)
    err = np.vstack([y - low, high - y])
    ax.errorbar(
        g.ball_mass,
        y,
        yerr=np.where(np.isfinite(err), err, 0.0),
        fmt=_MARKERS[level],
        color=STIFFNESS_COLOURS[level],
        mfc="none",
        capsize=2,
        label=f"K = {g.stiffness.iloc[0]:g} N/m ({level}), mean of {int(g.replicates.max())} replicates",
    )
    if len(baseline):
        ax.plot(baseline.ball_mass, baseline.highest_height_mean, "-", color="grey", label="instantaneous restitution")
    top = g[g.censored_replicates > 0]
    if len(top):
        ax.plot(
            top.ball_mass,
            top.highest_height_mean,
            "^",
            color="k",
            ms=3,
            ls="none",
            label="a replicate succeeded at the highest height tried (limit is higher)",
        )


def _shared_legend(axes):
    """One legend beside the last panel, each label once."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    outside_legend(axes[-1], handles=handles, labels=labels, fontsize=7)
