"""The readings matrix: rows readings, columns claims, the verdict's colour
and the cell's metric."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from bbstudy.claims.rules import INCONCLUSIVE, NOT_REPRODUCED, NOT_TESTABLE, PARTLY, REPRODUCED, fmt
from bbstudy.report.figures import new_figure, outside_legend

#: verdict -> cell colour
VERDICT_COLOURS = {
    REPRODUCED: "#4daf4a",
    PARTLY: "#c7e9a0",
    NOT_REPRODUCED: "#e41a1c",
    INCONCLUSIVE: "#bdbdbd",
    NOT_TESTABLE: "#ffffff",
}


def draw_readings_matrix(matrix):
    """The matrix of ``readings/matrix.parquet``: one row per reading (config order), one
    column per claim, each cell coloured by its verdict and labelled with its check's
    value (``check`` over ``metric_value``), a dagger where the verdict rests on the main
    run's tables alone (``inherited``)."""
    readings = list(dict.fromkeys(matrix.reading))
    claims = list(dict.fromkeys(matrix.claim))
    cell = matrix.set_index(["reading", "claim"])
    order = list(VERDICT_COLOURS)
    codes = np.array([[order.index(cell.verdict[r, c]) for c in claims] for r in readings])
    # a cell wide enough for the longest check name (importance_ratio) at 6 pt
    fig, ax = new_figure(figsize=(3.0 + 1.0 * len(claims), 1.0 + 0.45 * len(readings)))
    colours = ListedColormap(list(VERDICT_COLOURS.values()))
    ax.imshow(codes, cmap=colours, vmin=-0.5, vmax=len(order) - 0.5, aspect="auto")
    for i, r in enumerate(readings):
        for j, c in enumerate(claims):
            held = "inherited" in cell.columns and bool(cell.inherited[r, c])
            label = f"{cell.check[r, c]}\n{fmt(cell.metric_value[r, c])}" + (" †" if held else "")
            ax.text(j, i, label, ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(claims)), claims)
    ax.set_yticks(range(len(readings)), readings)
    ax.set_xticks(np.arange(len(claims) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(readings) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.4", linewidth=0.5)
    ax.grid(which="major", visible=False)
    ax.tick_params(which="minor", length=0)
    for spine in ax.spines.values():
        spine.set_visible(True)
    ax.xaxis.tick_top()
    ax.set_title("Claims of the paper under each reading (MODEL 9)", pad=22)
    handles = [Patch(facecolor=colour, edgecolor="0.4", label=v) for v, colour in VERDICT_COLOURS.items()]
    handles.append(Patch(facecolor="white", edgecolor="white", label="† the main run's tables (inherited)"))
    outside_legend(ax, handles=handles, title="verdict")
    return fig
