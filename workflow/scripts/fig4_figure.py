"""Snakemake script of rule fig4_figure (see bbstudy.stages.fig4_figure)."""

from bbstudy.stages import fig4_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig4_figure(snakemake.input.trajectories, snakemake.input.fixed_points, *snakemake.output)  # noqa: F821
