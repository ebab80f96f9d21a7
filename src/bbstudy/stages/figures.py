"""The paper's figures and the Matsuoka figures, drawn from the cached tables of their
data stages (the config they were computed with comes from the tables' provenance):
with :mod:`bbstudy.stages.sensitivity_figures`, the only stage modules that import
matplotlib (through :mod:`bbstudy.report.figures`). Each figure job imports only
this module's dependencies (matplotlib, pandas), not the studies'."""

from __future__ import annotations

from bbstudy.io.tables import read_table
from bbstudy.report.figures import save_figure
from bbstudy.report.figures.boundaries import draw_stability_boundaries
from bbstudy.report.figures.fig3 import draw_fig3
from bbstudy.report.figures.fig4 import draw_fig4
from bbstudy.report.figures.fig5 import draw_fig5
from bbstudy.report.figures.fig6 import draw_fig6
from bbstudy.report.figures.fig7 import draw_comparison, draw_fig7, draw_floquet
from bbstudy.report.figures.fig8 import draw_stability_region
from bbstudy.report.figures.nearest import draw_nearest
from bbstudy.report.figures.readings import draw_readings_matrix
from bbstudy.stages.common import PathLike

__all__ = [
    "fig3_figure",
    "fig4_figure",
    "fig5_figure",
    "fig6_figure",
    "fig7_figure",
    "fig7_vs_fig8_figure",
    "fig8_figure",
    "floquet_figure",
    "nearest_figure",
    "readings_matrix_figure",
    "stability_boundaries_figure",
]


def fig3_figure(bounces: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 3 figure from its cached table."""
    table, prov = read_table(bounces)
    save_figure(draw_fig3(table, contact_end=prov["bbstudy.config"]["simulation"]["contact_end"]), [png, pdf])


def fig4_figure(trajectories: PathLike, fixed_points: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 4 figure from its cached tables."""
    save_figure(draw_fig4(read_table(trajectories)[0], read_table(fixed_points)[0]), [png, pdf])


def fig5_figure(sweep: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 5 figure from the cached eigen sweep."""
    save_figure(draw_fig5(read_table(sweep)[0]), [png, pdf])


def stability_boundaries_figure(curves: PathLike, png: PathLike, pdf: PathLike) -> None:
    """The stability boundaries figure from the cached curves."""
    table, prov = read_table(curves)
    cfg = prov["bbstudy.config"]
    save_figure(draw_stability_boundaries(table, cfg["eigen_sweep"]["gains"], cfg["perturbation"]), [png, pdf])


def fig6_figure(runs: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 6 figure from the cached representative runs."""
    table, prov = read_table(runs)
    cfg = prov["bbstudy.config"]
    case = table.iloc[0][["gain", "target_height", "ball_mass", "case", "is_limit_case"]].to_dict()
    save_figure(draw_fig6(table, case, cfg["success"]["tolerance"], cfg["perturbation"]["impact"]), [png, pdf])


def _confidence(prov) -> float:
    """The run's interval level (tables of older versions have none: 0.95)."""
    return float(prov["bbstudy.config"].get("uncertainty", {}).get("confidence", 0.95))


def _grid_top(prov, *section: str) -> float:
    """Top of the run's height grid [m] (``<section>.target_height.stop``)."""
    spec = prov["bbstudy.config"]
    for key in section:
        spec = spec[key]
    return float(spec["target_height"]["stop"])


def fig8_figure(highest: PathLike, success: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 8 figure from the merged stability region (highest heights, success fractions)."""
    table, prov = read_table(highest)
    fig = draw_stability_region(
        table,
        read_table(success)[0],
        "Fig. 8: stability region of the simplified (sinusoidal) model",
        _confidence(prov),
        grid_top=_grid_top(prov, "stability_region"),
    )
    save_figure(fig, [png, pdf])


def fig7_figure(highest: PathLike, success: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 7 from the cached Matsuoka highest-height and success-fraction tables."""
    table, prov = read_table(highest)
    grid_top = _grid_top(prov, "matsuoka", "stability_region")
    save_figure(draw_fig7(table, read_table(success)[0], _confidence(prov), grid_top=grid_top), [png, pdf])


def fig7_vs_fig8_figure(comparison: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Fig. 7 beside Fig. 8 from the cached comparison table."""
    save_figure(draw_comparison(read_table(comparison)[0]), [png, pdf])


def floquet_figure(eigen: PathLike, summary: PathLike, png: PathLike, pdf: PathLike) -> None:
    """The multipliers figure from the cached tables of :func:`matsuoka_floquet`."""
    save_figure(draw_floquet(read_table(eigen)[0], read_table(summary)[0]), [png, pdf])


def readings_matrix_figure(matrix: PathLike, png: PathLike, pdf: PathLike) -> None:
    """The readings matrix figure from its cached table."""
    save_figure(draw_readings_matrix(read_table(matrix)[0]), [png, pdf])


def nearest_figure(pareto: PathLike, table: PathLike, png: PathLike, pdf: PathLike) -> None:
    """The nearest model's figure from its cached tables (Pareto points, nearest sets)."""
    save_figure(draw_nearest(read_table(pareto)[0], read_table(table)[0]), [png, pdf])
