"""Snakemake script of rule fig3_figure (see bbstudy.stages.fig3_figure)."""

from bbstudy.stages import fig3_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig3_figure(snakemake.input.bounces, snakemake.output.png, snakemake.output.pdf)  # noqa: F821
