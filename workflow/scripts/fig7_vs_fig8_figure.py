"""Snakemake script of rule fig7_vs_fig8_figure (see bbstudy.pipeline.fig7_vs_fig8_figure)."""

from bbstudy.pipeline import fig7_vs_fig8_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig7_vs_fig8_figure(snakemake.input.comparison, *snakemake.output)  # noqa: F821
