"""Snakemake script of rule sensitivity_partial_dependence_figure (see bbstudy.stages.sensitivity_partial_dependence_figure)."""

from bbstudy.stages import sensitivity_partial_dependence_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_partial_dependence_figure(snakemake.input.dependence, *snakemake.output)  # noqa: F821
