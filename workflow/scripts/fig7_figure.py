"""Snakemake script of rule fig7_figure (see bbstudy.pipeline.fig7_figure)."""

from bbstudy.pipeline import fig7_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    fig7_figure(snakemake.input.highest, *snakemake.output)  # noqa: F821
