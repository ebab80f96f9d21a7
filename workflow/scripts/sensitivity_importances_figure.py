"""Snakemake script of rule sensitivity_importances_figure (see bbstudy.pipeline.sensitivity_importances_figure)."""

from bbstudy.pipeline import sensitivity_importances_figure
from bbstudy.workflow_support import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_importances_figure(snakemake.input.importances, snakemake.input.ratio, *snakemake.output)  # noqa: F821
