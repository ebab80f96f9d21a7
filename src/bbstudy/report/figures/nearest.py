"""The nearest model: how many cheap claims are reproduced against the distance from the
configured model (the paper's point), over the searches' Pareto points."""

from __future__ import annotations

import numpy as np

from bbstudy.report.figures import new_figure, outside_legend

#: the marker of each search's target (its claim, or all together), in order
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "<", ">"]


def _margins(table):
    return [c for c in table.columns if c.startswith("margin_")]


def draw_nearest(pareto, nearest):
    """Claims reproduced (a positive cheap margin) against the distance.

    Parameters
    ----------
    pareto : DataFrame
        ``nearest/pareto.parquet``: every Pareto point of every search (columns
        ``target``, ``model_distance``, ``claims_reproduced``).
    nearest : DataFrame
        ``nearest/nearest.parquet``: each target's nearest reproducing set (``reproduced``,
        ``model_distance`` and the ``margin_<claim>`` columns), marked and labelled; with
        the Pareto points, they make the staircase of the most claims reproduced within
        each distance.
    """
    fig, ax = new_figure(figsize=(7.2, 4.2))
    n_claims = len(_margins(pareto))
    targets = list(dict.fromkeys(pareto.target))
    for i, target in enumerate(targets):
        sub = pareto[pareto.target == target]
        offset = 0.3 * (i - (len(targets) - 1) / 2) / max(len(targets), 1)  # keeps the searches apart (not data)
        ax.scatter(
            sub.model_distance,
            sub.claims_reproduced + offset,
            marker=_MARKERS[i % len(_MARKERS)],
            s=18,
            facecolors="none",
            edgecolors=f"C{i}",
            label=f"Pareto points of the search for {target}",
        )
    found = nearest[nearest.reproduced]
    counts = [int(sum(getattr(row, c) > 0 for c in _margins(nearest))) for row in found.itertuples(index=False)]
    distance = np.r_[pareto.model_distance.to_numpy(float), found.model_distance.to_numpy(float)]
    reproduced = np.r_[pareto.claims_reproduced.to_numpy(float), np.asarray(counts, float)]
    if len(distance):
        order = np.argsort(distance, kind="stable")
        best = np.maximum.accumulate(reproduced[order])
        ax.step(distance[order], best, where="post", color="k", lw=1.0, label="most claims within the distance")
        paper = pareto[pareto.model_distance == 0]
        if len(paper):
            ax.scatter(
                [0.0],
                [paper.claims_reproduced.max()],
                marker="*",
                s=160,
                color="gold",
                edgecolors="k",
                zorder=5,
                label="the configured model (the paper's point)",
            )
    for k, (row, count) in enumerate(zip(found.itertuples(index=False), counts, strict=True)):
        ax.annotate(
            f"nearest {row.target}",
            (row.model_distance, count),
            xytext=(4, 6 + 9 * (k % 3)),  # staggered: nearby sets keep their labels apart
            textcoords="offset points",
            fontsize=7,
            arrowprops={"arrowstyle": "-", "lw": 0.5},
        )
        ax.plot([row.model_distance], [count], "k.", ms=5)
    ax.set_xlabel("distance from the configured model (each change over its range; stated values weighted)")
    ax.set_ylabel("cheap claims reproduced [count]")
    ax.set_yticks(range(n_claims + 1))
    ax.set_ylim(-0.5, n_claims + 0.5)
    ax.set_title("Which model would the claims need? Claims reproduced against the distance")
    outside_legend(ax, fontsize=7)
    return fig
