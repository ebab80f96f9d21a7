"""Snakemake script of rule sensitivity_partial_dependence_figure (see bbstudy.pipeline.sensitivity_partial_dependence_figure)."""

from bbstudy.pipeline import sensitivity_partial_dependence_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_partial_dependence_figure(snakemake.input.dependence, *snakemake.output)  # noqa: F821
