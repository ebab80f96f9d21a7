"""Snakemake script of rule fig8_figure (see bbstudy.pipeline.fig8_figure)."""

from bbstudy.pipeline import fig8_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig8_figure(snakemake.input.highest, *snakemake.output)  # noqa: F821
