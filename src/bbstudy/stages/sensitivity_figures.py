"""The sensitivity study's figures, drawn from its cached tables: apart from
:mod:`bbstudy.stages.figures` because their labels and search space come from
:mod:`bbstudy.studies.sensitivity` (Optuna, sympy), which the paper's figures never import."""

from __future__ import annotations

from bbstudy.io.tables import read_table
from bbstudy.report.figures import save_figure
from bbstudy.report.figures.sensitivity import draw_contour, draw_importances, draw_partial_dependence, draw_slices
from bbstudy.stages.common import PathLike

__all__ = [
    "sensitivity_contour_figure",
    "sensitivity_importances_figure",
    "sensitivity_partial_dependence_figure",
    "sensitivity_slices_figure",
]


def sensitivity_importances_figure(importances: PathLike, ratio: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Bar chart of both evaluators' importances, from the cached tables."""
    save_figure(draw_importances(read_table(importances)[0], read_table(ratio)[0]), [png, pdf])


def sensitivity_slices_figure(trials: PathLike, png: PathLike, pdf: PathLike) -> None:
    """Spectral radius against each searched parameter, from the cached trials."""
    table, prov = read_table(trials)
    save_figure(draw_slices(table, prov["bbstudy.config"]), [png, pdf])


def sensitivity_contour_figure(trials: PathLike, grid: PathLike, png: PathLike, pdf: PathLike) -> None:
    """lambda against stiffness, from the cached trials and grid."""
    table, prov = read_table(trials)
    save_figure(draw_contour(table, read_table(grid)[0], prov["bbstudy.config"]), [png, pdf])


def sensitivity_partial_dependence_figure(dependence: PathLike, png: PathLike, pdf: PathLike) -> None:
    """The spectral radius along lambda and along the stiffness, from the cached table."""
    table, prov = read_table(dependence)
    save_figure(draw_partial_dependence(table, prov["bbstudy.config"]), [png, pdf])
