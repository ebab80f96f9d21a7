"""Snakemake script of rule sensitivity_importances_figure (see bbstudy.stages.sensitivity_importances_figure)."""

from bbstudy.stages import sensitivity_importances_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_importances_figure(snakemake.input.importances, snakemake.input.ratio, *snakemake.output)  # noqa: F821
