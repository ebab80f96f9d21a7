"""The nearest model's figure: claims reproduced against the distance, the configured
model (the paper's point) marked, each target's nearest set labelled."""

from __future__ import annotations

import pandas as pd

from bbstudy.report.figures import save_figure
from bbstudy.report.figures.nearest import draw_nearest


def _pareto():
    rows = []
    for target, points in {"C5": [(0.0, 1), (0.4, 2), (1.2, 3)], "all": [(0.0, 1), (2.0, 4)]}.items():
        for number, (distance, count) in enumerate(points):
            rows.append({"target": target, "number": number, "model_distance": distance, "claims_reproduced": count})
    table = pd.DataFrame(rows)
    for i, claim in enumerate(("C2", "C3", "C5", "C6")):
        table[f"margin_{claim}"] = [(1.0 if i < c else -1.0) for c in table.claims_reproduced]
    return table


def _nearest():
    return pd.DataFrame(
        {
            "target": ["C5", "all"],
            "reproduced": [True, False],
            "model_distance": [0.4, 2.0],
            "margin_C2": [1.0, 1.0],
            "margin_C3": [-1.0, 1.0],
            "margin_C5": [0.1, -0.2],
            "margin_C6": [1.0, 1.0],
        }
    )


def test_the_figure_marks_the_paper_and_the_nearest_sets(tmp_path):
    fig = draw_nearest(_pareto(), _nearest())
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["nearest C5"]  # the reproduced targets only
    labels = ax.get_legend_handles_labels()[1]
    assert "the configured model (the paper's point)" in labels
    assert "Pareto points of the search for C5" in labels and "Pareto points of the search for all" in labels
    assert list(ax.get_yticks()) == [0, 1, 2, 3, 4]
    save_figure(fig, [tmp_path / "nearest.png", tmp_path / "nearest.pdf"])
    assert (tmp_path / "nearest.png").stat().st_size > 0 and (tmp_path / "nearest.pdf").stat().st_size > 0
