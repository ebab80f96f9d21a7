"""Snakemake script of rule fig6_figure (see bbstudy.pipeline.fig6_figure)."""

from bbstudy.pipeline import fig6_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig6_figure(snakemake.input.runs, *snakemake.output)  # noqa: F821
