"""Snakemake script of rule sensitivity_slices_figure (see bbstudy.pipeline.sensitivity_slices_figure)."""

from bbstudy.pipeline import sensitivity_slices_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_slices_figure(snakemake.input.trials, *snakemake.output)  # noqa: F821
