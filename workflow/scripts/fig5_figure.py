"""Snakemake script of rule fig5_figure (see bbstudy.stages.fig5_figure)."""

from bbstudy.stages import fig5_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig5_figure(snakemake.input.sweep, *snakemake.output)  # noqa: F821
