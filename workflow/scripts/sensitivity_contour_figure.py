"""Snakemake script of rule sensitivity_contour_figure (see bbstudy.pipeline.sensitivity_contour_figure)."""

from bbstudy.pipeline import sensitivity_contour_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_contour_figure(snakemake.input.trials, snakemake.input.grid, *snakemake.output)  # noqa: F821
