"""Snakemake script of rule sensitivity_slices_figure (see bbstudy.stages.sensitivity_slices_figure)."""

from bbstudy.stages import sensitivity_slices_figure
from bbstudy.io.rule_log import logged

with logged(snakemake.log[0]):  # noqa: F821 - injected by Snakemake
    sensitivity_slices_figure(snakemake.input.trials, *snakemake.output)  # noqa: F821
