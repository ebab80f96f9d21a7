"""Snakemake script of rule fig8_figure (see bbstudy.stages.fig8_figure)."""

from bbstudy.stages import fig8_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig8_figure(snakemake.input.highest, *snakemake.output)  # noqa: F821
