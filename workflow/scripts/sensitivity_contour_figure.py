"""Snakemake script of rule sensitivity_contour_figure (see bbstudy.stages.sensitivity_contour_figure)."""

from bbstudy.stages import sensitivity_contour_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_contour_figure(snakemake.input.trials, snakemake.input.grid, *snakemake.output)  # noqa: F821
