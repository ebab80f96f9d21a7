"""Snakemake script of rule fig6_figure (see bbstudy.stages.fig6_figure)."""

from bbstudy.stages import fig6_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig6_figure(snakemake.input.runs, *snakemake.output)  # noqa: F821
