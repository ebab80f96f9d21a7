"""Snakemake script of rule fig5_figure (see bbstudy.pipeline.fig5_figure)."""

from bbstudy.pipeline import fig5_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig5_figure(snakemake.input.sweep, *snakemake.output)  # noqa: F821
