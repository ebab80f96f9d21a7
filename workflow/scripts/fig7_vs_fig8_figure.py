"""Snakemake script of rule fig7_vs_fig8_figure (see bbstudy.stages.fig7_vs_fig8_figure)."""

from bbstudy.stages import fig7_vs_fig8_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig7_vs_fig8_figure(snakemake.input.comparison, *snakemake.output)  # noqa: F821
